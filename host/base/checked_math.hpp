#pragma once
// Size arithmetic that reports overflow instead of wrapping, and the header dimension check
// built on it.
#include <array>
#include <cstddef>
#include <optional>
#include <string>

namespace fwvr::base {

// Checked size arithmetic: nullopt on overflow.
std::optional<std::size_t> checked_mul(std::size_t a, std::size_t b);
std::optional<std::size_t> checked_add(std::size_t a, std::size_t b);

// Validates dims from a header: every size > 0, product without overflow and <= kMaxVoxels,
// and the byte count (voxels * element_size) representable. Returns the voxel count.
std::size_t checked_voxel_count(const std::string& path, const std::string& field,
                                const std::array<std::size_t, 3>& dims, std::size_t element_size);

// Error(Usage) naming `path` unless z-planes [z_begin, z_end) lie within `depth` planes (the
// readers of a slab).
void check_plane_range(const std::string& path, std::size_t z_begin, std::size_t z_end, std::size_t depth);

}  // namespace fwvr::base
