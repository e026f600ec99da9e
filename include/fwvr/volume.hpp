#pragma once
// A scalar volume on a regular grid, stored V[z][y][x] (x fastest).
// World position of voxel (i, j, k): ((i-(Nx-1)/2)·sx, (j-(Ny-1)/2)·sy, (k-(Nz-1)/2)·sz),
// so the volume's centre is the world origin (DESIGN.md).
#include <array>
#include <cstddef>
#include <string>
#include <vector>
#include "fwvr/export.hpp"

namespace fwvr {

struct FWVR_API Volume {
  std::array<std::size_t, 3> dims{0, 0, 0};      // Nx, Ny, Nz
  std::array<double, 3> spacing{1.0, 1.0, 1.0};  // sx, sy, sz (world units per voxel)
  std::vector<float> voxels;                     // Nx*Ny*Nz values, x fastest
  std::string source;                            // where it came from (file path or phantom spec)
  std::string stored_type = "float";             // element type on disk: uint8, int16, float, ...

  std::size_t count() const { return dims[0] * dims[1] * dims[2]; }
  std::size_t index(std::size_t i, std::size_t j, std::size_t k) const { return i + dims[0] * (j + dims[1] * k); }
  float at(std::size_t i, std::size_t j, std::size_t k) const { return voxels[index(i, j, k)]; }
  float& at(std::size_t i, std::size_t j, std::size_t k) { return voxels[index(i, j, k)]; }
  // World coordinate of voxel index n along axis a.
  double world(int axis, double n) const { return (n - (static_cast<double>(dims[axis]) - 1.0) / 2.0) * spacing[axis]; }
};

}  // namespace fwvr
