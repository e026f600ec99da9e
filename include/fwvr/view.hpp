#pragma once
// View directions and image geometry, exactly as docs/contract.md fixes them.
//   d = (sinθ cosφ, sinθ sinφ, cosθ)   ray direction
//   u = (-sinφ, cosφ, 0)               image columns (x-y plane, as in the paper)
//   v = u × d = (cosθ cosφ, cosθ sinφ, -sinθ)   image rows
// Pixel (r, c) is the ray through s = iso + (c-(W-1)/2)·Δ·u + (r-(H-1)/2)·Δ·v, iso the
// isocentre (default: the centre of the volume's world bounding box).
// All of it is in world coordinates (LPS); the renderers fold the volume's direction matrix
// and the isocentre's offset into an index-frame view (index_view below), at no cost.
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include "fwvr/export.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

using Vec3 = std::array<double, 3>;

// An explicit orthonormal view basis: ray direction d, image columns u, image rows v.
struct FWVR_API ViewBasis {
  Vec3 d, u, v;
};

struct FWVR_API View {
  double theta = 0.0;  // radians, [0, π]
  double phi = 0.0;    // radians, [0, 2π)
  // The image centre's ray passes through this world point; unset: the volume's world centre.
  std::optional<Vec3> isocenter;
  // Replaces θ, φ's basis when set (any orthonormal d, u, v; a mirrored one too).
  std::optional<ViewBasis> basis;
  // True when d, u, v and the isocentre are already in the volume's centred index frame
  // (Volume::world): the renderers then use them as they are. index_view() sets it; the
  // view-interpolation stack's grid views are index-frame views.
  bool index_frame = false;

  View() = default;
  View(double theta_rad, double phi_rad) : theta(theta_rad), phi(phi_rad) {}

  static View degrees(double theta_deg, double phi_deg) {
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    return View{theta_deg * kDeg, phi_deg * kDeg};
  }
  Vec3 direction() const {
    if (basis) return basis->d;
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
  }
  Vec3 u() const { return basis ? basis->u : Vec3{-std::sin(phi), std::cos(phi), 0.0}; }
  Vec3 v() const {
    if (basis) return basis->v;
    return {std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), -std::sin(theta)};
  }
  // The isocentre of an index-frame view (its offset from the volume's centre), else 0.
  Vec3 centre() const { return index_frame && isocenter ? *isocenter : Vec3{0.0, 0.0, 0.0}; }
};

// The index-frame view of a world view of a volume with direction matrix `direction` and world
// centre `world_centre`: d, u, v → Dᵀd, Dᵀu, Dᵀv, and the isocentre → Dᵀ(iso − centre). Exact:
// the rotation becomes the slice's direction in index space, the offset an in-plane phase ramp.
// An index-frame view is returned unchanged.
FWVR_API View index_view(const View& world, const Mat3& direction, const Vec3& world_centre);
FWVR_API View index_view(const View& world, const Volume& volume);
// The named patient views (docs/contract.md; docs/geometry.md): AP, PA, LL, RL, SI, IS, as θ, φ.
// Empty for any other name.
FWVR_API std::optional<View> named_view(const std::string& name);

// The largest image side any renderer accepts (and the largest default it picks).
constexpr int kMaxImageSide = 16384;

struct FWVR_API ImageGeometry {
  int width = 0;       // W columns
  int height = 0;      // H rows
  double pixel = 0.0;  // Δ, world units per pixel

  // World offset of column c along u, and of row r along v.
  double column_offset(double c) const { return (c - (width - 1) / 2.0) * pixel; }
  double row_offset(double r) const { return (r - (height - 1) / 2.0) * pixel; }

  // This geometry asked for at another pixel size and/or size (0 keeps what is there): a new
  // pixel size alone keeps the field of view (W = H = ⌈W·Δ / Δ'⌉); a new W × H replaces it.
  ImageGeometry resized(double new_pixel, int new_width = 0, int new_height = 0) const {
    ImageGeometry g = *this;
    if (new_pixel > 0) {
      g.pixel = new_pixel;
      // In double and clamped: a tiny pixel asks for more than kMaxImageSide (refused by name
      // later), never for an int overflow.
      const double side = std::ceil(width * pixel / new_pixel - 1e-9);
      g.width = g.height = side >= 1 && side <= kMaxImageSide ? int(side)
                           : side > kMaxImageSide             ? kMaxImageSide + 1
                                                              : 1;
    }
    if (new_width > 0) {
      g.width = new_width;
      g.height = new_height;
    }
    return g;
  }
};

}  // namespace fwvr
