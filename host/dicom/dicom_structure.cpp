#include "dicom/dicom_structure.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string_view>

#include "base/bounded_read.hpp"
#include "base/checked_math.hpp"
#include "base/crc32.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"

namespace fwvr::dicom {
namespace {

constexpr std::uint32_t kUndefined = 0xFFFFFFFFu;
constexpr int kMaxDepth = 16;  // real objects nest sequences a few levels deep
constexpr std::uint32_t tag(std::uint16_t g, std::uint16_t e) { return (std::uint32_t(g) << 16) | e; }
constexpr std::uint32_t kItem = tag(0xFFFE, 0xE000), kItemEnd = tag(0xFFFE, 0xE00D), kSequenceEnd = tag(0xFFFE, 0xE0DD),
                        kPixelData = tag(0x7FE0, 0x0010), kTransferSyntax = tag(0x0002, 0x0010),
                        kSamples = tag(0x0028, 0x0002), kFrames = tag(0x0028, 0x0008), kRows = tag(0x0028, 0x0010),
                        kColumns = tag(0x0028, 0x0011), kBitsAllocated = tag(0x0028, 0x0100),
                        kBitsStored = tag(0x0028, 0x0101), kHighBit = tag(0x0028, 0x0102),
                        kPixelRepresentation = tag(0x0028, 0x0103);

std::string tag_name(std::uint32_t t) {
  char b[16];
  std::snprintf(b, sizeof b, "(%04X,%04X)", unsigned(t >> 16), unsigned(t & 0xFFFF));
  return b;
}

// Reads a regular file through pread and a small window: the walk touches only element
// headers and a few short values, so the pixel data is never read.
class Bytes {
 public:
  explicit Bytes(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) base::data_error(path, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      base::data_error(path, "cannot open: not a regular file");
    }
    size_ = std::uint64_t(st.st_size);
  }
  ~Bytes() { ::close(fd_); }
  Bytes(const Bytes&) = delete;
  Bytes& operator=(const Bytes&) = delete;

  std::uint64_t size() const { return size_; }
  // n <= kWindow bytes at `at`, which the caller has checked lie within the file.
  const unsigned char* at(std::uint64_t at, std::size_t n) {
    if (at < start_ || at + n > start_ + filled_) {
      start_ = at;
      filled_ = 0;
      const std::size_t want = std::size_t(std::min<std::uint64_t>(kWindow, size_ - at));
      while (filled_ < want) {
        const ssize_t r = ::pread(fd_, window_.data() + filled_, want - filled_, off_t(at + filled_));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        filled_ += std::size_t(r);
      }
      if (filled_ < n) base::data_error(path_, "file shrank while it was read (at byte " + std::to_string(at) + ")");
    }
    return window_.data() + (at - start_);
  }

 private:
  static constexpr std::size_t kWindow = 1 << 16;
  std::string path_;
  int fd_ = -1;
  std::uint64_t size_ = 0, start_ = 0;
  std::size_t filled_ = 0;
  std::array<unsigned char, kWindow> window_{};
};

struct Header {
  std::uint32_t tag = 0;
  char vr[3] = {0, 0, 0};  // "" in implicit VR
  std::uint32_t length = 0;
  std::uint64_t value = 0;  // offset of the value
};

bool long_vr(const char* vr) {
  static constexpr std::string_view kLong[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ",
                                               "SV", "UC", "UN", "UR", "UT", "UV"};
  return std::find(std::begin(kLong), std::end(kLong), std::string_view(vr, 2)) != std::end(kLong);
}
bool upper(unsigned char c) { return c >= 'A' && c <= 'Z'; }
// The value representations of PS3.5 (2023): GDCM asserts on any other in a file.
bool known_vr(const char* vr) {
  static constexpr std::string_view kAll[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO", "LT",
                                              "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ", "SS", "ST",
                                              "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
  return std::find(std::begin(kAll), std::end(kAll), std::string_view(vr, 2)) != std::end(kAll);
}

class Walker {
 public:
  Walker(const std::string& path, Bytes& bytes, Structure& out) : path_(path), bytes_(bytes), out_(out) {}

  // The file meta group (explicit VR little endian, always) from `pos`; returns where the
  // data set starts.
  std::uint64_t meta(std::uint64_t pos) {
    const bool le = little_, ex = explicit_;
    little_ = true;
    explicit_ = true;
    while (bytes_.size() - pos >= 8 && u16(pos) == 0x0002) {
      const Header h = header(pos, bytes_.size(), "file meta element");
      if (h.length == kUndefined) fail_at(h, "has an undefined length in the file meta group");
      fits(h, bytes_.size(), "the file");
      if (h.tag == kTransferSyntax) out_.transfer_syntax = text(h, 64);
      pos = h.value + h.length;
    }
    little_ = le;
    explicit_ = ex;
    return pos;
  }

  void set_encoding(bool little, bool explicit_vr) {
    little_ = little;
    explicit_ = explicit_vr;
  }

  // Elements from `pos` to `end`; with `item`, up to and including an item delimiter.
  std::uint64_t data_set(std::uint64_t pos, std::uint64_t end, bool item, int depth, const char* within) {
    for (;;) {
      if (pos == end) {
        if (item) data_error("an item of a sequence runs past the end of " + std::string(within) + " (truncated?)");
        return pos;
      }
      const Header h = header(pos, end, within);
      if ((h.tag >> 16) == 0xFFFE) {
        if (item && h.tag == kItemEnd) return h.value;
        fail_at(h, "is an item tag outside a sequence");
      }
      if (h.length == kUndefined) {
        if (h.tag == kPixelData && depth == 0) {
          out_.encapsulated = true;
          pos = fragments(h.value, end);
          continue;
        }
        if (explicit_ && std::strcmp(h.vr, "SQ") != 0 && std::strcmp(h.vr, "UN") != 0)
          fail_at(h, "(VR " + std::string(h.vr) + ") has an undefined length (only sequences may)");
        // UN of undefined length: a sequence whose items are implicit VR (PS3.5 6.2.2).
        const bool was_explicit = explicit_;
        if (std::strcmp(h.vr, "UN") == 0) explicit_ = false;
        pos = sequence(h.value, end, true, depth + 1, h.tag);
        explicit_ = was_explicit;
        continue;
      }
      fits(h, end, within);
      const std::uint64_t next = h.value + h.length;
      // Sequences, and what a reader may parse as one: a value of unknown VR (implicit, or
      // UN, whose sequences are implicit VR) that starts with an item.
      if (std::strcmp(h.vr, "SQ") == 0) {
        sequence(h.value, next, false, depth + 1, h.tag);
      } else if (h.tag != kPixelData && (!explicit_ || std::strcmp(h.vr, "UN") == 0) && starts_item(h)) {
        const bool was_explicit = explicit_;
        explicit_ = false;
        sequence(h.value, next, false, depth + 1, h.tag);
        explicit_ = was_explicit;
      }
      if (depth == 0) value(h);
      pos = next;
    }
  }

 private:
  [[noreturn]] void data_error(const std::string& what) { base::data_error(path_, what); }
  [[noreturn]] void fail_at(const Header& h, const std::string& what) {
    data_error("DICOM element " + tag_name(h.tag) + " at byte " + std::to_string(h.value) + " " + what);
  }

  std::uint16_t u16(std::uint64_t at) {
    const unsigned char* p = bytes_.at(at, 2);
    return little_ ? std::uint16_t(p[0] | p[1] << 8) : std::uint16_t(p[1] | p[0] << 8);
  }
  std::uint32_t u32(std::uint64_t at) {
    const unsigned char* p = bytes_.at(at, 4);
    return little_
               ? std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24
               : std::uint32_t(p[3]) | std::uint32_t(p[2]) << 8 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[0]) << 24;
  }

  // An element's header; with item_only, a tag and a 4-byte length whatever the tag (where
  // a sequence's items or encapsulated fragments belong).
  Header header(std::uint64_t pos, std::uint64_t end, const char* within, bool item_only = false) {
    Header h;
    auto need = [&](std::uint64_t n) {
      if (end - pos < n)
        data_error("DICOM element header at byte " + std::to_string(pos) + " runs past the end of " + within +
                   " (truncated?)");
    };
    need(8);
    h.tag = tag(u16(pos), u16(pos + 2));
    if (!explicit_ || (h.tag >> 16) == 0xFFFE || item_only) {  // items and delimiters have no VR
      h.length = u32(pos + 4);
      h.value = pos + 8;
      return h;
    }
    const unsigned char* vr = bytes_.at(pos + 4, 2);
    if (!upper(vr[0]) || !upper(vr[1]))
      data_error("DICOM element " + tag_name(h.tag) + " at byte " + std::to_string(pos) +
                 " has no value representation (corrupt, or not explicit VR as its transfer syntax says)");
    h.vr[0] = char(vr[0]);
    h.vr[1] = char(vr[1]);
    if (!known_vr(h.vr))
      data_error("DICOM element " + tag_name(h.tag) + " at byte " + std::to_string(pos) +
                 " has the unknown value representation '" + h.vr + "'");
    if (long_vr(h.vr)) {
      need(12);
      h.length = u32(pos + 8);
      h.value = pos + 12;
    } else {
      h.length = u16(pos + 6);
      h.value = pos + 8;
    }
    return h;
  }

  void fits(const Header& h, std::uint64_t end, const char* within) {
    if (h.length > end - h.value)
      fail_at(h, "claims " + std::to_string(h.length) + " bytes, but only " + std::to_string(end - h.value) +
                     " remain in " + within + " (truncated or corrupt)");
  }

  bool starts_item(const Header& h) { return h.length >= 8 && u16(h.value) == 0xFFFE && u16(h.value + 2) == 0xE000; }

  // The items of a sequence in [pos, end) (defined length) or up to its delimiter.
  std::uint64_t sequence(std::uint64_t pos, std::uint64_t end, bool undefined, int depth, std::uint32_t owner) {
    if (depth > kMaxDepth)
      data_error("DICOM sequence " + tag_name(owner) + " nests deeper than " + std::to_string(kMaxDepth) + " levels");
    for (;;) {
      if (!undefined && pos == end) return pos;
      const Header h = header(pos, end, "its sequence", true);
      if (undefined && h.tag == kSequenceEnd) return h.value;
      if (h.tag != kItem)
        data_error("DICOM sequence " + tag_name(owner) + " holds " + tag_name(h.tag) + " at byte " +
                   std::to_string(pos) + " where an item belongs");
      if (h.length == kUndefined) {
        pos = data_set(h.value, end, true, depth, "its sequence");
      } else {
        fits(h, end, "its sequence");
        pos = data_set(h.value, h.value + h.length, false, depth, "its item");
      }
    }
  }

  // Encapsulated pixel data: items of defined length (the offset table, then fragments)
  // up to the sequence delimiter.
  std::uint64_t fragments(std::uint64_t pos, std::uint64_t end) {
    for (;;) {
      const Header h = header(pos, end, "the file", true);
      if (h.tag == kSequenceEnd) return h.value;
      if (h.tag != kItem)
        data_error("DICOM encapsulated pixel data holds " + tag_name(h.tag) + " at byte " + std::to_string(pos) +
                   " where a fragment belongs");
      if (h.length == kUndefined) fail_at(h, "(a pixel data fragment) has an undefined length");
      fits(h, end, "the file");
      out_.pixel_bytes += h.length;
      pos = h.value + h.length;
    }
  }

  std::string text(const Header& h, std::size_t max) {
    if (h.length > max) fail_at(h, "is " + std::to_string(h.length) + " bytes, longer than its kind allows");
    const unsigned char* p = bytes_.at(h.value, h.length);
    std::string s(reinterpret_cast<const char*>(p), h.length);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    while (!s.empty() && s.front() == ' ') s.erase(0, 1);
    return s;
  }

  unsigned us(const Header& h, const char* name) {
    if (h.length != 2)
      fail_at(h, std::string("(") + name + ") holds " + std::to_string(h.length) + " bytes, not one 2-byte value");
    return u16(h.value);
  }

  void value(const Header& h) {
    switch (h.tag) {
      case kRows:
        out_.rows = us(h, "Rows");
        break;
      case kColumns:
        out_.columns = us(h, "Columns");
        break;
      case kSamples:
        out_.samples = us(h, "SamplesPerPixel");
        break;
      case kBitsAllocated:
        out_.bits_allocated = us(h, "BitsAllocated");
        break;
      case kBitsStored:
        out_.bits_stored = us(h, "BitsStored");
        has_stored_ = true;
        break;
      case kHighBit:
        out_.high_bit = us(h, "HighBit");
        has_high_ = true;
        break;
      case kPixelRepresentation:
        out_.pixel_representation = us(h, "PixelRepresentation");
        has_repr_ = true;
        break;
      case kFrames: {
        const std::string s = text(h, 16);
        std::size_t n = 0;
        if (!s.empty() && (!base::parse_size(s, n) || n == 0))
          fail_at(h, "(NumberOfFrames) '" + base::quote(s) + "' is not a positive count");
        if (!s.empty()) out_.frames = n;
        break;
      }
      case kPixelData:
        out_.pixel_bytes = h.length;
        break;
      default:
        break;
    }
    if (h.tag == kPixelData) has_pixels_ = true;
  }

 public:
  bool has_pixels() const { return has_pixels_ || out_.encapsulated; }
  bool has_stored() const { return has_stored_; }
  bool has_high() const { return has_high_; }
  bool has_repr() const { return has_repr_; }

 private:
  const std::string& path_;
  Bytes& bytes_;
  Structure& out_;
  bool little_ = true, explicit_ = true;
  bool has_pixels_ = false, has_stored_ = false, has_high_ = false, has_repr_ = false;
};

bool native_syntax(const std::string& ts) {
  return ts.empty() || ts == "1.2.840.10008.1.2" || ts == "1.2.840.10008.1.2.1" || ts == "1.2.840.10008.1.2.2";
}

// The pixel module against itself and against the pixel data's length.
void check_pixel_module(const std::string& path, const Walker& w, const Structure& s) {
  auto bad = [&](const std::string& what) { base::data_error(path, "DICOM pixel module: " + what); };
  if (s.rows == 0) bad("Rows (0028,0010) missing or 0");
  if (s.columns == 0) bad("Columns (0028,0011) missing or 0");
  if (s.samples != 1 && s.samples != 3)
    bad("SamplesPerPixel (0028,0002) " + std::to_string(s.samples) + " (1 or 3 are defined for images)");
  if (s.bits_allocated != 8 && s.bits_allocated != 16 && s.bits_allocated != 32)
    bad("BitsAllocated (0028,0100) " + std::to_string(s.bits_allocated) + " is not supported (8, 16 or 32)");
  if (!w.has_stored() || s.bits_stored == 0 || s.bits_stored > s.bits_allocated)
    bad("BitsStored (0028,0101) " + (w.has_stored() ? std::to_string(s.bits_stored) : std::string("missing")) +
        " with BitsAllocated " + std::to_string(s.bits_allocated));
  if (w.has_high() && (s.high_bit >= s.bits_allocated || s.high_bit + 1 < s.bits_stored))
    bad("HighBit (0028,0102) " + std::to_string(s.high_bit) + " with BitsStored " + std::to_string(s.bits_stored) +
        " and BitsAllocated " + std::to_string(s.bits_allocated));
  if (!w.has_repr() || s.pixel_representation > 1)
    bad("PixelRepresentation (0028,0103) " +
        (w.has_repr() ? std::to_string(s.pixel_representation) : std::string("missing")) + " (0 or 1)");
  if (s.encapsulated) {
    if (native_syntax(s.transfer_syntax))
      bad("encapsulated pixel data under the uncompressed transfer syntax '" + s.transfer_syntax + "'");
    if (s.pixel_bytes == 0) bad("encapsulated pixel data without fragments");
    return;
  }
  if (!native_syntax(s.transfer_syntax))
    bad("pixel data of defined length under the compressed transfer syntax '" + s.transfer_syntax + "'");
  // rows, columns and samples < 2^16, bits/8 <= 4: the product of the first four fits in 2^50.
  const std::uint64_t per_frame = std::uint64_t(s.rows) * s.columns * s.samples * (s.bits_allocated / 8);
  if (s.frames > (std::uint64_t(1) << 40) / per_frame)
    bad("NumberOfFrames (0028,0008) " + std::to_string(s.frames) + " is more than a file can hold");
  const std::uint64_t need = per_frame * s.frames;
  const std::string shape = std::to_string(s.rows) + " rows x " + std::to_string(s.columns) + " columns x " +
                            std::to_string(s.samples) + " samples x " + std::to_string(s.frames) + " frames x " +
                            std::to_string(s.bits_allocated) + " bits";
  if (s.pixel_bytes < need)
    bad("PixelData (7FE0,0010) holds " + std::to_string(s.pixel_bytes) + " bytes, " + shape + " need " +
        std::to_string(need) + " (truncated, or BitsAllocated wrong)");
  if (s.pixel_bytes > need + 1)  // one pad byte makes an odd length even
    bad("PixelData (7FE0,0010) holds " + std::to_string(s.pixel_bytes) + " bytes, more than the " +
        std::to_string(need) + " that " + shape + " need (too much data, or BitsAllocated wrong)");
}

}  // namespace

Structure check_structure(const std::string& path) {
  Structure s;
  Bytes bytes(path);
  Walker w(path, bytes, s);
  std::uint64_t pos = 0;
  const std::uint64_t size = bytes.size();
  if (size >= 132 && std::memcmp(bytes.at(128, 4), "DICM", 4) == 0) {
    pos = w.meta(132);
  } else if (size >= 8 && bytes.at(0, 2)[1] == 0 && (bytes.at(0, 2)[0] == 0x08 || bytes.at(0, 2)[0] == 0x02)) {
    // A data set without the preamble (older files): group 0002 or 0008 first.
    if (bytes.at(0, 2)[0] == 0x02) pos = w.meta(0);
  } else {
    return s;  // not DICOM: skipped, as GDCM's scanner skips it
  }
  const std::string& ts = s.transfer_syntax;
  if (ts == "1.2.840.10008.1.2.1.99")
    base::data_error(path, "DICOM transfer syntax " + ts + " (deflated) is not supported");
  bool explicit_vr = ts != "1.2.840.10008.1.2";
  if (ts.empty() && size - pos >= 6) {  // no meta group: explicit when a VR follows the first tag
    const unsigned char* vr = bytes.at(pos + 4, 2);
    explicit_vr = upper(vr[0]) && upper(vr[1]);
  }
  w.set_encoding(ts != "1.2.840.10008.1.2.2", explicit_vr);
  w.data_set(pos, size, false, 0, "the file");
  if (!w.has_pixels()) {
    s.kind = Structure::Kind::NoImage;
    return s;
  }
  check_pixel_module(path, w, s);
  s.kind = Structure::Kind::Image;
  return s;
}

}  // namespace fwvr::dicom
