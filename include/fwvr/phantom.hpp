#pragma once
// Built-in phantoms with exact X-ray projections (world units, docs/contract.md conventions).
// A phantom is a continuous function described by primitives in world coordinates;
// sampling it at voxel centres gives a Volume, and its line integrals are analytic.
#include <cstdint>
#include <string>
#include <vector>

#include "fwvr/export.hpp"
#include "fwvr/image.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

struct FWVR_API Ellipsoid {  // value `density` inside ((R^T(p-c))/a)² ≤ 1, R rotation about z by `angle`
  Vec3 centre;
  Vec3 semi_axes;
  double angle = 0;  // radians, rotation about z
  double density = 1;
};

struct FWVR_API Gaussian {  // amplitude · exp(-|p-c|²/(2σ²)) (isotropic in world units)
  Vec3 centre;
  double sigma = 1;
  double amplitude = 1;
};

struct FWVR_API Phantom {
  std::string name;
  std::vector<Ellipsoid> ellipsoids;  // summed
  std::vector<Gaussian> gaussians;    // summed

  double value(const Vec3& p) const;                                      // f(p)
  double line_integral(const Vec3& origin, const Vec3& direction) const;  // ∫ f(o + t d) dt (exact; /|d| if |d| ≠ 1)
  Image project(const View& view, const ImageGeometry& geometry) const;   // exact image (docs/contract.md pixel rays)
};

// 3-D Shepp–Logan head: the 10-ellipsoid "Modified Shepp-Logan" table (Toft's contrast:
// densities 1, -0.8, -0.2, -0.2, 0.1 ×6) of MATLAB phantom3d, which extends Shepp & Logan /
// Kak & Slaney to 3-D, defined on [-1, 1]³ and scaled by extent/2 (see phantom.cpp).
FWVR_API Phantom shepp_logan_phantom(double extent);
// Eight Gaussian blobs, deterministic in `seed` on every platform: σ ∈ [2, 5]·extent/64
// (σ_min = 2·extent/64), amplitudes in [0.5, 1.5], every blob ≥ 6σ inside every face of
// [-extent/2, extent/2]³ (value there ≤ exp(-18) ≈ 1.5e-8 of its peak).
FWVR_API Phantom gaussians_phantom(double extent, unsigned seed = 1);

// Samples a phantom at voxel centres of an Nx×Ny×Nz grid with the given spacing (point
// sampling, no anti-aliasing). Throws Error(Usage) for zero dims or non-positive spacing.
// `z_begin`, `z_end`: only those z-planes are sampled and held in `voxels` (a spectrum
// split's slab, SpectrumPartition::slab_input; dims stay the whole grid's); the default is
// every plane.
FWVR_API Volume sample_phantom(const Phantom& phantom, std::array<std::size_t, 3> dims, std::array<double, 3> spacing,
                               std::size_t z_begin = 0, std::size_t z_end = SIZE_MAX);

// "phantom:NAME[:N]" (NAME: shepp-logan, gaussians) → true and fills phantom/volume with
// extent N, spacing 1, N³ voxels (N default 64, 8 ≤ N ≤ 1024); other strings → false.
// Unknown names or bad N throw Error(Usage).
// With `sample` false the volume is its header only (dims, spacing, source; no voxels).
FWVR_API bool parse_phantom_spec(const std::string& spec, Phantom& phantom, Volume& volume, bool sample = true);

}  // namespace fwvr
