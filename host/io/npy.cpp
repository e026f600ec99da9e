// NumPy .npy reading (3-D volumes and 2-D images) and header writing.
#include "io/npy.hpp"

#include <cstdint>
#include <cstring>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/io_util.hpp"
#include "io/plane_readers.hpp"

namespace fwvr {
namespace io {

namespace {

// A tiny parser for the Python dict literal of a .npy header:
// {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 5), }
class DictParser {
 public:
  DictParser(std::string_view s, const std::string& path) : s_(s), path_(path) {}

  NpyHeader parse() {
    NpyHeader h;
    bool have_descr = false, have_order = false, have_shape = false;
    ws();
    expect('{');
    for (;;) {
      ws();
      if (peek() == '}') break;
      const std::string key = string_lit();
      ws();
      expect(':');
      ws();
      if (key == "descr") {
        if (have_descr) error("duplicate key 'descr'");
        h.descr = string_lit();
        have_descr = true;
      } else if (key == "fortran_order") {
        if (have_order) error("duplicate key 'fortran_order'");
        h.fortran_order = boolean();
        have_order = true;
      } else if (key == "shape") {
        if (have_shape) error("duplicate key 'shape'");
        h.shape = tuple();
        have_shape = true;
      } else {
        error("unknown key " + quote(key));
      }
      ws();
      if (peek() == ',') {
        ++i_;
        continue;
      }
      ws();
      if (peek() != '}') error("expected ',' or '}' at " + here());
    }
    if (!have_descr) error("missing key 'descr'");
    if (!have_order) error("missing key 'fortran_order'");
    if (!have_shape) error("missing key 'shape'");
    return h;
  }

 private:
  [[noreturn]] void error(const std::string& what) const { data_error(path_, "bad .npy header: " + what); }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  std::string here() const { return i_ < s_.size() ? quote(s_.substr(i_, 16)) : "end of header"; }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  void expect(char c) {
    if (peek() != c) error(std::string("expected '") + c + "' at " + here());
    ++i_;
  }
  std::string string_lit() {
    const char q = peek();
    if (q != '\'' && q != '"') error("expected a quoted string at " + here());
    const std::size_t close = s_.find(q, i_ + 1);
    if (close == std::string_view::npos) error("unterminated string");
    std::string out(s_.substr(i_ + 1, close - i_ - 1));
    i_ = close + 1;
    return out;
  }
  bool boolean() {
    if (s_.substr(i_, 4) == "True") {
      i_ += 4;
      return true;
    }
    if (s_.substr(i_, 5) == "False") {
      i_ += 5;
      return false;
    }
    error("'fortran_order' must be True or False, got " + here());
  }
  std::vector<std::size_t> tuple() {
    std::vector<std::size_t> out;
    expect('(');
    for (;;) {
      ws();
      if (peek() == ')') break;
      const std::size_t start = i_;
      while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') ++i_;
      std::size_t v = 0;
      if (!parse_size(s_.substr(start, i_ - start), v)) error("bad shape value at " + quote(s_.substr(start, 16)));
      if (peek() == 'L') ++i_;  // Python 2 long
      if (out.size() >= 32) error("shape has too many dimensions");
      out.push_back(v);
      ws();
      if (peek() == ',') {
        ++i_;
        continue;
      }
      if (peek() != ')') error("expected ',' or ')' in shape at " + here());
    }
    ++i_;
    return out;
  }

  std::string_view s_;
  const std::string& path_;
  std::size_t i_ = 0;
};

void parse_descr(NpyHeader& h, const std::string& path) {
  std::string_view d = h.descr;
  char order = '=';
  if (!d.empty() && (d[0] == '<' || d[0] == '>' || d[0] == '|' || d[0] == '=')) {
    order = d[0];
    d.remove_prefix(1);
  }
  VoxelType t;
  if (d == "u1" || d == "B")
    t = VoxelType::UInt8;
  else if (d == "i1" || d == "b")
    t = VoxelType::Int8;
  else if (d == "u2")
    t = VoxelType::UInt16;
  else if (d == "i2")
    t = VoxelType::Int16;
  else if (d == "u4")
    t = VoxelType::UInt32;
  else if (d == "i4")
    t = VoxelType::Int32;
  else if (d == "u8")
    t = VoxelType::UInt64;
  else if (d == "i8")
    t = VoxelType::Int64;
  else if (d == "f4")
    t = VoxelType::Float;
  else if (d == "f8")
    t = VoxelType::Double;
  else
    data_error(path, "unsupported .npy dtype " + quote(h.descr) +
                         " in field 'descr' (supported: u1 i1 u2 i2 u4 i4 u8 i8 f4 f8)");
  if (order == '|' && type_size(t) > 1) data_error(path, "bad .npy dtype " + quote(h.descr) + " (no byte order)");
  h.type = t;
  h.big_endian = order == '>';  // '=' and '|' mean native: this reader assumes a little-endian host file
}

}  // namespace

NpyHeader parse_npy(std::string_view bytes, const std::string& path) {
  static const char magic[] = "\x93NUMPY";
  if (bytes.size() < 10 || std::memcmp(bytes.data(), magic, 6) != 0) data_error(path, "not a .npy file (bad magic)");
  const auto major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0, prefix = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (std::size_t(static_cast<unsigned char>(bytes[9])) << 8);
    prefix = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) data_error(path, "truncated .npy header");
    for (int k = 0; k < 4; ++k) header_len |= std::size_t(static_cast<unsigned char>(bytes[8 + k])) << (8 * k);
    prefix = 12;
  } else {
    data_error(path, "unsupported .npy version " + std::to_string(major) + "." +
                         std::to_string(static_cast<unsigned char>(bytes[7])));
  }
  if (header_len > bytes.size() - prefix)
    data_error(path, "truncated .npy header: header length " + std::to_string(header_len) + ", file has " +
                         std::to_string(bytes.size() - prefix) + " bytes after the preamble");
  NpyHeader h = DictParser(bytes.substr(prefix, header_len), path).parse();
  parse_descr(h, path);
  h.data_offset = prefix + header_len;
  return h;
}

std::string npy_header(const std::string& descr, const std::vector<std::size_t>& shape) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    dict += std::to_string(shape[i]);
    if (i + 1 < shape.size() || shape.size() == 1) dict += ",";
    if (i + 1 < shape.size()) dict += " ";
  }
  dict += "), }";
  const std::size_t total = 10 + dict.size() + 1;  // + '\n'
  dict.append((64 - total % 64) % 64, ' ');
  dict += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(dict.size() & 0xff);
  out += static_cast<char>((dict.size() >> 8) & 0xff);
  return out + dict;
}

}  // namespace io

HeaderInfo parse_npy_header(const std::string& bytes) {
  const std::string where = "<npy header>";
  const io::NpyHeader h = io::parse_npy(bytes, where);
  if (h.shape.size() != 3)
    io::data_error(where,
                   "field 'shape' has " + std::to_string(h.shape.size()) + " dimensions, expected 3 (nz, ny, nx)");
  HeaderInfo info;
  info.dims = {h.shape[2], h.shape[1], h.shape[0]};
  io::checked_voxel_count(where, "field 'shape'", info.dims, io::type_size(h.type));
  info.type = io::type_name(h.type);
  info.big_endian = h.big_endian;
  info.encoding = "raw";
  info.data_offset = h.data_offset;
  return info;
}

namespace {
// The header, with the file's size checked against the shape before the data is read.
io::NpyHeader probe_npy_volume(const std::string& path, Volume& vol) {
  const std::uint64_t file_size = io::regular_file_size(path);
  const io::NpyHeader h = io::parse_npy(io::read_prefix(path, io::kMaxHeaderBytes), path);
  if (h.shape.size() != 3)
    io::data_error(
        path, "field 'shape' has " + std::to_string(h.shape.size()) + " dimensions, a volume needs 3 (nz, ny, nx)");
  vol.dims = {h.shape[2], h.shape[1], h.shape[0]};
  const std::size_t esize = io::type_size(h.type);
  const std::uint64_t want = std::uint64_t(io::checked_voxel_count(path, "field 'shape'", vol.dims, esize)) * esize;
  const std::uint64_t avail = file_size - h.data_offset;
  if (avail != want)
    io::data_error(path, std::string(avail < want ? "truncated" : "too much data") + ": expected " +
                             std::to_string(want) + " bytes, got " + std::to_string(avail) +
                             (avail > want ? " (" + std::to_string(avail - want) + " extra)" : std::string()));
  vol.source = path;
  vol.stored_type = io::type_name(h.type);
  return h;
}
}  // namespace

Volume read_npy_header(const std::string& path) {
  Volume vol;
  probe_npy_volume(path, vol);
  return vol;
}

Volume read_npy_planes(const std::string& path, std::size_t z_begin, std::size_t z_end) {
  Volume vol;
  const io::NpyHeader h = probe_npy_volume(path, vol);  // the file's size checked against the shape
  const std::size_t plane = vol.dims[0] * vol.dims[1];
  io::check_plane_range(path, z_begin, z_end, vol.dims[2]);
  if (h.fortran_order) {  // z fastest on disk: no plane is contiguous, so read whole
    Volume whole = read_npy_volume(path);
    vol.voxels.assign(whole.voxels.begin() + std::ptrdiff_t(z_begin * plane),
                      whole.voxels.begin() + std::ptrdiff_t(z_end * plane));
    return vol;
  }
  const std::size_t esize = io::type_size(h.type);
  const std::string bytes =
      io::read_range(path, h.data_offset + z_begin * plane * esize, (z_end - z_begin) * plane * esize);
  vol.voxels = io::convert_voxels(reinterpret_cast<const unsigned char*>(bytes.data()), (z_end - z_begin) * plane,
                                  h.type, h.big_endian, path, vol.dims, true, z_begin * plane);
  return vol;
}

Volume read_npy_volume(const std::string& path) {
  Volume probe;
  const io::NpyHeader ph = probe_npy_volume(path, probe);
  const std::string bytes = io::read_file(path, ph.data_offset + std::uint64_t(probe.count()) * io::type_size(ph.type));
  const io::NpyHeader h = io::parse_npy(bytes, path);
  Volume vol;
  // C order: shape (nz, ny, nx), x fastest. Fortran order: shape (nz, ny, nx) with z fastest,
  // transposed below so the volume is always x fastest.
  vol.dims = {h.shape[2], h.shape[1], h.shape[0]};
  const std::size_t esize = io::type_size(h.type);
  const std::size_t count = io::checked_voxel_count(path, "field 'shape'", vol.dims, esize);
  const std::size_t avail = bytes.size() - h.data_offset;
  if (avail < count * esize)
    io::data_error(path,
                   "truncated: expected " + std::to_string(count * esize) + " bytes, got " + std::to_string(avail));
  if (avail > count * esize)
    io::data_error(path, "too much data: expected " + std::to_string(count * esize) + " bytes, got " +
                             std::to_string(avail) + " (" + std::to_string(avail - count * esize) + " extra)");
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data() + h.data_offset);
  if (!h.fortran_order) {
    vol.voxels = io::convert_voxels(data, count, h.type, h.big_endian, path, vol.dims);
  } else {
    const auto [nx, ny, nz] = vol.dims;
    // Element (z, y, x) sits at z + nz*(y + ny*x) in Fortran order.
    std::vector<float> f = io::convert_voxels(data, count, h.type, h.big_endian, path, {nz, ny, nx});
    vol.voxels.resize(count);
    for (std::size_t x = 0; x < nx; ++x)
      for (std::size_t y = 0; y < ny; ++y)
        for (std::size_t z = 0; z < nz; ++z) vol.voxels[x + nx * (y + ny * z)] = f[z + nz * (y + ny * x)];
  }
  vol.source = path;
  vol.stored_type = io::type_name(h.type);
  return vol;
}

Image read_npy_image(const std::string& path) {
  const std::string bytes = io::read_file(path);
  const io::NpyHeader h = io::parse_npy(bytes, path);
  if (h.shape.size() != 2)
    io::data_error(path,
                   "field 'shape' has " + std::to_string(h.shape.size()) + " dimensions, an image needs 2 (H, W)");
  if (h.type != io::VoxelType::Float && h.type != io::VoxelType::Double)
    io::data_error(path, "field 'descr' " + io::quote(h.descr) + ": an image must be float32 or float64");
  const std::size_t H = h.shape[0], W = h.shape[1];
  constexpr std::size_t kMaxSide = 1u << 30;
  if (H == 0 || W == 0 || H > kMaxSide || W > kMaxSide)
    io::data_error(path, "field 'shape': bad image size " + std::to_string(H) + " x " + std::to_string(W));
  const std::size_t count = io::checked_voxel_count(path, "field 'shape'", {W, H, 1}, io::type_size(h.type));
  const std::size_t esize = io::type_size(h.type);
  const std::size_t avail = bytes.size() - h.data_offset;
  if (avail != count * esize)
    io::data_error(path, std::string(avail < count * esize ? "truncated" : "too much data") + ": expected " +
                             std::to_string(count * esize) + " bytes, got " + std::to_string(avail));
  if (count > static_cast<std::size_t>(INT32_MAX)) io::data_error(path, "field 'shape': image too large");
  Image img;
  img.width = static_cast<int>(W);
  img.height = static_cast<int>(H);
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data() + h.data_offset);
  std::vector<float> px = io::convert_voxels(data, count, h.type, h.big_endian, path, {W, H, 1}, false);
  if (h.fortran_order) {
    img.pixels.resize(count);
    for (std::size_t r = 0; r < H; ++r)
      for (std::size_t c = 0; c < W; ++c) img.pixels[r * W + c] = px[r + H * c];
  } else {
    img.pixels = std::move(px);
  }
  return img;
}

}  // namespace fwvr
