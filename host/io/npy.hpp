#pragma once
// NumPy .npy format: header parsing and writing (internal).
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "io/voxel_convert.hpp"

namespace fwvr::io {

struct NpyHeader {
  std::vector<std::size_t> shape;  // as in the file (C order: last axis fastest)
  VoxelType type = VoxelType::Float;
  bool big_endian = false;
  bool fortran_order = false;
  std::size_t data_offset = 0;
  std::string descr;
};

// Parses the magic, version (1.0, 2.0, 3.0) and header dict. Throws Error(Data) naming `path`.
NpyHeader parse_npy(std::string_view bytes, const std::string& path);

// A version 1.0 header for a little-endian array (descr e.g. "<f4"), padded to 64 bytes.
std::string npy_header(const std::string& descr, const std::vector<std::size_t>& shape);

}  // namespace fwvr::io
