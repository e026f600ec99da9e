#pragma once
// Helpers for the I/O tests: a fresh temp directory, byte packing, hand-made zlib/gzip
// streams (the test binary links only fwvr and Catch2, so zlib is not called directly here:
// real deflate streams come from fwvr::write_nrrd(..., gzip = true) and are re-framed).
#include <catch2/catch.hpp>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"

namespace iotest {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    std::mt19937_64 rng((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
    for (int attempt = 0; attempt < 100; ++attempt) {
      const fs::path p = fs::temp_directory_path() / ("fwvr-test-" + std::to_string(rng() % 100000000));
      std::error_code ec;
      if (fs::create_directory(p, ec)) {
        path_ = p;
        return;
      }
    }
    throw std::runtime_error("cannot create a temp directory");
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }
  // Every entry below the directory (relative paths), to prove nothing was left behind.
  std::set<std::string> listing() const {
    std::set<std::string> out;
    for (auto& e : fs::recursive_directory_iterator(path_)) out.insert(fs::relative(e.path(), path_).string());
    return out;
  }

 private:
  fs::path path_;
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(f.good());
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// Packs values of type T with the given byte order.
template <typename T>
std::string pack(const std::vector<T>& values, bool big_endian) {
  std::string out;
  for (T v : values) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // host is little-endian (x86-64, aarch64)
    if (big_endian)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    out.append(reinterpret_cast<const char*>(b), sizeof(T));
  }
  return out;
}

inline std::uint32_t crc32(const std::string& s) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char ch : s) {
    c ^= ch;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}

inline std::uint32_t adler32(const std::string& s) {
  std::uint32_t a = 1, b = 0;
  for (unsigned char ch : s) {
    a = (a + ch) % 65521u;
    b = (b + a) % 65521u;
  }
  return (b << 16) | a;
}

inline void put_le32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((v >> (8 * k)) & 0xff);
}
inline void put_be32(std::string& out, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) out += static_cast<char>((v >> (8 * k)) & 0xff);
}

// Raw deflate made of stored (uncompressed) blocks.
inline std::string deflate_stored(const std::string& data) {
  std::string out;
  std::size_t pos = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, data.size() - pos);
    const bool final = pos + n == data.size();
    out += static_cast<char>(final ? 1 : 0);
    out += static_cast<char>(n & 0xff);
    out += static_cast<char>(n >> 8);
    out += static_cast<char>(~n & 0xff);
    out += static_cast<char>((~n >> 8) & 0xff);
    out += data.substr(pos, n);
    pos += n;
  } while (pos < data.size());
  return out;
}

inline std::string zlib_wrap(const std::string& raw_deflate, const std::string& data) {
  std::string out("\x78\x01", 2);
  out += raw_deflate;
  put_be32(out, adler32(data));
  return out;
}

inline std::string gzip_wrap(const std::string& raw_deflate, const std::string& data) {
  std::string out("\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03", 10);
  out += raw_deflate;
  put_le32(out, crc32(data));
  put_le32(out, static_cast<std::uint32_t>(data.size()));
  return out;
}

inline std::string gzip_stored(const std::string& data) { return gzip_wrap(deflate_stored(data), data); }
inline std::string zlib_stored(const std::string& data) { return zlib_wrap(deflate_stored(data), data); }

// A small float volume 0.5*i - 3 (i the linear index).
inline fwvr::Volume ramp_volume(std::size_t nx, std::size_t ny, std::size_t nz) {
  fwvr::Volume v;
  v.dims = {nx, ny, nz};
  v.spacing = {0.5, 1.25, 2.0};
  v.voxels.resize(nx * ny * nz);
  for (std::size_t i = 0; i < v.voxels.size(); ++i) v.voxels[i] = 0.5f * static_cast<float>(i) - 3.0f;
  return v;
}

// The payload (after the blank line) of an attached NRRD written by fwvr::write_nrrd.
inline std::string nrrd_payload(const std::string& path) {
  const std::string all = read_bytes(path);
  const auto pos = all.find("\n\n");
  REQUIRE(pos != std::string::npos);
  return all.substr(pos + 2);
}

// A real (compressed) zlib stream of `data` interpreted as float32 voxels: made by
// write_nrrd's gzip encoder, then re-framed from gzip to zlib.
inline std::string real_zlib_of_floats(const TempDir& dir, const std::vector<float>& values) {
  fwvr::Volume v;
  v.dims = {values.size(), 1, 1};
  v.voxels = values;
  const std::string p = dir.file("zlib-src.nrrd");
  fwvr::write_nrrd(p, v, true);
  const std::string gz = nrrd_payload(p);
  REQUIRE(gz.size() > 18);
  REQUIRE(static_cast<unsigned char>(gz[3]) == 0);  // no optional gzip header fields
  const std::string raw_deflate = gz.substr(10, gz.size() - 18);
  std::string out("\x78\x9c", 2);
  out += raw_deflate;
  put_be32(out, adler32(pack(values, false)));
  return out;
}

// Runs f, expects fwvr::Error of the given kind; returns its message.
template <typename F>
std::string error_of(F&& f, fwvr::ErrorKind kind) {
  try {
    f();
  } catch (const fwvr::Error& e) {
    CHECK(static_cast<int>(e.kind()) == static_cast<int>(kind));
    const std::string msg = e.what();
    CHECK(msg.find('\n') == std::string::npos);
    return msg;
  }
  FAIL_CHECK("no fwvr::Error was thrown");
  return {};
}

// A .npy file written by hand: header dict for `descr`, `shape` (a Python tuple), then the payload.
inline std::string npy(const std::string& descr, const std::string& shape, const std::string& payload, int version = 1,
                       const std::string& fortran = "False") {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': " + fortran + ", 'shape': " + shape + ", }";
  const std::size_t pre = version == 1 ? 10 : 12;
  while ((pre + dict.size() + 1) % 64 != 0) dict += ' ';
  dict += '\n';
  std::string out("\x93NUMPY", 6);
  out += static_cast<char>(version);
  out += '\0';
  if (version == 1) {
    out += static_cast<char>(dict.size() & 0xff);
    out += static_cast<char>(dict.size() >> 8);
  } else {
    put_le32(out, static_cast<std::uint32_t>(dict.size()));
  }
  return out + dict + payload;
}

}  // namespace iotest
