#include "io/payload.hpp"

#include <algorithm>
#include <bit>

#include "base/bounded_read.hpp"
#include "base/checked_math.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"
#include "io/decompress.hpp"

namespace fwvr::io {

using namespace base;  // the readers' bounded reads, messages and parsers

namespace {

std::vector<float> decode_ascii(std::string_view text, std::size_t count, const PayloadSpec& spec) {
  std::vector<float> values;
  values.reserve(std::min(count, text.size() / 2 + 1));
  std::size_t i = 0;
  auto is_sep = [](char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',' || c == '\f' || c == '\v';
  };
  while (i < text.size()) {
    while (i < text.size() && is_sep(text[i])) ++i;
    if (i >= text.size()) break;
    const std::size_t start = i;
    while (i < text.size() && !is_sep(text[i])) ++i;
    const std::string_view tok = text.substr(start, i - start);
    if (values.size() == count)
      data_error(spec.path, "too much data: expected " + std::to_string(count) + " ASCII values, got more");
    double v = 0;
    if (!parse_double(tok, v))
      data_error(spec.path, "bad ASCII value " + quote(tok) + " at element " + std::to_string(values.size()));
    values.push_back(static_cast<float>(v));
  }
  if (values.size() < count)
    data_error(spec.path,
               "truncated: expected " + std::to_string(count) + " ASCII values, got " + std::to_string(values.size()));
  check_finite_values(values, spec.path, spec.dims);
  return values;
}

// Where raw data of `nbytes` starts in the `available` bytes after any header: after the
// byte skip, or (byte skip -1) at the end. Truncated or oversized data is Error(Data).
std::uint64_t raw_payload_start(std::uint64_t available, std::size_t nbytes, const PayloadSpec& spec) {
  if (spec.byte_skip == -1) {
    if (available < nbytes)
      data_error(spec.path,
                 "truncated: expected " + std::to_string(nbytes) + " bytes, got " + std::to_string(available));
    return available - nbytes;
  }
  const auto skip = std::uint64_t(spec.byte_skip);
  if (skip > available)
    data_error(spec.path, "truncated: byte skip " + std::to_string(skip) + " passes the end of the file (" +
                              std::to_string(available) + " bytes)");
  const std::uint64_t got = available - skip;
  if (got < nbytes)
    data_error(spec.path, "truncated: expected " + std::to_string(nbytes) + " bytes, got " + std::to_string(got));
  if (got > nbytes)
    data_error(spec.path, "too much data: expected " + std::to_string(nbytes) + " bytes, got " + std::to_string(got) +
                              " (" + std::to_string(got - nbytes) + " extra)");
  return skip;
}

// The bytes a compressed stream must inflate to: the payload and its byte skip.
std::size_t inflated_size(std::size_t nbytes, const PayloadSpec& spec) {
  if (spec.byte_skip == -1) data_error(spec.path, "byte skip -1 needs raw encoding");
  const auto skip = static_cast<std::size_t>(spec.byte_skip);
  const auto total = checked_add(nbytes, skip);
  if (!total) data_error(spec.path, "byte skip " + std::to_string(skip) + " too large");
  return *total;
}

// A stream that inflated to `got` bytes (at most total + 1 counted) must give exactly `total`
// and end properly.
void check_inflated(std::size_t got, std::size_t total, bool complete, const PayloadSpec& spec) {
  if (got < total)
    data_error(spec.path, "truncated: expected " + std::to_string(total) + " bytes, got " + std::to_string(got) +
                              (complete ? "" : " (compressed stream ends early)"));
  if (got > total)
    data_error(spec.path,
               "too much data: expected " + std::to_string(total) + " bytes, the compressed stream holds more");
  if (!complete)
    data_error(spec.path, "truncated compressed stream (all " + std::to_string(total) +
                              " bytes present but the stream does not end)");
}

}  // namespace

std::uint64_t check_payload_size(std::uint64_t available, const PayloadSpec& spec) {
  const std::uint64_t count = checked_voxel_count(spec.path, "sizes", spec.dims, type_size(spec.type));
  const std::uint64_t nbytes = count * type_size(spec.type);
  const std::uint64_t skip = spec.byte_skip > 0 ? std::uint64_t(spec.byte_skip) : 0;
  // Slack for what a header cannot size exactly: skipped lines, deflate's worst-case
  // expansion and gzip member headers, ASCII number spelling.
  constexpr std::uint64_t kLineSlack = 1 << 16, kSlack = 1 << 20;
  const std::uint64_t lines = std::uint64_t(spec.line_skip) * kLineSlack;
  std::uint64_t most = 0;
  switch (spec.encoding) {
    case Encoding::Raw:
      if (available < nbytes + skip)
        data_error(spec.path,
                   "truncated: expected " + std::to_string(nbytes + skip) + " bytes, got " + std::to_string(available));
      // byte skip -1 (data ends the file) or skipped lines: a bounded prefix before the data.
      most = nbytes + skip + (spec.line_skip || spec.byte_skip == -1 ? lines + kSlack : 0);
      if (available > most)
        data_error(spec.path, "too much data: expected " + std::to_string(nbytes + skip) + " bytes, got " +
                                  std::to_string(available) + " (" + std::to_string(available - nbytes - skip) +
                                  " extra)");
      return most;
    case Encoding::Compressed:
      most = nbytes + skip + (nbytes + skip) / 256 + kSlack + lines;
      break;
    case Encoding::Ascii:
      most = count * 64 + skip + kSlack + lines;  // 64 bytes per value: more than any float needs
      break;
  }
  if (available > most)
    data_error(spec.path, "too much data: " + std::to_string(available) + " bytes for " + std::to_string(count) +
                              " voxels, more than the " + std::to_string(most) + " that encoding can take");
  return most;
}

std::vector<float> decode_payload(std::string_view bytes, const PayloadSpec& spec) {
  const std::size_t esize = type_size(spec.type);
  const std::size_t count = checked_voxel_count(spec.path, "sizes", spec.dims, esize);
  const std::size_t nbytes = count * esize;

  // Line skip: whole lines before the data (before decompression).
  for (std::size_t l = 0; l < spec.line_skip; ++l) {
    const std::size_t nl = bytes.find('\n');
    if (nl == std::string_view::npos)
      data_error(spec.path, "truncated: line skip " + std::to_string(spec.line_skip) + " passes the end of the file");
    bytes.remove_prefix(nl + 1);
  }
  if (spec.byte_skip < -1) data_error(spec.path, "bad byte skip " + std::to_string(spec.byte_skip));
  const bool skip_to_end = spec.byte_skip == -1;
  const std::size_t skip = skip_to_end ? 0 : static_cast<std::size_t>(spec.byte_skip);

  if (spec.encoding == Encoding::Ascii) {
    if (skip_to_end) data_error(spec.path, "byte skip -1 needs raw encoding");
    if (skip > bytes.size())
      data_error(spec.path, "truncated: byte skip " + std::to_string(skip) + " passes the end of the file");
    return decode_ascii(bytes.substr(skip), count, spec);
  }

  std::string_view payload;
  Inflated inflated;
  if (spec.encoding == Encoding::Raw) {
    payload = bytes.substr(raw_payload_start(bytes.size(), nbytes, spec), nbytes);
  } else {
    const std::size_t total = inflated_size(nbytes, spec);
    inflated = inflate_stream(bytes, total, spec.path);
    check_inflated(inflated.bytes.size(), total, inflated.complete, spec);
    payload = std::string_view(inflated.bytes).substr(skip);
  }
  return convert_voxels(reinterpret_cast<const unsigned char*>(payload.data()), count, spec.type, spec.big_endian,
                        spec.path, spec.dims);
}

Volume header_volume(const std::string& path, const HeaderInfo& info) {
  Volume vol;
  vol.dims = info.dims;
  vol.spacing = info.spacing;
  vol.source = path;
  vol.stored_type = info.type;
  vol.has_transform = info.has_transform;
  vol.origin = info.origin;
  vol.direction = info.direction;
  return vol;
}

std::vector<float> read_header_payload(const std::string& path, const HeaderInfo& info, const PayloadSpec& spec,
                                       std::uint64_t read_bound, const char* data_field) {
  // Raw data at a known place is read as all the planes are: only the payload's bytes, not
  // the whole file first (same size checks, same errors).
  if (spec.encoding == Encoding::Raw && spec.line_skip == 0 && spec.byte_skip >= -1 && spec.dims[2] > 0)
    return read_header_payload_planes(path, info, spec, read_bound, data_field, 0, spec.dims[2]);
  if (info.data_file.empty()) {
    const std::string text = read_file(path, read_bound);
    return decode_payload(std::string_view(text).substr(info.data_offset), spec);
  }
  return decode_payload(read_data_file(spec.path, path, data_field, read_bound), spec);
}

std::vector<float> read_header_payload_planes(const std::string& path, const HeaderInfo& info, const PayloadSpec& spec,
                                              std::uint64_t read_bound, const char* data_field, std::size_t z_begin,
                                              std::size_t z_end) {
  const std::size_t esize = type_size(spec.type);
  const std::size_t count = checked_voxel_count(spec.path, "sizes", spec.dims, esize);
  const std::size_t nbytes = count * esize, plane = spec.dims[0] * spec.dims[1];
  check_plane_range(spec.path, z_begin, z_end, spec.dims[2]);
  const std::size_t keep_from = z_begin * plane * esize, keep_bytes = (z_end - z_begin) * plane * esize;
  const bool attached = info.data_file.empty();
  std::string kept;
  if (spec.encoding == Encoding::Raw && spec.line_skip == 0 && spec.byte_skip >= -1) {
    // Raw data sits at a known place: read the planes' bytes only (sizes checked as
    // decode_payload checks them).
    const std::uint64_t size = attached ? regular_file_size(path) : data_file_size(spec.path, path, data_field);
    const std::uint64_t header = attached ? info.data_offset : 0;
    if (header > size) data_error(spec.path, "truncated: the data starts past the end of the file");
    const std::uint64_t start = header + raw_payload_start(size - header, nbytes, spec);
    if (spec.type == VoxelType::Float && (std::endian::native == std::endian::big) == spec.big_endian) {
      // float32 in this machine's order: read into the voxels, no buffer or conversion between.
      std::vector<float> voxels((z_end - z_begin) * plane);
      read_range_into(attached ? path : spec.path, start + keep_from, keep_bytes, voxels.data());
      check_finite_floats(voxels.data(), voxels.size(), spec.path, spec.dims, z_begin * plane);
      return voxels;
    }
    kept = read_range(attached ? path : spec.path, start + keep_from, keep_bytes);
  } else if (spec.encoding == Encoding::Compressed && spec.line_skip == 0 && spec.byte_skip >= 0) {
    // Compressed: the whole stream is inflated (so its size and integrity are checked as a
    // whole read checks them), in pieces, keeping only the planes' bytes.
    const std::string file =
        attached ? read_file(path, read_bound) : read_data_file(spec.path, path, data_field, read_bound);
    const std::string_view compressed =
        attached ? std::string_view(file).substr(std::min<std::size_t>(info.data_offset, file.size())) : file;
    const std::size_t total = inflated_size(nbytes, spec);
    InflatedRange r = inflate_range(compressed, total, std::size_t(spec.byte_skip) + keep_from, keep_bytes, spec.path);
    check_inflated(r.total, total, r.complete, spec);
    kept = std::move(r.kept);
  } else {
    // ASCII or line-skipped data: decoded whole, the planes copied out.
    std::vector<float> all = read_header_payload(path, info, spec, read_bound, data_field);
    return std::vector<float>(all.begin() + std::ptrdiff_t(z_begin * plane),
                              all.begin() + std::ptrdiff_t(z_end * plane));
  }
  return convert_voxels(reinterpret_cast<const unsigned char*>(kept.data()), (z_end - z_begin) * plane, spec.type,
                        spec.big_endian, spec.path, spec.dims, true, z_begin * plane);
}

}  // namespace fwvr::io
