// MetaImage reader: .mhd (detached ElementDataFile, or LOCAL) and .mha (attached).
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/geometry_util.hpp"
#include "io/io_util.hpp"
#include "io/payload.hpp"
#include "io/plane_readers.hpp"
#include "io/voxel_convert.hpp"

namespace fwvr {

namespace {

using io::data_error;
using io::quote;

struct MetaHeader {
  HeaderInfo info;
  io::VoxelType type = io::VoxelType::Float;
  io::Encoding encoding = io::Encoding::Raw;
  std::int64_t header_size = 0;
  std::optional<std::uint64_t> compressed_size;  // CompressedDataSize, when given
};

bool parse_bool(const std::string& path, const std::string& key, std::string_view v) {
  const std::string b = io::lower(v);
  if (b == "true" || b == "1" || b == "yes") return true;
  if (b == "false" || b == "0" || b == "no") return false;
  data_error(path, "field '" + key + "': bad boolean " + quote(v) + " (expected True or False)");
}

std::array<double, 3> parse_spacing(const std::string& path, const std::string& key, std::string_view v) {
  const auto toks = io::split_ws(v);
  if (toks.size() != 3)
    data_error(path, "field '" + key + "' " + quote(v) + " has " + std::to_string(toks.size()) + " values, NDims is 3");
  std::array<double, 3> s{1, 1, 1};
  for (std::size_t a = 0; a < 3; ++a) {
    if (!io::parse_double(toks[a], s[a]) || !std::isfinite(s[a]) || !(s[a] > 0))
      data_error(path, "field '" + key + "': bad spacing " + quote(toks[a]) + " (must be finite and > 0)");
  }
  return s;
}

std::vector<double> parse_numbers(const std::string& path, const std::string& key, std::string_view v,
                                  std::size_t count) {
  const auto toks = io::split_ws(v);
  if (toks.size() != count)
    data_error(path, "field '" + key + "' " + quote(v) + " has " + std::to_string(toks.size()) + " values, expected " +
                         std::to_string(count));
  std::vector<double> out(count);
  for (std::size_t a = 0; a < count; ++a)
    if (!io::parse_double(toks[a], out[a]) || !std::isfinite(out[a]))
      data_error(path, "field '" + key + "': bad number " + quote(toks[a]));
  return out;
}

// TransformMatrix (9 numbers: the x, y, z axis directions one after another, as ITK writes
// them), Offset/Origin/Position, both in LPS world as ITK reads them.
template <class Get>
void parse_meta_transform(const std::string& path, HeaderInfo& info, const Get& get) {
  const std::string_view* m = get("transformmatrix");
  if (!m) m = get("rotation");
  const std::string_view* o = get("offset");
  if (!o) o = get("origin");
  if (!o) o = get("position");
  if (!m && !o) return;
  info.has_transform = true;
  if (m) {
    const auto t = parse_numbers(path, "TransformMatrix", *m, 9);
    std::array<std::array<double, 3>, 3> cols{};
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t r = 0; r < 3; ++r) cols[c][r] = t[3 * c + r];
    std::array<double, 3> len{};
    info.direction = io::unit_columns(cols, len, path, "field 'TransformMatrix'");
  }
  if (o) {
    const auto t = parse_numbers(path, "Offset", *o, 3);
    info.origin = {t[0], t[1], t[2]};
  } else {
    info.origin = io::centred_origin(info.direction, info.spacing, info.dims);
  }
  // AnatomicalOrientation is not applied: ITK writes it as a description of TransformMatrix (the
  // letters of each index axis' direction, e.g. "RAI" for the identity, "PIL" for a permutation)
  // and its MetaImageIO reads the direction from TransformMatrix alone; flipping by it as well
  // would flip a reflected volume twice.
}

MetaHeader parse_meta(std::string_view text, const std::string& path) {
  MetaHeader h;
  std::vector<std::pair<std::string, std::string_view>> fields;  // key lower-cased
  std::vector<std::string> original;                             // key as written (for messages)
  std::size_t pos = 0;
  bool have_data_file = false;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    std::string_view line = text.substr(pos, end - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (io::trim(line).empty()) continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos)
      data_error(path, "malformed header line " + quote(line) + " (expected 'Key = Value')");
    const std::string_view key = io::trim(line.substr(0, eq));
    const std::string_view value = io::trim(line.substr(eq + 1));
    std::string lk = io::lower(key);
    if (lk.empty()) data_error(path, "malformed header line " + quote(line) + " (empty key)");
    for (const auto& f : fields)
      if (f.first == lk) data_error(path, "duplicate field " + quote(key));
    fields.emplace_back(std::move(lk), value);
    original.emplace_back(key);
    if (fields.back().first == "elementdatafile") {
      have_data_file = true;
      break;  // ElementDataFile ends the header; LOCAL data starts on the next byte
    }
  }
  if (!have_data_file) data_error(path, "missing field 'ElementDataFile' (it must end the header)");
  h.info.data_offset = pos;

  auto get = [&](const char* lk) -> const std::string_view* {
    for (const auto& f : fields)
      if (f.first == lk) return &f.second;
    return nullptr;
  };
  auto require = [&](const char* lk, const char* shown) -> std::string_view {
    const std::string_view* v = get(lk);
    if (!v) data_error(path, std::string("missing field '") + shown + "'");
    return *v;
  };

  if (const std::string_view* v = get("objecttype"))
    if (!io::iequals(*v, "Image")) data_error(path, "field 'ObjectType' is " + quote(*v) + ", expected Image");
  {
    const std::string_view v = require("ndims", "NDims");
    std::size_t n = 0;
    if (!io::parse_size(v, n)) data_error(path, "field 'NDims': bad value " + quote(v));
    if (n != 3) data_error(path, "field 'NDims' is " + std::to_string(n) + ": only 3-D volumes are supported");
  }
  {
    const std::string_view v = require("elementtype", "ElementType");
    const auto t = io::metaimage_type(v);
    if (!t) {
      if (io::has_suffix_ci(v, "_ARRAY"))
        data_error(path, "field 'ElementType': multi-component type " + quote(v) + " is not supported");
      data_error(path, "field 'ElementType': unknown or unsupported type " + quote(v));
    }
    h.type = *t;
    h.info.type = io::type_name(*t);
  }
  {
    const std::string_view v = require("dimsize", "DimSize");
    const auto toks = io::split_ws(v);
    if (toks.size() != 3)
      data_error(path, "field 'DimSize' " + quote(v) + " has " + std::to_string(toks.size()) + " values, NDims is 3");
    for (std::size_t a = 0; a < 3; ++a)
      if (!io::parse_size(toks[a], h.info.dims[a])) data_error(path, "field 'DimSize': bad size " + quote(toks[a]));
    io::checked_voxel_count(path, "field 'DimSize'", h.info.dims, io::type_size(h.type));
  }
  if (const std::string_view* v = get("elementnumberofchannels")) {
    std::size_t c = 0;
    if (!io::parse_size(*v, c)) data_error(path, "field 'ElementNumberOfChannels': bad value " + quote(*v));
    if (c != 1)
      data_error(path, "field 'ElementNumberOfChannels' is " + std::to_string(c) + ": only 1 channel is supported");
  }
  if (const std::string_view* v = get("elementspacing"))
    h.info.spacing = parse_spacing(path, "ElementSpacing", *v);
  else if (const std::string_view* s = get("elementsize"))
    h.info.spacing = parse_spacing(path, "ElementSize", *s);

  parse_meta_transform(path, h.info, get);

  bool msb = false;
  const std::pair<const char*, const char*> msb_keys[] = {{"binarydatabyteordermsb", "BinaryDataByteOrderMSB"},
                                                          {"elementbyteordermsb", "ElementByteOrderMSB"},
                                                          {"byteordermsb", "ByteOrderMSB"}};
  for (const auto& [lk, shown] : msb_keys)
    if (const std::string_view* v = get(lk)) msb = parse_bool(path, shown, *v);
  h.info.big_endian = msb;

  bool compressed = false;
  bool binary = true;
  if (const std::string_view* v = get("compresseddata")) compressed = parse_bool(path, "CompressedData", *v);
  if (const std::string_view* v = get("binarydata")) binary = parse_bool(path, "BinaryData", *v);
  if (const std::string_view* v = get("compresseddatasize")) {
    std::size_t n = 0;
    if (!io::parse_size(*v, n)) data_error(path, "field 'CompressedDataSize': bad value " + quote(*v));
    h.compressed_size = n;
  }
  if (compressed && !binary) data_error(path, "field 'CompressedData' is True but 'BinaryData' is False");
  h.encoding = compressed ? io::Encoding::Compressed : binary ? io::Encoding::Raw : io::Encoding::Ascii;
  h.info.encoding = compressed ? "zlib" : binary ? "raw" : "ascii";

  if (const std::string_view* v = get("headersize")) {
    if (!io::parse_int64(*v, h.header_size) || h.header_size < -1)
      data_error(path, "field 'HeaderSize': bad value " + quote(*v));
    if (h.header_size == -1 && h.encoding != io::Encoding::Raw)
      data_error(path, "field 'HeaderSize' is -1, which needs uncompressed binary data");
  }

  const std::string_view df = *get("elementdatafile");
  const auto toks = io::split_ws(df);
  if (toks.empty()) data_error(path, "field 'ElementDataFile' is empty");
  if (io::iequals(df, "LOCAL")) {
    h.info.data_file.clear();
  } else {
    if (io::iequals(toks[0], "LIST") || (toks.size() >= 4 && toks[0].find('%') != std::string_view::npos))
      data_error(path, "field 'ElementDataFile' " + quote(df) + ": multiple data files are not supported");
    h.info.data_file = std::string(df);
    h.info.data_offset = 0;
  }
  return h;
}

}  // namespace

HeaderInfo parse_metaimage_header(const std::string& text) { return parse_meta(text, "<metaimage header>").info; }

namespace {

// The header and the payload it promises, sizes checked before any of the payload is read.
struct MetaProbe {
  MetaHeader h;
  io::PayloadSpec spec;
  std::uint64_t read_bound = 0;
};

MetaProbe probe_metaimage(const std::string& path) {
  MetaProbe p;
  const std::uint64_t file_size = io::regular_file_size(path);
  const std::string text = io::read_prefix(path, io::kMaxHeaderBytes);
  p.h = parse_meta(text, path);
  const MetaHeader& h = p.h;
  auto& spec = p.spec;
  spec.encoding = h.encoding;
  spec.type = h.type;
  spec.big_endian = h.info.big_endian;
  spec.dims = h.info.dims;
  spec.byte_skip = h.header_size;
  std::uint64_t available = 0;
  if (h.info.data_file.empty()) {
    spec.path = path;
    available = file_size - h.info.data_offset;
  } else {
    spec.path = io::resolve_relative(path, h.info.data_file);
    available = io::data_file_size(spec.path, path, "ElementDataFile");
  }
  // A CompressedDataSize that disagrees with the bytes present means a damaged or forged file.
  if (h.compressed_size && h.encoding == io::Encoding::Compressed && *h.compressed_size != available)
    data_error(path, "field 'CompressedDataSize' = " + std::to_string(*h.compressed_size) + ", but " + spec.path +
                         " holds " + std::to_string(available) + " compressed bytes");
  p.read_bound = io::check_payload_size(available, spec) + (h.info.data_file.empty() ? h.info.data_offset : 0);
  return p;
}

}  // namespace

Volume read_metaimage_header(const std::string& path) { return io::header_volume(path, probe_metaimage(path).h.info); }

Volume read_metaimage_planes(const std::string& path, std::size_t z_begin, std::size_t z_end) {
  const MetaProbe p = probe_metaimage(path);
  Volume vol = io::header_volume(path, p.h.info);
  vol.voxels = io::read_header_payload_planes(path, p.h.info, p.spec, p.read_bound, "ElementDataFile", z_begin, z_end);
  return vol;
}

Volume read_metaimage(const std::string& path) {
  const MetaProbe p = probe_metaimage(path);
  Volume vol = io::header_volume(path, p.h.info);
  vol.voxels = io::read_header_payload(path, p.h.info, p.spec, p.read_bound, "ElementDataFile");
  return vol;
}

}  // namespace fwvr
