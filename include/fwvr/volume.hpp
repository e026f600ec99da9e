#pragma once
// A scalar volume on a regular grid, stored V[z][y][x] (x fastest), with its index-to-world
// transform (DESIGN.md "Conventions/Volume"): voxel (i, j, k) sits at
//   p = o + D·diag(sx, sy, sz)·(i, j, k),   world in LPS as in ITK and DICOM,
// D's columns the unit directions of the x, y, z index axes. A volume whose file gave no
// transform (`has_transform == false`: .npy, .raw, phantoms) is the centred identity:
// D = I and o puts the volume's centre at the world origin, as before geometry existed.
#include <array>
#include <cstddef>
#include <string>
#include <vector>
#include "fwvr/export.hpp"

namespace fwvr {

// 3×3 matrix, row-major: m[3·r + c]. A direction matrix's column c is index axis c's direction.
using Mat3 = std::array<double, 9>;
constexpr Mat3 kIdentity3{1, 0, 0, 0, 1, 0, 0, 0, 1};

struct FWVR_API Volume {
  std::array<std::size_t, 3> dims{0, 0, 0};      // Nx, Ny, Nz
  std::array<double, 3> spacing{1.0, 1.0, 1.0};  // sx, sy, sz (world units per voxel)
  std::vector<float> voxels;                     // Nx*Ny*Nz values, x fastest
  std::string source;                            // where it came from (file path or phantom spec)
  std::string stored_type = "float";             // element type on disk: uint8, int16, float, ...
  // The index-to-world transform, used only when has_transform (else the centred identity).
  bool has_transform = false;
  std::array<double, 3> origin{0.0, 0.0, 0.0};  // o: world position of voxel (0, 0, 0)
  Mat3 direction = kIdentity3;                  // D: orthonormal (a reflection allowed)
  // Voxels held elsewhere (a NumPy array's buffer, a mapped file): when set, the library reads
  // count() floats, x fastest, from here instead of `voxels`, without copying them; the owner
  // keeps them alive and unchanged while a renderer or plan is built from this Volume (renderers
  // keep no reference afterwards). The readers fill `voxels`; apply_value_mapping copies the
  // values into `voxels` (and clears this) before it changes them.
  const float* external = nullptr;

  std::size_t count() const { return dims[0] * dims[1] * dims[2]; }
  // The voxel values the library reads: `external` when set, else `voxels`; size() of them is
  // 0 for a header read without its data.
  const float* data() const { return external ? external : voxels.data(); }
  std::size_t size() const { return external ? count() : voxels.size(); }
  std::size_t index(std::size_t i, std::size_t j, std::size_t k) const { return i + dims[0] * (j + dims[1] * k); }
  float at(std::size_t i, std::size_t j, std::size_t k) const { return data()[index(i, j, k)]; }
  float& at(std::size_t i, std::size_t j, std::size_t k) { return voxels[index(i, j, k)]; }
  // Coordinate of voxel index n along axis a in the volume's centred index frame (axes along
  // the index axes, origin at the volume's centre). It is the world coordinate when the
  // volume has no transform; the renderers work in this frame and fold D and o into the view.
  double world(int axis, double n) const { return (n - (static_cast<double>(dims[axis]) - 1.0) / 2.0) * spacing[axis]; }
  // The effective transform: the file's, or the centred identity.
  Mat3 world_direction() const { return has_transform ? direction : kIdentity3; }
  std::array<double, 3> world_origin() const {
    if (has_transform) return origin;
    return {world(0, 0), world(1, 0), world(2, 0)};
  }
  // World position of a (fractional) voxel index.
  std::array<double, 3> world_position(double i, double j, double k) const {
    const Mat3 d = world_direction();
    const std::array<double, 3> o = world_origin(), q{i * spacing[0], j * spacing[1], k * spacing[2]};
    std::array<double, 3> p{};
    for (int r = 0; r < 3; ++r) p[r] = o[r] + d[3 * r] * q[0] + d[3 * r + 1] * q[1] + d[3 * r + 2] * q[2];
    return p;
  }
  // World position of the volume's centre (the centre of its world bounding box, which is
  // the default isocentre).
  std::array<double, 3> world_centre() const {
    return world_position((double(dims[0]) - 1) / 2, (double(dims[1]) - 1) / 2, (double(dims[2]) - 1) / 2);
  }
};

}  // namespace fwvr
