#pragma once
// Element types on disk and their conversion to float (endian swap, range and NaN/Inf check).
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fwvr::io {

enum class VoxelType { UInt8, Int8, UInt16, Int16, UInt32, Int32, UInt64, Int64, Float, Double };

std::size_t type_size(VoxelType t);
const char* type_name(VoxelType t);  // canonical: uint8 int8 uint16 int16 uint32 int32 uint64 int64 float double
std::optional<VoxelType> type_from_name(std::string_view canonical);

// NRRD type names with all synonyms ("unsigned short", "ushort", "uint16_t", ...), case-insensitive.
std::optional<VoxelType> nrrd_type(std::string_view name);
// MetaImage ElementType (MET_UCHAR, ...).
std::optional<VoxelType> metaimage_type(std::string_view name);

// Converts `count` elements of type `t` (stored big- or little-endian) at `data` to float.
// With check_finite, a NaN/Inf element (or a value outside float's range) throws
// Error(Data) naming `path` and the first bad voxel's index (and x, y, z from `dims`);
// `first_index`: the index of data's first element in the volume (a reader of some planes).
std::vector<float> convert_voxels(const unsigned char* data, std::size_t count, VoxelType t, bool big_endian,
                                  const std::string& path, const std::array<std::size_t, 3>& dims,
                                  bool check_finite = true, std::size_t first_index = 0);

// Throws Error(Data) naming the first non-finite value of `count` floats, the first of which
// is voxel `first_index` (a raw float volume read in place).
void check_finite_floats(const float* values, std::size_t count, const std::string& path,
                         const std::array<std::size_t, 3>& dims, std::size_t first_index = 0);
// Throws Error(Data) naming the first non-finite value (used after ASCII parsing).
void check_finite_values(const std::vector<float>& values, const std::string& path,
                         const std::array<std::size_t, 3>& dims);

}  // namespace fwvr::io
