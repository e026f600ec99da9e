// Tests of the analytic phantoms: exact line integrals against numerical quadrature of the
// point values, exact projections against voxel sums, and the docs/contract.md view conventions.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>

#include "fwvr/error.hpp"
#include "fwvr/phantom.hpp"

using namespace fwvr;

namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 unit(Vec3 d) {
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / n, d[1] / n, d[2] / n};
}
Vec3 along(const Vec3& o, const Vec3& d, double t) { return {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]}; }

// Composite Simpson on [a, b] with n (even) intervals.
double simpson(const std::function<double(double)>& f, double a, double b, int n) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0;
}

// Midpoint rule (ray marching) on [a, b] with step h.
double march(const std::function<double(double)>& f, double a, double b, double h) {
  const auto n = static_cast<long>(std::ceil((b - a) / h));
  double s = 0.0;
  for (long i = 0; i < n; ++i) s += f(a + (static_cast<double>(i) + 0.5) * h);
  return s * h;
}

double image_max(const Image& im) {
  double m = 0.0;
  for (float p : im.pixels) m = std::max(m, std::abs(static_cast<double>(p)));
  return m;
}

const std::array<Vec3, 5> kDirections = {Vec3{1, 0, 0}, Vec3{0, 0, 1}, Vec3{0.3, -0.5, 0.8}, Vec3{-1, 2, 0.5},
                                         Vec3{0.1, 0.2, -1}};
const std::array<Vec3, 4> kOrigins = {Vec3{0, 0, 0}, Vec3{3, -2, 1}, Vec3{-7, 5, 4}, Vec3{10, 10, -6}};

}  // namespace

TEST_CASE("Gaussian line integrals match Simpson quadrature of value()", "[phantom]") {
  const double extent = 64.0;
  const Phantom p = gaussians_phantom(extent, 3);
  REQUIRE(p.gaussians.size() == 8);
  // Simpson error for one blob: |E| ≤ (b-a)·h⁴·max|g''''|/180 with g(t) = A·e·exp(-t²/2σ²)
  // (e = exp(-dist²/2σ²)), max|g''''| = 3·A·e/σ⁴ (at t = 0). Relative to its integral
  // A·e·σ·√(2π): rel ≤ (b-a)·h⁴·3/(180·σ⁵·√(2π)); all amplitudes are positive, so the same
  // relative bound with σ = σ_min holds for the sum. Truncation: |t| ≤ 2·extent from the
  // foot point keeps the line ≥ 1.13·extent ≥ 14σ from every centre (|c| ≤ √3/2·extent),
  // so the neglected tails are < 1e-40 relative.
  const double a = -2.0 * extent;
  const double b = 2.0 * extent;
  const int n = 12800;
  const double h = (b - a) / n;
  const double sigma_min = 2.0 * extent / 64.0;
  const double bound = (b - a) * std::pow(h, 4) * 3.0 / (180.0 * std::pow(sigma_min, 5) * std::sqrt(2.0 * kPi));
  REQUIRE(bound < 1e-8);
  for (const Vec3& dir : kDirections) {
    const Vec3 d = unit(dir);
    for (const Vec3& o0 : kOrigins) {
      // Move the origin to the foot of the perpendicular from the world origin.
      const double t0 = o0[0] * d[0] + o0[1] * d[1] + o0[2] * d[2];
      const Vec3 o = along(o0, d, -t0);
      const double exact = p.line_integral(o, d);
      const double numeric = simpson([&](double t) { return p.value(along(o, d, t)); }, a, b, n);
      INFO("direction " << d[0] << "," << d[1] << "," << d[2] << " origin " << o0[0] << "," << o0[1] << "," << o0[2]);
      REQUIRE(exact > 0.0);
      CHECK(std::abs(exact - numeric) <= bound * exact + 1e-12);
      // Parametrisation independence: a shifted origin on the same line gives the same value,
      // and a non-unit direction scales the integral by 1/|d|.
      CHECK(p.line_integral(o0, d) == Approx(exact).epsilon(1e-12));
      CHECK(p.line_integral(o, {2 * d[0], 2 * d[1], 2 * d[2]}) == Approx(exact / 2).epsilon(1e-12));
    }
  }
}

TEST_CASE("A single Gaussian has the closed-form line integral", "[phantom]") {
  Phantom p;
  p.gaussians.push_back({{1.0, -2.0, 0.5}, 3.0, 1.25});
  // Line along z through (1+4, -2, *): distance 4 from the centre.
  const double expected = 1.25 * 3.0 * std::sqrt(2.0 * kPi) * std::exp(-16.0 / 18.0);
  CHECK(p.line_integral({5.0, -2.0, -100.0}, {0, 0, 1}) == Approx(expected).epsilon(1e-14));
  CHECK(p.value({1.0, -2.0, 0.5}) == Approx(1.25).epsilon(1e-15));
}

TEST_CASE("Ellipsoid chords match ray marching of value()", "[phantom]") {
  Phantom p;
  p.ellipsoids.push_back({{1.0, -2.0, 3.0}, {12.0, 5.0, 7.0}, 30.0 * kPi / 180.0, 0.7});
  p.ellipsoids.push_back({{-2.0, 1.0, 0.0}, {4.0, 9.0, 3.0}, -50.0 * kPi / 180.0, -0.3});
  // Midpoint rule on a piecewise-constant integrand: each of an ellipsoid's (at most) two
  // boundary crossings lies in one cell and costs at most h/2 there, so |error| ≤ h·Σ|ρ|.
  const double h = 1e-3;
  const double bound = h * (0.7 + 0.3);
  int hits = 0;
  for (const Vec3& dir : kDirections) {
    const Vec3 d = unit(dir);
    for (const Vec3& o0 : kOrigins) {
      const double t0 = o0[0] * d[0] + o0[1] * d[1] + o0[2] * d[2];
      const Vec3 o = along(o0, d, -t0);
      const double exact = p.line_integral(o, d);
      const double numeric = march([&](double t) { return p.value(along(o, d, t)); }, -40.0, 40.0, h);
      INFO("direction " << d[0] << "," << d[1] << "," << d[2] << " origin " << o0[0] << "," << o0[1] << "," << o0[2]);
      CHECK(std::abs(exact - numeric) <= bound + 1e-9);
      if (exact != 0.0) ++hits;
    }
  }
  CHECK(hits >= 10);  // the rays really exercise the chords
  // A ray that misses gives exactly 0.
  CHECK(p.line_integral({0.0, 0.0, 50.0}, {1, 0, 0}) == 0.0);
}

TEST_CASE("Ellipsoid rotation is counter-clockwise about z", "[phantom]") {
  Phantom p;
  p.ellipsoids.push_back({{0, 0, 0}, {10.0, 1.0, 1.0}, 30.0 * kPi / 180.0, 1.0});
  const double c = std::cos(kPi / 6), s = std::sin(kPi / 6);
  CHECK(p.value({8 * c, 8 * s, 0}) == 1.0);
  CHECK(p.value({8 * c, -8 * s, 0}) == 0.0);
  CHECK(p.value({0, 0, 0.99}) == 1.0);
  CHECK(p.value({0, 0, 1.01}) == 0.0);
  // The chord along the long axis is 2·a.
  CHECK(p.line_integral({0, 0, 0}, {c, s, 0}) == Approx(20.0).epsilon(1e-13));
}

TEST_CASE("A sphere projects to 2·sqrt(R²-ρ²)·density from every view", "[phantom]") {
  const double radius = 10.3, density = 1.5;  // R² = 106.09: no pixel (ρ² integer) grazes the sphere
  Phantom p;
  p.ellipsoids.push_back({{0, 0, 0}, {radius, radius, radius}, 0.4, density});
  const ImageGeometry g{33, 33, 1.0};
  for (const auto& [theta, phi] : {std::pair{0.0, 0.0}, {90.0, 0.0}, {37.0, 211.0}, {180.0, 90.0}, {123.0, 300.0}}) {
    const Image im = p.project(View::degrees(theta, phi), g);
    REQUIRE(im.width == 33);
    REQUIRE(im.height == 33);
    // The centre pixel (16, 16) is the ray through the origin: exactly 2R·density (float storage).
    CHECK(static_cast<double>(im.at(16, 16)) == Approx(2 * radius * density).epsilon(1.2e-7));
    // Every pixel: the image is float, so |error| ≤ 2⁻²⁴·value (+ double rounding).
    for (int r = 0; r < 33; ++r)
      for (int c = 0; c < 33; ++c) {
        const double rho2 = (r - 16.0) * (r - 16.0) + (c - 16.0) * (c - 16.0);
        const double expected = rho2 < radius * radius ? 2 * std::sqrt(radius * radius - rho2) * density : 0.0;
        CHECK(std::abs(im.at(r, c) - expected) <= 6e-8 * expected + 1e-12);
      }
  }
}

namespace {

// Compare project() for θ = 90°, φ = 0 (d = +x, u = +y, v = -z) with Σ_i V[k][j][i]·sx of the
// sampled volume, on rays through voxel centres.
void check_x_sums(const Phantom& p, std::array<std::size_t, 3> dims, std::array<double, 3> sp, ImageGeometry g) {
  const Volume vol = sample_phantom(p, dims, sp);
  REQUIRE(vol.voxels.size() == dims[0] * dims[1] * dims[2]);
  const Image im = p.project(View::degrees(90.0, 0.0), g);
  // Poisson summation: h·Σ_n f(x0 + n·h) = ∫f + 2·Σ_k F(k/h)cos(...), and for a Gaussian
  // F(k/h)/F(0) = exp(-2π²σ²k²/h²). Here σ ≥ 2 (σ_min = 2·extent/64, extent = 64) and
  // h = sx ≤ 2, so the relative error is ≤ 2·exp(-2π²) ≈ 5e-9. The blobs sit ≥ 6σ inside the
  // faces, so truncating the sum to the grid loses < 1e-8. Voxels and pixels are float:
  // ≤ 2⁻²⁴ relative each (sums done in double). Total well under 1e-6 of the image maximum.
  const double tol = 1e-6 * image_max(im);
  int compared = 0;
  for (std::size_t k = 0; k < dims[2]; ++k) {
    for (std::size_t j = 0; j < dims[1]; ++j) {
      const double y = vol.world(1, static_cast<double>(j));
      const double z = vol.world(2, static_cast<double>(k));
      // Pixel whose ray passes through this voxel row: column offset = y, row offset = -z.
      const double cf = y / g.pixel + (g.width - 1) / 2.0;
      const double rf = -z / g.pixel + (g.height - 1) / 2.0;
      const int c = static_cast<int>(std::lround(cf));
      const int r = static_cast<int>(std::lround(rf));
      REQUIRE(std::abs(g.column_offset(c) - y) < 1e-9);
      REQUIRE(std::abs(-g.row_offset(r) - z) < 1e-9);
      REQUIRE(c >= 0);
      REQUIRE(c < g.width);
      REQUIRE(r >= 0);
      REQUIRE(r < g.height);
      double sum = 0.0;
      for (std::size_t i = 0; i < dims[0]; ++i) sum += static_cast<double>(vol.at(i, j, k)) * sp[0];
      if (std::abs(sum - im.at(r, c)) > tol) {
        FAIL_CHECK("voxel row j=" << j << " k=" << k << ": sum " << sum << " vs projection " << im.at(r, c));
      }
      ++compared;
    }
  }
  CHECK(compared == static_cast<int>(dims[1] * dims[2]));
  CHECK(image_max(im) > 1.0);
}

}  // namespace

TEST_CASE("Voxel sums along x of a sampled Gaussian phantom equal its exact projection", "[phantom]") {
  const Phantom p = gaussians_phantom(64.0, 1);
  SECTION("isotropic spacing 1") {
    // Voxel centres y, z = ±0.5, ±1.5, ...: an even image size with Δ = 1 hits them.
    check_x_sums(p, {64, 64, 64}, {1.0, 1.0, 1.0}, ImageGeometry{64, 64, 1.0});
  }
  SECTION("anisotropic spacing (2, 1, 1.5)") {
    // The grid still covers the phantom's cube [-32, 32]³: 32·2 = 64, 64·1, 43·1.5 = 64.5.
    // y_j = j - 31.5 and z_k = 1.5·(k - 21) are multiples of Δ = 0.5 with an odd image size.
    check_x_sums(p, {32, 64, 43}, {2.0, 1.0, 1.5}, ImageGeometry{129, 129, 0.5});
  }
}

TEST_CASE("sample_phantom samples value() at voxel centres, x fastest", "[phantom]") {
  // Shepp-Logan plus two blobs, on an anisotropic grid that over-covers the cube.
  Phantom p = shepp_logan_phantom(32.0);
  p.gaussians.push_back({{3.0, -2.0, 1.0}, 2.5, 0.75});
  p.gaussians.push_back({{-6.0, 4.0, -3.0}, 1.5, 1.25});
  const std::array<std::size_t, 3> dims{41, 36, 27};
  const std::array<double, 3> sp{0.8, 0.9, 1.25};
  const Volume v = sample_phantom(p, dims, sp);
  REQUIRE(v.dims == dims);
  REQUIRE(v.spacing == sp);
  REQUIRE(v.voxels.size() == 41u * 36u * 27u);
  // The Gaussians are sampled separably (exp(a)·exp(b) vs exp(a+b): a few double ulps),
  // so a voxel may differ from float(value()) by one float rounding step: 2⁻²³ relative.
  int nonzero = 0, bad = 0;
  for (int k = 0; k < 27; ++k)
    for (int j = 0; j < 36; ++j)
      for (int i = 0; i < 41; ++i) {
        const Vec3 w{(i - 20.0) * 0.8, (j - 17.5) * 0.9, (k - 13.0) * 1.25};
        const double expected = p.value(w);
        const double got = v.voxels[static_cast<std::size_t>(i + 41 * (j + 36 * k))];
        if (std::abs(got - expected) > 1.2e-7 * std::abs(expected) + 1e-30) ++bad;
        nonzero += expected > 1e-3;
      }
  CHECK(bad == 0);
  CHECK(nonzero > 1000);
  // Ellipsoids alone are sampled with value()'s own point test: bitwise equal after rounding.
  const Phantom sl = shepp_logan_phantom(32.0);
  const Volume e = sample_phantom(sl, dims, sp);
  for (int k = 0; k < 27; ++k)
    for (int j = 0; j < 36; ++j)
      for (int i = 0; i < 41; ++i) {
        const Vec3 w{(i - 20.0) * 0.8, (j - 17.5) * 0.9, (k - 13.0) * 1.25};
        if (e.voxels[static_cast<std::size_t>(i + 41 * (j + 36 * k))] != static_cast<float>(sl.value(w))) ++bad;
      }
  CHECK(bad == 0);
  CHECK_THROWS_AS(sample_phantom(p, {0, 4, 4}, {1, 1, 1}), Error);
  CHECK_THROWS_AS(sample_phantom(p, {4, 4, 4}, {1, 0, 1}), Error);
}

TEST_CASE("Projections obey image(π-θ, φ+π)[r][c] = image(θ, φ)[r][W-1-c]", "[phantom]") {
  const ImageGeometry g{111, 97, 1.0};
  const auto check_mirror = [&](const Phantom& p, double rel_tol) {
    for (const auto& [theta, phi] : {std::pair{30.0, 40.0}, {90.0, 0.0}, {0.0, 0.0}, {71.0, 250.0}}) {
      const Image a = p.project(View::degrees(theta, phi), g);
      const Image b = p.project(View::degrees(180.0 - theta, phi + 180.0), g);
      const double tol = rel_tol * image_max(a);
      int bad = 0;
      for (int r = 0; r < g.height; ++r)
        for (int c = 0; c < g.width; ++c)
          if (std::abs(static_cast<double>(b.at(r, c)) - a.at(r, g.width - 1 - c)) > tol) ++bad;
      INFO("theta " << theta << " phi " << phi);
      CHECK(bad == 0);
    }
  };
  // Gaussians: smooth, so the rounding of the trigonometric values (~1e-16 relative) changes
  // the result only at that level; the float images round to 2⁻²⁴ ≈ 6e-8 relative.
  check_mirror(gaussians_phantom(64.0, 2), 1e-6);
  // Ellipsoids: a chord is not Lipschitz at grazing incidence, 2·sqrt(2·a·ε) for a position
  // perturbation ε. With ε ≲ 1e-12 (64 × a few ulps) and a ≤ 30 that is ≤ 1.6e-5 per
  // ellipsoid, ≤ 1.6e-4 over the ten, against a maximum of ~50: < 4e-6 relative.
  check_mirror(shepp_logan_phantom(64.0), 1e-5);
}

TEST_CASE("Shepp-Logan phantom: table values and a hand-computed projection", "[phantom]") {
  const double extent = 64.0, s = extent / 2.0;
  const Phantom p = shepp_logan_phantom(extent);
  REQUIRE(p.ellipsoids.size() == 10);
  CHECK(p.name == "shepp-logan");
  // Inside the skull (1) and the brain (-0.8) only.
  CHECK(p.value({0, 0, 0}) == Approx(0.2).epsilon(1e-12));
  // Outside the head.
  CHECK(p.value({0, 0, 0.82 * s}) == 0.0);
  CHECK(p.value({0.7 * s, 0, 0}) == 0.0);
  // The skull shell: inside ellipsoid 1 (c = .81) but not 2 (c = .78).
  CHECK(p.value({0, 0, 0.8 * s}) == Approx(1.0).epsilon(1e-12));
  // The ray along z through the origin crosses only ellipsoids 1 and 2 (the others' x-y
  // cross-sections exclude (0, 0)): 2·c1·1 + 2·c2·sqrt(1 - (y2/b2)²)·(-0.8), in units of s.
  const double expected = s * (2 * 0.81 - 0.8 * 2 * 0.78 * std::sqrt(1 - (0.0184 / 0.874) * (0.0184 / 0.874)));
  CHECK(p.line_integral({0, 0, 0}, {0, 0, 1}) == Approx(expected).epsilon(1e-13));
  const Image im = p.project(View::degrees(0, 0), ImageGeometry{65, 65, 1.0});
  CHECK(static_cast<double>(im.at(32, 32)) == Approx(expected).epsilon(1.2e-7));
  // Everything lies inside the cube [-extent/2, extent/2]³.
  for (const Ellipsoid& e : p.ellipsoids) {
    const double r = std::max({e.semi_axes[0], e.semi_axes[1]});
    CHECK(std::abs(e.centre[0]) + r <= s);
    CHECK(std::abs(e.centre[1]) + r <= s);
    CHECK(std::abs(e.centre[2]) + e.semi_axes[2] <= s);
  }
  // Ray marching along a ray through several overlapping ellipsoids (bound h·Σ|ρ|, as above).
  const Vec3 o{0.0, -0.605 * s, 0.0}, d = unit({1.0, 0.05, 0.02});
  double sum_abs = 0.0;
  for (const Ellipsoid& e : p.ellipsoids) sum_abs += std::abs(e.density);
  const double h = 1e-3;
  const double numeric = march([&](double t) { return p.value(along(o, d, t)); }, -extent, extent, h);
  CHECK(std::abs(p.line_integral(o, d) - numeric) <= h * sum_abs + 1e-9);
}

TEST_CASE("Gaussian phantom is deterministic and respects its bounds", "[phantom]") {
  const double extent = 96.0;
  const Phantom a = gaussians_phantom(extent, 7);
  const Phantom b = gaussians_phantom(extent, 7);
  const Phantom c = gaussians_phantom(extent, 8);
  REQUIRE(a.gaussians.size() == 8);
  REQUIRE(c.gaussians.size() == 8);
  bool differs = false;
  for (std::size_t n = 0; n < a.gaussians.size(); ++n) {
    const Gaussian& g = a.gaussians[n];
    CHECK(g.sigma == b.gaussians[n].sigma);
    CHECK(g.amplitude == b.gaussians[n].amplitude);
    CHECK(g.centre == b.gaussians[n].centre);
    differs = differs || g.centre != c.gaussians[n].centre;
    CHECK(g.sigma >= 2.0 * extent / 64.0);
    CHECK(g.sigma <= 5.0 * extent / 64.0);
    CHECK(g.amplitude >= 0.5);
    CHECK(g.amplitude <= 1.5);
    for (double x : g.centre) CHECK(std::abs(x) + 6.0 * g.sigma <= extent / 2.0 + 1e-12);
  }
  CHECK(differs);
  // Portable: the first σ comes from the first raw std::mt19937 output for seed 1
  // (1791095845, fixed by the standard's definition of the engine), mapped as (x + ½)/2³².
  const Phantom one = gaussians_phantom(64.0, 1);
  CHECK(one.gaussians[0].sigma == Approx(2.0 + 3.0 * (1791095845.5 / 4294967296.0)).epsilon(1e-15));
  CHECK(gaussians_phantom(64.0).gaussians[0].sigma == one.gaussians[0].sigma);  // default seed is 1
}

TEST_CASE("parse_phantom_spec", "[phantom]") {
  Phantom p;
  Volume v;
  SECTION("non-phantom strings are not claimed") {
    CHECK_FALSE(parse_phantom_spec("head.nrrd", p, v));
    CHECK_FALSE(parse_phantom_spec("Phantom:gaussians", p, v));
    CHECK_FALSE(parse_phantom_spec("", p, v));
    CHECK(v.voxels.empty());
  }
  SECTION("defaults to N = 64") {
    REQUIRE(parse_phantom_spec("phantom:shepp-logan", p, v));
    CHECK(p.ellipsoids.size() == 10);
    CHECK(v.dims == std::array<std::size_t, 3>{64, 64, 64});
    CHECK(v.spacing == std::array<double, 3>{1.0, 1.0, 1.0});
    CHECK(v.voxels.size() == 64u * 64u * 64u);
    CHECK(v.source == "phantom:shepp-logan");
    CHECK(v.stored_type == "float");
    // extent = N: the skull reaches 0.81·32 along z from the centre.
    CHECK(p.ellipsoids[0].semi_axes[2] == Approx(0.81 * 32.0));
  }
  SECTION("explicit N") {
    REQUIRE(parse_phantom_spec("phantom:gaussians:16", p, v));
    CHECK(p.gaussians.size() == 8);
    CHECK(v.dims == std::array<std::size_t, 3>{16, 16, 16});
    CHECK(v.source == "phantom:gaussians:16");
    const auto [lo, hi] = std::minmax_element(v.voxels.begin(), v.voxels.end());
    CHECK(*lo >= 0.0f);
    CHECK(*hi > 0.1f);
    REQUIRE(parse_phantom_spec("phantom:shepp-logan:8", p, v));
    CHECK(v.dims[0] == 8);
  }
  SECTION("bad specs are usage errors naming the value") {
    for (const std::string bad : {"phantom:shepp-logan:7", "phantom:shepp-logan:1025", "phantom:gaussians:abc",
                                  "phantom:gaussians:", "phantom:gaussians:16:2", "phantom:gaussians:-16",
                                  "phantom:gaussians:16x", "phantom:gaussians:99999999999999999999999"}) {
      INFO(bad);
      try {
        parse_phantom_spec(bad, p, v);
        FAIL_CHECK("no exception");
      } catch (const Error& e) {
        CHECK(e.kind() == ErrorKind::Usage);
        const std::string size = bad.substr(bad.find(':', 8) + 1);
        CHECK(std::string(e.what()).find("'" + size + "'") != std::string::npos);
      }
    }
    for (const std::string bad : {"phantom:", "phantom:cube", "phantom:SHEPP-LOGAN:64"}) {
      INFO(bad);
      try {
        parse_phantom_spec(bad, p, v);
        FAIL_CHECK("no exception");
      } catch (const Error& e) {
        CHECK(e.kind() == ErrorKind::Usage);
        const std::string msg = e.what();
        CHECK(msg.find("shepp-logan") != std::string::npos);
        CHECK(msg.find("gaussians") != std::string::npos);
      }
    }
  }
}
