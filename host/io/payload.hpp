#pragma once
// Decoding the voxel payload that a header describes: line/byte skips, decompression,
// exact size check, ASCII numbers, conversion to float.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fwvr/io.hpp"
#include "fwvr/volume.hpp"
#include "io/voxel_convert.hpp"

namespace fwvr::io {

enum class Encoding { Raw, Compressed, Ascii };

struct PayloadSpec {
  std::string path;  // the file holding the payload (named in messages)
  Encoding encoding = Encoding::Raw;
  VoxelType type = VoxelType::Float;
  bool big_endian = false;
  std::array<std::size_t, 3> dims{0, 0, 0};
  std::size_t line_skip = 0;   // lines skipped before the (compressed) data
  std::int64_t byte_skip = 0;  // bytes skipped (after decompression); -1: data ends the file (raw)
};

// `bytes` is everything after the header (attached) or the whole data file (detached).
// The payload must hold exactly the number of bytes the header implies: truncated and
// oversized data both throw Error(Data) naming spec.path and both sizes.
std::vector<float> decode_payload(std::string_view bytes, const PayloadSpec& spec);

// Checks, before anything is read, that `available` bytes (the data file, or what follows
// an attached header) can hold what the header promises: exactly, for raw data without a
// line skip; within a bound for compressed, ASCII or line-skipped data. Error(Data) naming
// spec.path and both sizes. Returns the most bytes the payload may take (the read bound).
std::uint64_t check_payload_size(std::uint64_t available, const PayloadSpec& spec);

// The header's fields as a Volume without voxels (what the memory plan needs).
Volume header_volume(const std::string& path, const HeaderInfo& info);
// A header's voxels: attached ones from `info.data_offset` of `path`, else the detached data
// file `spec.path` (named by header field `data_field` in errors), read up to `read_bound`.
std::vector<float> read_header_payload(const std::string& path, const HeaderInfo& info, const PayloadSpec& spec,
                                       std::uint64_t read_bound, const char* data_field);

// The same voxels' z-planes [z_begin, z_end) only (what decode_payload gives for them),
// without holding the rest: raw data is read from its place in the file; compressed data is
// inflated in pieces and only the planes' bytes kept (the whole stream still inflated, so
// its size and integrity are checked as a whole read checks them); ASCII or line-skipped
// data is decoded whole and the planes copied out.
std::vector<float> read_header_payload_planes(const std::string& path, const HeaderInfo& info, const PayloadSpec& spec,
                                              std::uint64_t read_bound, const char* data_field, std::size_t z_begin,
                                              std::size_t z_end);

}  // namespace fwvr::io
