#pragma once
// Little-endian field writer and bounds-checked reader: the one byte codec of the binary
// formats (the .fwvs stack file and the stream's wire format). The reader names its
// context (a file, or a stream message) and the field in every Error(Data) it throws.
#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "base/crc32.hpp"
#include "base/messages.hpp"
#include "fwvr/error.hpp"

static_assert(std::endian::native == std::endian::little, "the byte codec copies fields as little-endian");

namespace fwvr::base {

class ByteWriter {
 public:
  explicit ByteWriter(std::size_t reserve = 0) { bytes_.reserve(reserve); }
  template <typename T>
  void put(T v) {
    put_raw(&v, sizeof(T));
  }
  // resize + memcpy rather than insert: GCC 12 warns falsely (-Wstringop-overflow) on insert.
  void put_raw(const void* data, std::size_t size) {
    if (size == 0) return;
    const std::size_t at = bytes_.size();
    bytes_.resize(at + size);
    std::memcpy(bytes_.data() + at, data, size);
  }
  void put_text(const std::string& text, std::size_t width) {  // NUL-padded, truncated to width
    for (std::size_t i = 0; i < width; ++i) bytes_.push_back(i < text.size() ? std::uint8_t(text[i]) : 0);
  }
  void put_crc() { put(crc32_update(0, bytes_.data(), bytes_.size())); }  // CRC of everything so far
  std::vector<std::uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

class ByteReader {
 public:
  // `context` starts every message: "stream header", "/path/to/file.fwvs".
  ByteReader(const std::uint8_t* data, std::size_t size, std::string context)
      : data_(data), size_(size), context_(std::move(context)), end_(size) {}
  ByteReader(const std::vector<std::uint8_t>& bytes, std::string context)
      : ByteReader(bytes.data(), bytes.size(), std::move(context)) {}
  [[noreturn]] void bad(const std::string& field, const std::string& detail) const {
    fail(ErrorKind::Data, context_ + ": field '" + field + "' " + detail);
  }
  void need(std::size_t n, const char* field) const {
    if (n > end_ - pos_)
      bad(field, "truncated: needs " + std::to_string(n) + " bytes at offset " + std::to_string(pos_) + " of " +
                     std::to_string(size_) + " bytes");
  }
  template <typename T>
  T get(const char* field) {
    need(sizeof(T), field);
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string get_text(std::size_t width, const char* field) {
    need(width, field);
    std::string t(reinterpret_cast<const char*>(data_ + pos_), width);
    pos_ += width;
    t.resize(std::strlen(t.c_str()));
    return t;
  }
  const std::uint8_t* take(std::size_t n, const char* field) {
    need(n, field);
    const std::uint8_t* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  // Magic and version, the first 6 bytes of every message.
  void skip_to(std::size_t pos) { pos_ = pos; }
  void expect_start(const char magic[4]) {
    need(4, "magic");
    if (std::memcmp(data_, magic, 4) != 0) bad("magic", "is not '" + std::string(magic, 4) + "'");
    pos_ = 4;
    auto version = get<std::uint16_t>("version");
    if (version != 1) bad("version", "= " + std::to_string(version) + ", this build reads version 1");
  }
  // The message's last 4 bytes are the CRC32 of all bytes before them: checked before
  // any field is trusted (after magic and version, so those are named when wrong); the
  // fields then end where the CRC begins.
  void expect_trailing_crc() {
    if (size_ < pos_ + 4) bad("crc32", "missing: the message is truncated (" + std::to_string(size_) + " bytes)");
    std::uint32_t stored;
    std::memcpy(&stored, data_ + size_ - 4, 4);
    if (crc32_update(0, data_, size_ - 4) != stored)
      bad("crc32", "mismatch over " + std::to_string(size_) + " bytes: the message is truncated or corrupt");
    end_ = size_ - 4;
  }
  // Every field read: nothing may follow (the CRC, when present, excepted).
  void expect_end() const {
    if (pos_ != end_) bad("length", "= " + std::to_string(size_) + " bytes, the fields end at " + std::to_string(pos_));
  }
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return end_ - pos_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::string context_;
  std::size_t pos_ = 0;
  std::size_t end_;
};

}  // namespace fwvr::base
