#pragma once
// The exact part of every image: a ray that misses the volume's box integrates nothing, so
// its pixel is 0. The box is taken at its full extent N·s per axis (half a voxel beyond the
// outer voxel centres, and the crop box never shrinks it), so no ray through a non-zero
// voxel is ever cleared; what is cleared is the spectral model's leakage there (copies of
// the volume wrapped by the padded period, interpolation ringing).
#include <array>
#include <cstddef>

#include "fwvr/image.hpp"
#include "fwvr/view.hpp"

namespace fwvr::detail {

// Sets to 0 every pixel of `image` (on `geometry`'s grid, docs/contract.md pixel rays) whose ray
// misses the box [-N s/2, N s/2] per axis, i.e. lies outside the convex polygon its eight
// corners project to.
void zero_outside_shadow(Image& image, const ImageGeometry& geometry, const View& view,
                         const std::array<std::size_t, 3>& dims, const std::array<double, 3>& spacing);
void zero_outside_shadow(float* pixels, const ImageGeometry& geometry, const View& view,
                         const std::array<std::size_t, 3>& dims, const std::array<double, 3>& spacing);
// The same for a box of world extent `extent` per axis, centred on the isocentre.
void zero_outside_box(Image& image, const ImageGeometry& geometry, const View& view,
                      const std::array<double, 3>& extent);
// The same on W·H row-major pixels.
void zero_outside_box(float* pixels, const ImageGeometry& geometry, const View& view,
                      const std::array<double, 3>& extent);
// The shadow as a convex polygon (counter-clockwise, image-plane (u, v) coordinates).
struct ShadowPolygon {
  std::array<double, 12> xy{};  // up to 6 vertices (x0, y0, x1, y1, ...)
  int vertices = 0;
};
ShadowPolygon box_shadow(const View& view, const std::array<double, 3>& extent);
// How far outside an edge a pixel centre may lie and still count as inside (world units).
double shadow_slack(const std::array<double, 3>& extent);

}  // namespace fwvr::detail
