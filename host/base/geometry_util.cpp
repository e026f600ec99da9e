#include "base/geometry_util.hpp"

#include <cmath>
#include <sstream>

#include "base/messages.hpp"

namespace fwvr::base {

Mat3 unit_columns(const std::array<std::array<double, 3>, 3>& columns, std::array<double, 3>& lengths,
                  const std::string& path, const std::string& what) {
  Mat3 d{};
  for (int c = 0; c < 3; ++c) {
    const auto& v = columns[std::size_t(c)];
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(n > 0) || !std::isfinite(n))
      data_error(path, what + ": vector " + std::to_string(c) + " has zero or non-finite length");
    lengths[std::size_t(c)] = n;
    for (int r = 0; r < 3; ++r) d[std::size_t(3 * r + c)] = v[std::size_t(r)] / n;
  }
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      double dot = 0;
      for (int r = 0; r < 3; ++r) dot += d[std::size_t(3 * r + a)] * d[std::size_t(3 * r + b)];
      if (std::fabs(dot) > 1e-4)
        data_error(path, what + ": axes " + std::to_string(a) + " and " + std::to_string(b) +
                             " are not orthogonal (cosine " + std::to_string(dot) +
                             "; sheared grids are not supported)");
    }
  return d;
}

void flip_world_axes(std::array<double, 3>& origin, Mat3& direction, bool flip_x, bool flip_y, bool flip_z) {
  const bool flip[3] = {flip_x, flip_y, flip_z};
  for (int r = 0; r < 3; ++r) {
    if (!flip[r]) continue;
    origin[std::size_t(r)] = -origin[std::size_t(r)];
    for (int c = 0; c < 3; ++c) direction[std::size_t(3 * r + c)] = -direction[std::size_t(3 * r + c)];
  }
}

std::array<double, 3> centred_origin(const Mat3& direction, const std::array<double, 3>& spacing,
                                     const std::array<std::size_t, 3>& dims) {
  std::array<double, 3> o{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      o[std::size_t(r)] -=
          direction[std::size_t(3 * r + c)] * spacing[std::size_t(c)] * (double(dims[std::size_t(c)]) - 1) / 2;
  return o;
}

std::string vector_text(const std::array<double, 3>& v) {
  std::ostringstream o;
  o.precision(10);
  o << "(" << v[0] << ", " << v[1] << ", " << v[2] << ")";
  return o.str();
}

}  // namespace fwvr::base
