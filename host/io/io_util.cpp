#include "io/io_util.hpp"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <system_error>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"

namespace fwvr::io {

void data_error(const std::string& path, const std::string& what) { fail(ErrorKind::Data, path + ": " + what); }
void usage_error(const std::string& path, const std::string& what) { fail(ErrorKind::Usage, path + ": " + what); }

void check_plane_range(const std::string& path, std::size_t z_begin, std::size_t z_end, std::size_t depth) {
  if (z_begin > z_end || z_end > depth)
    usage_error(path, "planes " + std::to_string(z_begin) + ".." + std::to_string(z_end) + " of a volume of " +
                          std::to_string(depth));
}

std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const Bytef*>(data);
  uLong c = crc;
  for (std::size_t done = 0; done < size;) {
    const std::size_t n = std::min<std::size_t>(size - done, std::size_t(1) << 30);
    c = crc32(c, bytes + done, uInt(n));
    done += n;
  }
  return std::uint32_t(c);
}

std::string quote(std::string_view value) {
  constexpr std::size_t kMax = 60;
  std::string out = "'";
  std::size_t n = 0;
  for (char ch : value) {
    if (n++ == kMax) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f && c != '\'') {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
      out += buf;
    }
  }
  out += "'";
  return out;
}

std::uint64_t regular_file_size(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) data_error(path, "cannot open: no such file");
  if (fs::is_directory(status)) data_error(path, "cannot open: not a regular file (a directory)");
  if (!fs::is_regular_file(status)) data_error(path, "cannot open: not a regular file (a device, FIFO or socket)");
  const auto size = fs::file_size(path, ec);
  if (ec) data_error(path, "cannot open: " + ec.message());
  return size;
}

namespace {
// Up to `size` bytes from `offset` into `out`: the count read (less when the file is shorter).
std::size_t read_bytes_into(const std::string& path, std::uint64_t size, std::uint64_t offset, char* out) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> fp(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!fp) data_error(path, std::string("cannot open: ") + std::strerror(errno));
  std::setvbuf(fp.get(), nullptr, _IONBF, 0);  // large reads go straight from the page cache to `out`
  if (offset > std::uint64_t(std::numeric_limits<off_t>::max()) || fseeko(fp.get(), off_t(offset), SEEK_SET) != 0)
    data_error(path, "cannot seek to byte " + std::to_string(offset) + ": " + std::strerror(errno));
  std::size_t got = 0;
  while (got < size) {
    const std::size_t n = std::fread(out + got, 1, std::min<std::size_t>(size - got, std::size_t(1) << 24), fp.get());
    if (n == 0) break;
    got += n;
  }
  if (std::ferror(fp.get())) data_error(path, std::string("read error: ") + std::strerror(errno));
  return got;
}

std::string read_bytes(const std::string& path, std::uint64_t size, std::uint64_t offset = 0) {
  std::string data(static_cast<std::size_t>(size), '\0');
  // Fewer bytes when the file shrank meanwhile: the caller's size checks see it.
  data.resize(read_bytes_into(path, size, offset, data.data()));
  return data;
}

void check_range(const std::string& path, std::uint64_t size, std::uint64_t offset, std::uint64_t length) {
  if (offset > size || length > size - offset)
    data_error(path, "truncated: bytes " + std::to_string(offset) + ".." + std::to_string(offset + length) +
                         " wanted, the file has " + std::to_string(size));
}

[[noreturn]] void shrank(const std::string& path, std::uint64_t offset, std::uint64_t length) {
  data_error(path, "truncated: the file shrank while bytes " + std::to_string(offset) + ".." +
                       std::to_string(offset + length) + " were read");
}
}  // namespace

std::string read_file(const std::string& path, std::uint64_t max_bytes) {
  const std::uint64_t size = regular_file_size(path);
  if (size > max_bytes)
    data_error(path, "file is " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) +
                         " its header or format allows");
  return read_bytes(path, size);
}

std::string read_range(const std::string& path, std::uint64_t offset, std::uint64_t length) {
  check_range(path, regular_file_size(path), offset, length);
  std::string data = read_bytes(path, length, offset);
  if (data.size() != length) shrank(path, offset, length);
  return data;
}

void read_range_into(const std::string& path, std::uint64_t offset, std::uint64_t length, void* out) {
  check_range(path, regular_file_size(path), offset, length);
  if (read_bytes_into(path, length, offset, static_cast<char*>(out)) != length) shrank(path, offset, length);
}

std::string read_prefix(const std::string& path, std::size_t max_bytes) {
  const std::uint64_t size = regular_file_size(path);
  return read_bytes(path, std::min<std::uint64_t>(size, max_bytes));
}

std::vector<std::string> read_lines(const std::string& path, std::size_t max_lines, std::size_t max_line_bytes) {
  // Bounded up front: no file longer than every line at its maximum is read at all.
  const std::uint64_t limit = std::uint64_t(max_lines) * (max_line_bytes + 2);
  const std::string text = read_file(path, limit);
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    if (lines.size() == max_lines)
      data_error(path, "more than " + std::to_string(max_lines) + " lines (the limit for this file)");
    if (nl - pos > max_line_bytes)
      data_error(path, "line " + std::to_string(lines.size() + 1) + " is longer than " +
                           std::to_string(max_line_bytes) + " bytes");
    std::string line = text.substr(pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos)
      data_error(path, "line " + std::to_string(lines.size() + 1) + " holds a NUL byte: not a text file");
    lines.push_back(std::move(line));
    pos = nl + 1;
  }
  return lines;
}

std::string printable_line(std::string_view text, std::size_t max_chars) {
  std::string out;
  for (char ch : text) {
    if (out.size() == max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    out += (c >= 0x20 && c < 0x7f) ? ch : '?';
  }
  return out;
}

std::string read_data_file(const std::string& data_path, const std::string& header_path, const std::string& field,
                           std::uint64_t max_bytes) {
  try {
    return read_file(data_path, max_bytes);
  } catch (const Error& e) {
    throw Error(e.kind(), std::string(e.what()) + " (named by '" + field + "' in " + header_path + ")");
  }
}

std::uint64_t data_file_size(const std::string& data_path, const std::string& header_path, const std::string& field) {
  try {
    return regular_file_size(data_path);
  } catch (const Error& e) {
    throw Error(e.kind(), std::string(e.what()) + " (named by '" + field + "' in " + header_path + ")");
  }
}

std::optional<std::size_t> checked_mul(std::size_t a, std::size_t b) {
  std::size_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) return std::nullopt;
  return r;
}

std::optional<std::size_t> checked_add(std::size_t a, std::size_t b) {
  std::size_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) return std::nullopt;
  return r;
}

std::size_t checked_voxel_count(const std::string& path, const std::string& field,
                                const std::array<std::size_t, 3>& dims, std::size_t element_size) {
  const std::string shown =
      field + " " + std::to_string(dims[0]) + " " + std::to_string(dims[1]) + " " + std::to_string(dims[2]);
  for (std::size_t d : dims)
    if (d == 0) data_error(path, "zero dimension in " + shown);
  std::optional<std::size_t> n = checked_mul(dims[0], dims[1]);
  if (n) n = checked_mul(*n, dims[2]);
  if (!n || *n > kMaxVoxels)
    data_error(path, "dimensions too large in " + shown + " (limit " + std::to_string(kMaxVoxels) + " voxels)");
  if (!checked_mul(*n, element_size)) data_error(path, "dimensions too large in " + shown);
  return *n;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    const std::size_t start = i;
    while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

bool parse_size(std::string_view s, std::size_t& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty() || s.front() == '-' || s.front() == '+') return false;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

bool parse_int64(std::string_view s, std::int64_t& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty() || s.front() == '+') return false;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty() || s.front() == '+') return false;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  if (res.ec == std::errc::result_out_of_range && res.ptr == s.data() + s.size()) {
    // Overflow (reported as non-finite by the caller) or underflow (tiny value).
    const std::string copy(s);
    out = std::strtod(copy.c_str(), nullptr);
    return true;
  }
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

std::string extension_lower(const std::string& path) { return lower(std::filesystem::path(path).extension().string()); }

bool has_suffix_ci(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && iequals(s.substr(s.size() - suffix.size()), suffix);
}

std::string resolve_relative(const std::string& header_path, const std::string& file) {
  namespace fs = std::filesystem;
  const fs::path p(file);
  if (p.is_absolute()) return file;
  const fs::path dir = fs::path(header_path).parent_path();
  return dir.empty() ? file : (dir / p).string();
}

}  // namespace fwvr::io
