// NRRD reader: attached (.nrrd) and detached (.nhdr) headers, raw/gzip/ascii encodings.
#include <cmath>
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

struct NrrdHeader {
  HeaderInfo info;
  io::VoxelType type = io::VoxelType::Float;
  io::Encoding encoding = io::Encoding::Raw;
  std::size_t line_skip = 0;
  std::int64_t byte_skip = 0;
  bool terminated = false;  // a blank line ended the header (attached data follows)
};

// One "(a,b,c)" vector per axis; their lengths are the spacings, their directions D's columns.
std::array<std::array<double, 3>, 3> parse_space_directions(const std::string& path, std::string_view v) {
  std::array<std::array<double, 3>, 3> vectors{};
  std::size_t axis = 0;
  std::size_t i = 0;
  const std::string field = "field 'space directions' " + quote(v);
  for (;;) {
    while (i < v.size() && (v[i] == ' ' || v[i] == '\t')) ++i;
    if (i >= v.size()) break;
    if (axis == 3) data_error(path, field + " has more than 3 vectors (dimension is 3)");
    if (v.substr(i, 4) == "none")
      data_error(path, field + ": axis " + std::to_string(axis) + " is 'none' (all 3 axes must be spatial)");
    if (v[i] != '(') data_error(path, field + ": expected '(' at " + quote(v.substr(i, 12)));
    const std::size_t close = v.find(')', i);
    if (close == std::string_view::npos) data_error(path, field + ": missing ')'");
    std::string_view inner = v.substr(i + 1, close - i - 1);
    std::size_t ncomp = 0;
    for (;;) {
      const std::size_t comma = inner.find(',');
      const std::string_view tok = io::trim(inner.substr(0, comma));
      double c = 0;
      if (!io::parse_double(tok, c) || !std::isfinite(c))
        data_error(path, field + ": bad component " + quote(tok) + " in vector " + std::to_string(axis));
      if (ncomp == 3)
        data_error(path,
                   field + ": vector " + std::to_string(axis) + " has more than 3 components (space dimension 3)");
      vectors[axis][ncomp++] = c;
      if (comma == std::string_view::npos) break;
      inner.remove_prefix(comma + 1);
    }
    if (ncomp != 3)
      data_error(path, field + ": vector " + std::to_string(axis) + " has " + std::to_string(ncomp) +
                           " components (space dimension 3)");
    ++axis;
    i = close + 1;
  }
  if (axis != 3) data_error(path, field + " has " + std::to_string(axis) + " vectors, dimension is 3");
  return vectors;
}

std::array<double, 3> parse_space_origin(const std::string& path, std::string_view v) {
  const std::string field = "field 'space origin' " + quote(v);
  std::string_view t = io::trim(v);
  if (t.size() < 2 || t.front() != '(' || t.back() != ')') data_error(path, field + ": expected (x,y,z)");
  t = t.substr(1, t.size() - 2);
  std::array<double, 3> o{};
  std::size_t n = 0;
  for (;;) {
    const std::size_t comma = t.find(',');
    const std::string_view tok = io::trim(t.substr(0, comma));
    double c = 0;
    if (n == 3 || !io::parse_double(tok, c) || !std::isfinite(c))
      data_error(path, field + ": expected 3 finite components");
    o[n++] = c;
    if (comma == std::string_view::npos) break;
    t.remove_prefix(comma + 1);
  }
  if (n != 3) data_error(path, field + ": expected 3 components");
  return o;
}

// The NRRD "space" → which world axes to negate to reach LPS.
void space_to_lps(const std::string& path, std::string_view space, bool& flip_x, bool& flip_y) {
  const std::string s = io::lower(space);
  flip_x = flip_y = false;
  if (s == "right-anterior-superior" || s == "ras") {
    flip_x = flip_y = true;
  } else if (s == "left-anterior-superior" || s == "las") {
    flip_y = true;
  } else if (s != "left-posterior-superior" && s != "lps" && s != "scanner-xyz" && s != "3d-right-handed") {
    data_error(path, "field 'space' " + quote(space) +
                         ": unsupported (supported: right-anterior-superior, left-anterior-superior, "
                         "left-posterior-superior, scanner-xyz, 3D-right-handed)");
  }
}

std::array<double, 3> parse_spacings(const std::string& path, std::string_view v) {
  const auto toks = io::split_ws(v);
  const std::string field = "field 'spacings' " + quote(v);
  if (toks.size() != 3) data_error(path, field + " has " + std::to_string(toks.size()) + " values, dimension is 3");
  std::array<double, 3> s{1, 1, 1};
  for (std::size_t a = 0; a < 3; ++a) {
    double d = 0;
    if (!io::parse_double(toks[a], d)) data_error(path, field + ": bad value " + quote(toks[a]));
    if (std::isnan(d)) continue;  // NRRD: NaN means "unknown"; use 1
    if (!std::isfinite(d) || d == 0)
      data_error(path, field + ": value " + quote(toks[a]) + " must be finite and non-zero");
    // A negative spacing means a flipped axis; this reader has no orientation to flip, and
    // silently taking |d| would mirror the images.
    if (d < 0)
      data_error(path,
                 field + ": value " + quote(toks[a]) +
                     " is negative (a flipped axis is not supported; give 'space directions' or a positive spacing)");
    s[a] = d;
  }
  return s;
}

NrrdHeader parse_nrrd(std::string_view text, const std::string& path) {
  NrrdHeader h;
  std::size_t pos = 0;
  auto next_line = [&](std::string_view& line) {
    if (pos >= text.size()) return false;
    std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    line = text.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    return true;
  };

  std::string_view line;
  if (!next_line(line)) data_error(path, "empty file: not a NRRD header");
  {
    const std::string_view magic = io::trim(line);
    if (magic.size() != 8 || magic.substr(0, 7) != "NRRD000" || magic[7] < '1' || magic[7] > '5')
      data_error(path, "not a NRRD file: first line " + quote(magic) + ", expected NRRD0001..NRRD0005");
  }

  std::vector<std::pair<std::string, std::string_view>> fields;
  while (next_line(line)) {
    if (line.empty()) {
      h.terminated = true;
      break;
    }
    if (line.front() == '#') continue;
    const std::size_t kv = line.find(":=");
    const std::size_t colon = line.find(": ");
    if (kv != std::string_view::npos && (colon == std::string_view::npos || kv < colon)) continue;  // key:=value
    std::string name;
    std::string_view value;
    if (colon != std::string_view::npos) {
      name = io::lower(io::trim(line.substr(0, colon)));
      value = io::trim(line.substr(colon + 2));
    } else if (!line.empty() && line.back() == ':') {
      name = io::lower(io::trim(line.substr(0, line.size() - 1)));
    } else {
      data_error(path, "malformed header line " + quote(line) + " (expected 'field: value')");
    }
    // Canonical spelling of fields that have two.
    if (name == "datafile") name = "data file";
    if (name == "lineskip") name = "line skip";
    if (name == "byteskip") name = "byte skip";
    if (name == "centerings") name = "centers";
    for (const auto& f : fields)
      if (f.first == name) data_error(path, "duplicate field " + quote(name));
    fields.emplace_back(std::move(name), value);
  }
  h.info.data_offset = pos;

  auto get = [&](const char* name) -> const std::string_view* {
    for (const auto& f : fields)
      if (f.first == name) return &f.second;
    return nullptr;
  };
  auto require = [&](const char* name) -> std::string_view {
    const std::string_view* v = get(name);
    if (!v) data_error(path, std::string("missing field '") + name + "'");
    return *v;
  };

  // dimension
  {
    const std::string_view v = require("dimension");
    std::size_t d = 0;
    if (!io::parse_size(v, d)) data_error(path, "field 'dimension': bad value " + quote(v));
    if (d != 3) data_error(path, "field 'dimension' is " + std::to_string(d) + ": only 3-D volumes are supported");
  }
  // type
  {
    const std::string_view v = require("type");
    const auto t = io::nrrd_type(v);
    if (!t) data_error(path, "field 'type': unknown or unsupported type " + quote(v));
    h.type = *t;
    h.info.type = io::type_name(*t);
  }
  // sizes
  {
    const std::string_view v = require("sizes");
    const auto toks = io::split_ws(v);
    if (toks.size() != 3)
      data_error(path, "field 'sizes' " + quote(v) + " has " + std::to_string(toks.size()) + " values, dimension is 3");
    for (std::size_t a = 0; a < 3; ++a)
      if (!io::parse_size(toks[a], h.info.dims[a])) data_error(path, "field 'sizes': bad size " + quote(toks[a]));
    io::checked_voxel_count(path, "field 'sizes'", h.info.dims, io::type_size(h.type));
  }
  // encoding
  {
    const std::string_view v = require("encoding");
    const std::string e = io::lower(v);
    if (e == "raw") {
      h.encoding = io::Encoding::Raw;
      h.info.encoding = "raw";
    } else if (e == "gzip" || e == "gz") {
      h.encoding = io::Encoding::Compressed;
      h.info.encoding = "gzip";
    } else if (e == "ascii" || e == "text" || e == "txt") {
      h.encoding = io::Encoding::Ascii;
      h.info.encoding = "ascii";
    } else if (e == "bzip2" || e == "bz2" || e == "hex" || e == "zrl") {
      data_error(path, "field 'encoding': unsupported encoding " + quote(v) + " (supported: raw, gzip, ascii)");
    } else {
      data_error(path, "field 'encoding': unknown encoding " + quote(v));
    }
  }
  // endian
  if (const std::string_view* v = get("endian")) {
    const std::string e = io::lower(*v);
    if (e == "little")
      h.info.big_endian = false;
    else if (e == "big")
      h.info.big_endian = true;
    else
      data_error(path, "field 'endian': unknown value " + quote(*v) + " (expected little or big)");
  } else if (io::type_size(h.type) > 1 && h.encoding != io::Encoding::Ascii) {
    data_error(path, std::string("missing field 'endian' (required for type ") + io::type_name(h.type) + ")");
  }
  // spacing
  if (const std::string_view* v = get("space directions")) {
    h.info.direction =
        io::unit_columns(parse_space_directions(path, *v), h.info.spacing, path, "field 'space directions'");
    h.info.has_transform = true;
    if (const std::string_view* o = get("space origin")) {
      h.info.origin = parse_space_origin(path, *o);
    } else {  // no origin: the volume's centre at the world origin, as without a transform
      h.info.origin = io::centred_origin(h.info.direction, h.info.spacing, h.info.dims);
    }
    bool fx = false, fy = false;
    if (const std::string_view* sp = get("space")) space_to_lps(path, *sp, fx, fy);
    io::flip_world_axes(h.info.origin, h.info.direction, fx, fy);
  } else if (const std::string_view* s = get("spacings")) {
    h.info.spacing = parse_spacings(path, *s);
  }
  // skips
  if (const std::string_view* v = get("line skip")) {
    if (!io::parse_size(*v, h.line_skip)) data_error(path, "field 'line skip': bad value " + quote(*v));
  }
  if (const std::string_view* v = get("byte skip")) {
    if (!io::parse_int64(*v, h.byte_skip) || h.byte_skip < -1)
      data_error(path, "field 'byte skip': bad value " + quote(*v));
    if (h.byte_skip == -1 && h.encoding != io::Encoding::Raw)
      data_error(path, "field 'byte skip' is -1, which needs encoding raw");
  }
  // data file
  if (const std::string_view* v = get("data file")) {
    const auto toks = io::split_ws(*v);
    if (toks.empty()) data_error(path, "field 'data file' is empty");
    if (toks[0] == "LIST" || (toks.size() >= 4 && toks[0].find('%') != std::string_view::npos))
      data_error(path, "field 'data file' " + quote(*v) + ": multiple data files are not supported");
    h.info.data_file = std::string(*v);
    h.info.data_offset = 0;
  }
  return h;
}

}  // namespace

HeaderInfo parse_nrrd_header(const std::string& text) { return parse_nrrd(text, "<nrrd header>").info; }

namespace {

// The header and the payload it promises, with the payload's size checked before any of it
// is read.
struct NrrdProbe {
  NrrdHeader h;
  io::PayloadSpec spec;
  std::uint64_t read_bound = 0;  // bytes of the file holding the payload that may be read
};

NrrdProbe probe_nrrd(const std::string& path) {
  NrrdProbe p;
  const std::uint64_t file_size = io::regular_file_size(path);
  const std::string text = io::read_prefix(path, io::kMaxHeaderBytes);
  p.h = parse_nrrd(text, path);
  const NrrdHeader& h = p.h;
  auto& spec = p.spec;
  spec.encoding = h.encoding;
  spec.type = h.type;
  spec.big_endian = h.info.big_endian;
  spec.dims = h.info.dims;
  spec.line_skip = h.line_skip;
  spec.byte_skip = h.byte_skip;
  if (h.info.data_file.empty()) {
    if (!h.terminated) {
      if (file_size > text.size())
        data_error(path, "header longer than " + std::to_string(io::kMaxHeaderBytes) +
                             " bytes without the blank line that ends it");
      data_error(path, "no data: the header has no 'data file' field and no blank line before attached data");
    }
    spec.path = path;
    p.read_bound = h.info.data_offset + io::check_payload_size(file_size - h.info.data_offset, spec);
  } else {
    spec.path = io::resolve_relative(path, h.info.data_file);
    p.read_bound = io::check_payload_size(io::data_file_size(spec.path, path, "data file"), spec);
  }
  return p;
}

}  // namespace

Volume read_nrrd_header(const std::string& path) { return io::header_volume(path, probe_nrrd(path).h.info); }

Volume read_nrrd_planes(const std::string& path, std::size_t z_begin, std::size_t z_end) {
  const NrrdProbe p = probe_nrrd(path);
  Volume vol = io::header_volume(path, p.h.info);
  vol.voxels = io::read_header_payload_planes(path, p.h.info, p.spec, p.read_bound, "data file", z_begin, z_end);
  return vol;
}

Volume read_nrrd(const std::string& path) {
  const NrrdProbe p = probe_nrrd(path);
  Volume vol = io::header_volume(path, p.h.info);
  vol.voxels = io::read_header_payload(path, p.h.info, p.spec, p.read_bound, "data file");
  return vol;
}

}  // namespace fwvr
