#pragma once
// View directions and image geometry, exactly as DESIGN.md fixes them.
//   d = (sinθ cosφ, sinθ sinφ, cosθ)   ray direction
//   u = (-sinφ, cosφ, 0)               image columns (x-y plane, as in the paper)
//   v = u × d = (cosθ cosφ, cosθ sinφ, -sinθ)   image rows
// Pixel (r, c) is the ray through s = (c-(W-1)/2)·Δ·u + (r-(H-1)/2)·Δ·v.
#include <algorithm>
#include <array>
#include <cmath>
#include "fwvr/export.hpp"

namespace fwvr {

using Vec3 = std::array<double, 3>;

struct FWVR_API View {
  double theta = 0.0;  // radians, [0, π]
  double phi = 0.0;    // radians, [0, 2π)

  static View degrees(double theta_deg, double phi_deg) {
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    return View{theta_deg * kDeg, phi_deg * kDeg};
  }
  Vec3 direction() const { return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)}; }
  Vec3 u() const { return {-std::sin(phi), std::cos(phi), 0.0}; }
  Vec3 v() const { return {std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), -std::sin(theta)}; }
};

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
