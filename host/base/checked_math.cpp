#include "base/checked_math.hpp"

#include "base/messages.hpp"
#include "fwvr/io.hpp"

namespace fwvr::base {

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

void check_plane_range(const std::string& path, std::size_t z_begin, std::size_t z_end, std::size_t depth) {
  if (z_begin > z_end || z_end > depth)
    usage_error(path, "planes " + std::to_string(z_begin) + ".." + std::to_string(z_end) + " of a volume of " +
                          std::to_string(depth));
}

}  // namespace fwvr::base
