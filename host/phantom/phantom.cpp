// Built-in analytic phantoms: point values, exact line integrals and exact projections.
#include "fwvr/phantom.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>

#include "fwvr/error.hpp"

namespace fwvr {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSqrt2Pi = 2.50662827463100050242;

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

// Ellipsoid-local coordinates scaled by the semi-axes: w = D⁻¹ Rᵀ x, R the rotation about z
// by an angle with cosine c and sine s.
Vec3 to_unit_sphere(const Ellipsoid& e, double c, double s, const Vec3& x) {
  return {(c * x[0] + s * x[1]) / e.semi_axes[0], (-s * x[0] + c * x[1]) / e.semi_axes[1], x[2] / e.semi_axes[2]};
}
Vec3 to_unit_sphere(const Ellipsoid& e, const Vec3& x) {
  return to_unit_sphere(e, std::cos(e.angle), std::sin(e.angle), x);
}

bool inside(const Ellipsoid& e, double c, double s, const Vec3& p) {
  const Vec3 w = to_unit_sphere(e, c, s, sub(p, e.centre));
  return dot(w, w) <= 1.0;
}

double gaussian_value(const Gaussian& g, const Vec3& p) {
  const Vec3 x = sub(p, g.centre);
  return g.amplitude * std::exp(-dot(x, x) / (2.0 * g.sigma * g.sigma));
}

// An ellipsoid with its rotation evaluated once and its axis-aligned bounding box
// (half-widths, widened by a relative 1e-9 so that points outside it are outside the
// ellipsoid in the rounded point test too).
struct PreparedEllipsoid {
  const Ellipsoid* e;
  double c, s;
  Vec3 half;
};
PreparedEllipsoid prepare(const Ellipsoid& e) {
  PreparedEllipsoid p{&e, std::cos(e.angle), std::sin(e.angle), {}};
  const double a = e.semi_axes[0], b = e.semi_axes[1];
  constexpr double kWiden = 1.0 + 1e-9;
  p.half = {std::hypot(a * p.c, b * p.s) * kWiden, std::hypot(a * p.s, b * p.c) * kWiden, e.semi_axes[2] * kWiden};
  return p;
}

// Length of the chord of the line o + t·d (|d| = 1) through the ellipsoid, in world units.
double chord_length(const Ellipsoid& e, const Vec3& o, const Vec3& d) {
  const Vec3 w0 = to_unit_sphere(e, sub(o, e.centre));
  const Vec3 w1 = to_unit_sphere(e, d);
  // |w0 + t w1|² = 1  ⇔  A t² + 2 B t + C = 0; the chord spans 2·sqrt(B² - A C)/A in t.
  const double a = dot(w1, w1);
  const double b = dot(w0, w1);
  const double c = dot(w0, w0) - 1.0;
  const double disc = b * b - a * c;
  if (!(disc > 0.0) || !(a > 0.0)) return 0.0;
  return 2.0 * std::sqrt(disc) / a;
}

void check_ellipsoid(const Ellipsoid& e) {
  for (double a : e.semi_axes)
    if (!(a > 0.0) || !std::isfinite(a))
      fail(ErrorKind::Usage, "phantom: ellipsoid semi-axes must be positive and finite");
}

}  // namespace

double Phantom::value(const Vec3& p) const {
  double f = 0.0;
  for (const Ellipsoid& e : ellipsoids)
    if (inside(e, std::cos(e.angle), std::sin(e.angle), p)) f += e.density;
  for (const Gaussian& g : gaussians) f += gaussian_value(g, p);
  return f;
}

double Phantom::line_integral(const Vec3& origin, const Vec3& direction) const {
  // ∫ f(o + t·d) dt. For |d| ≠ 1 the substitution t' = |d|·t gives (1/|d|) × the unit-speed integral.
  const double len = std::sqrt(dot(direction, direction));
  if (!(len > 0.0) || !std::isfinite(len))
    fail(ErrorKind::Usage, "phantom: line integral needs a non-zero, finite direction");
  const Vec3 d{direction[0] / len, direction[1] / len, direction[2] / len};
  double sum = 0.0;
  for (const Ellipsoid& e : ellipsoids) {
    check_ellipsoid(e);
    sum += e.density * chord_length(e, origin, d);
  }
  for (const Gaussian& g : gaussians) {
    // Distance² from the centre to the line, via the perpendicular component (no cancellation
    // of |x|² - (x·d)² for lines close to the centre).
    const Vec3 x = sub(origin, g.centre);
    const double along = dot(x, d);
    const Vec3 perp{x[0] - along * d[0], x[1] - along * d[1], x[2] - along * d[2]};
    sum += g.amplitude * g.sigma * kSqrt2Pi * std::exp(-dot(perp, perp) / (2.0 * g.sigma * g.sigma));
  }
  return sum / len;
}

Image Phantom::project(const View& view, const ImageGeometry& geometry) const {
  if (geometry.width <= 0 || geometry.height <= 0)
    fail(ErrorKind::Usage, "phantom: image size must be positive, got " + std::to_string(geometry.width) + "x" +
                               std::to_string(geometry.height));
  if (!(geometry.pixel > 0.0) || !std::isfinite(geometry.pixel))
    fail(ErrorKind::Usage, "phantom: pixel spacing must be positive, got " + std::to_string(geometry.pixel));
  for (const Ellipsoid& e : ellipsoids) check_ellipsoid(e);

  Image image(geometry.width, geometry.height);
  const Vec3 d = view.direction();
  const Vec3 u = view.u();
  const Vec3 v = view.v();
  const Vec3 o = view.isocenter ? *view.isocenter : Vec3{0, 0, 0};  // the phantom lives in world coordinates
  const int height = geometry.height;
  const int width = geometry.width;
#pragma omp parallel for schedule(dynamic, 4)
  for (int r = 0; r < height; ++r) {
    const double ro = geometry.row_offset(r);
    for (int c = 0; c < width; ++c) {
      const double co = geometry.column_offset(c);
      const Vec3 s{o[0] + co * u[0] + ro * v[0], o[1] + co * u[1] + ro * v[1], o[2] + co * u[2] + ro * v[2]};
      image.at(r, c) = static_cast<float>(line_integral(s, d));
    }
  }
  return image;
}

// 3-D Shepp–Logan, "Modified Shepp-Logan" (contrast of P. Toft, "The Radon Transform", 1996,
// pp. 199–200) as tabulated in M. Schabel's MATLAB phantom3d (MATLAB Central File Exchange
// #9416), which extends the 2-D table of Shepp & Logan (1974) / Kak & Slaney ("Principles of
// Computerized Tomographic Imaging", 1988) to ellipsoids in [-1, 1]³:
//
//      A      a     b     c     x0      y0      z0    phi  theta  psi   (degrees)
//      1   .6900  .920  .810     0       0       0      0     0     0
//    -.8   .6624  .874  .780     0   -.0184      0      0     0     0
//    -.2   .1100  .310  .220   .22       0       0    -18     0    10
//    -.2   .1600  .410  .280  -.22       0       0     18     0    10
//     .1   .2100  .250  .410     0     .35    -.15      0     0     0
//     .1   .0460  .046  .050     0      .1     .25      0     0     0
//     .1   .0460  .046  .050     0     -.1     .25      0     0     0
//     .1   .0460  .023  .050  -.08   -.605      0      0     0     0
//     .1   .0230  .023  .020     0   -.606      0      0     0     0
//     .1   .0230  .046  .020   .06   -.605      0      0     0     0
//
// phantom3d's z-x-z Euler rotation with theta = 0 is a single rotation about z by phi + psi,
// so every row is representable by Ellipsoid::angle. phantom3d tests
// |D⁻¹(M·p) - D⁻¹c0| ≤ 1 with M = R(phi+psi)ᵀ, i.e. c0 is given in the rotated frame; the
// world centre is therefore R(phi+psi)·c0 (this only moves ellipsoids 3 and 4). With that,
// value() reproduces phantom3d point for point on [-1, 1]³ (scaled here by extent/2).
Phantom shepp_logan_phantom(double extent) {
  if (!(extent > 0.0) || !std::isfinite(extent)) fail(ErrorKind::Usage, "shepp-logan phantom: extent must be positive");
  struct Row {
    double density, a, b, c, x0, y0, z0, phi_deg, psi_deg;
  };
  static constexpr Row kTable[] = {
      {1.0, .6900, .920, .810, 0.0, 0.0, 0.0, 0.0, 0.0},    {-.8, .6624, .874, .780, 0.0, -.0184, 0.0, 0.0, 0.0},
      {-.2, .1100, .310, .220, .22, 0.0, 0.0, -18.0, 10.0}, {-.2, .1600, .410, .280, -.22, 0.0, 0.0, 18.0, 10.0},
      {.1, .2100, .250, .410, 0.0, .35, -.15, 0.0, 0.0},    {.1, .0460, .046, .050, 0.0, .1, .25, 0.0, 0.0},
      {.1, .0460, .046, .050, 0.0, -.1, .25, 0.0, 0.0},     {.1, .0460, .023, .050, -.08, -.605, 0.0, 0.0, 0.0},
      {.1, .0230, .023, .020, 0.0, -.606, 0.0, 0.0, 0.0},   {.1, .0230, .046, .020, .06, -.605, 0.0, 0.0, 0.0},
  };
  const double scale = extent / 2.0;
  Phantom p;
  p.name = "shepp-logan";
  for (const Row& row : kTable) {
    const double angle = (row.phi_deg + row.psi_deg) * kPi / 180.0;
    const double ca = std::cos(angle);
    const double sa = std::sin(angle);
    Ellipsoid e;
    e.centre = {scale * (ca * row.x0 - sa * row.y0), scale * (sa * row.x0 + ca * row.y0), scale * row.z0};
    e.semi_axes = {scale * row.a, scale * row.b, scale * row.c};
    e.angle = angle;
    e.density = row.density;
    p.ellipsoids.push_back(e);
  }
  return p;
}

// Eight isotropic Gaussian blobs, deterministic in `seed` on every platform: std::mt19937's
// raw output is fixed by the C++ standard, and the uniform variates are formed here
// explicitly (std::uniform_real_distribution is implementation-defined).
//   σ ∈ [2, 5]·extent/64 (σ_min = 2·extent/64: at extent = N, spacing 1 that is 2 voxels, and
//     still 1 voxel at spacing 2, where the Riemann sum along an axis matches the integral
//     to ~2·exp(-2π²σ²/h²) < 1e-8 relative),
//   amplitude ∈ [0.5, 1.5],
//   every centre coordinate within ±(extent/2 - 6σ), so each blob is ≥ 6σ inside every face:
//     its value there is ≤ exp(-18) ≈ 1.5e-8 of its peak, and the part of a line integral
//     beyond a face is ≤ erfc(6/√2)/2 ≈ 1e-9 of the whole.
Phantom gaussians_phantom(double extent, unsigned seed) {
  if (!(extent > 0.0) || !std::isfinite(extent)) fail(ErrorKind::Usage, "gaussians phantom: extent must be positive");
  std::mt19937 rng(seed);
  // Uniform on (0, 1) from one raw 32-bit draw: (x + 0.5) / 2³².
  auto uniform = [&rng]() { return (static_cast<double>(static_cast<std::uint32_t>(rng())) + 0.5) / 4294967296.0; };
  constexpr int kBlobs = 8;
  const double unit = extent / 64.0;
  Phantom p;
  p.name = "gaussians";
  for (int n = 0; n < kBlobs; ++n) {
    Gaussian g;
    g.sigma = unit * (2.0 + 3.0 * uniform());
    g.amplitude = 0.5 + uniform();
    const double half = extent / 2.0 - 6.0 * g.sigma;  // ≥ extent/32 > 0
    for (double& c : g.centre) c = half * (2.0 * uniform() - 1.0);
    p.gaussians.push_back(g);
  }
  return p;
}

Volume sample_phantom(const Phantom& phantom, std::array<std::size_t, 3> dims, std::array<double, 3> spacing,
                      std::size_t z_begin, std::size_t z_end) {
  for (int a = 0; a < 3; ++a) {
    if (dims[a] == 0) fail(ErrorKind::Usage, "phantom: volume dimensions must be positive");
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
      fail(ErrorKind::Usage, "phantom: voxel spacing must be positive, got " + std::to_string(spacing[a]));
  }
  z_end = std::min(z_end, dims[2]);
  if (z_begin > z_end)
    fail(ErrorKind::Usage, "phantom: planes " + std::to_string(z_begin) + ".." + std::to_string(z_end) + " of " +
                               std::to_string(dims[2]));
  Volume vol;
  vol.dims = dims;
  vol.spacing = spacing;
  vol.voxels.assign(dims[0] * dims[1] * (z_end - z_begin), 0.0f);
  vol.source = phantom.name.empty() ? std::string("phantom") : "phantom:" + phantom.name;
  vol.stored_type = "float";
  // Point sampling at voxel centres with the same ellipsoid point test as Phantom::value
  // (each ellipsoid's rotation evaluated once, the test skipped outside its bounding box),
  // accumulated per voxel in the same order as value().
  std::vector<PreparedEllipsoid> prepared;
  for (const Ellipsoid& e : phantom.ellipsoids) prepared.push_back(prepare(e));
  const auto nx = dims[0];
  std::vector<double> xs(nx);
  for (std::size_t i = 0; i < nx; ++i) xs[i] = vol.world(0, static_cast<double>(i));
  // Gaussians factor as exp(-dx²/2σ²)·exp(-(dy²+dz²)/2σ²): the x factors are tabulated once
  // (this differs from value()'s single exp by a few double ulps, far below float storage).
  const std::size_t ng = phantom.gaussians.size();
  std::vector<double> gx(ng * nx);
  for (std::size_t n = 0; n < ng; ++n) {
    const Gaussian& g = phantom.gaussians[n];
    for (std::size_t i = 0; i < nx; ++i) {
      const double dx = xs[i] - g.centre[0];
      gx[n * nx + i] = std::exp(-(dx * dx) / (2.0 * g.sigma * g.sigma));
    }
  }
  const auto ny = static_cast<std::int64_t>(dims[1]);
  const auto nz = static_cast<std::int64_t>(z_end - z_begin);
  const std::int64_t rows = ny * nz;
#pragma omp parallel
  {
    std::vector<double> acc(nx);
#pragma omp for schedule(dynamic, 4)
    for (std::int64_t jk = 0; jk < rows; ++jk) {
      const auto j = static_cast<std::size_t>(jk % ny);
      const auto k = z_begin + static_cast<std::size_t>(jk / ny);
      const double y = vol.world(1, static_cast<double>(j));
      const double z = vol.world(2, static_cast<double>(k));
      std::fill(acc.begin(), acc.end(), 0.0);
      for (const PreparedEllipsoid& pe : prepared) {
        const Ellipsoid& e = *pe.e;
        if (std::abs(y - e.centre[1]) > pe.half[1] || std::abs(z - e.centre[2]) > pe.half[2]) continue;
        for (std::size_t i = 0; i < nx; ++i) {
          if (std::abs(xs[i] - e.centre[0]) > pe.half[0]) continue;
          if (inside(e, pe.c, pe.s, {xs[i], y, z})) acc[i] += e.density;
        }
      }
      for (std::size_t n = 0; n < ng; ++n) {
        const Gaussian& g = phantom.gaussians[n];
        const double dy = y - g.centre[1], dz = z - g.centre[2];
        const double eyz = g.amplitude * std::exp(-(dy * dy + dz * dz) / (2.0 * g.sigma * g.sigma));
        const double* ex = &gx[n * nx];
        for (std::size_t i = 0; i < nx; ++i) acc[i] += eyz * ex[i];
      }
      float* row = vol.voxels.data() + nx * (j + dims[1] * (k - z_begin));
      for (std::size_t i = 0; i < nx; ++i) row[i] = static_cast<float>(acc[i]);
    }
  }
  return vol;
}

bool parse_phantom_spec(const std::string& spec, Phantom& phantom, Volume& volume, bool sample) {
  constexpr std::string_view kPrefix = "phantom:";
  const std::string_view text(spec);
  if (text.substr(0, kPrefix.size()) != kPrefix) return false;
  std::string_view rest = text.substr(kPrefix.size());
  std::string_view name = rest;
  std::size_t n = 64;
  if (const auto colon = rest.find(':'); colon != std::string_view::npos) {
    name = rest.substr(0, colon);
    const std::string_view size = rest.substr(colon + 1);
    unsigned long long value = 0;
    const auto [end, ec] = std::from_chars(size.data(), size.data() + size.size(), value);
    if (size.empty() || ec != std::errc() || end != size.data() + size.size() || value < 8 || value > 1024)
      fail(ErrorKind::Usage,
           "phantom spec '" + spec + "': size '" + std::string(size) + "' must be an integer from 8 to 1024");
    n = static_cast<std::size_t>(value);
  }
  const auto extent = static_cast<double>(n);
  if (name == "shepp-logan") {
    phantom = shepp_logan_phantom(extent);
  } else if (name == "gaussians") {
    phantom = gaussians_phantom(extent);
  } else {
    fail(ErrorKind::Usage,
         "phantom spec '" + spec + "': unknown phantom '" + std::string(name) + "' (known: shepp-logan, gaussians)");
  }
  volume = sample_phantom(phantom, {n, n, n}, {1.0, 1.0, 1.0}, 0, sample ? n : 0);
  volume.source = spec;
  volume.stored_type = "float";
  return true;
}

}  // namespace fwvr
