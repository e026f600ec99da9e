// fwvr::Projector: the forward images are FvrRenderer's, and the adjoint is their exact
// transpose, checked by the inner-product identity ⟨P x, y⟩ = ⟨x, Pᵀ y⟩ for random x, y.
//
// Tolerance: both sides are float32 sums of the same products in different orders. Each
// image value sums ~KW³·M² terms through two FFTs, each voxel of Pᵀy as many, so the
// rounding of either side is a few units of 2^-24 · √(terms) relative to ‖Px‖·‖y‖: about
// 1e-7 · √(1e5) ≈ 3e-5 at worst for independent errors that add up, ≈ 1e-6 typically. The
// bound 1e-5 (the one users of a projector pair ask for) sits between; an adjoint that is
// wrong anywhere (a tap, a phase, a mirror, a Nyquist copy, a halo bin, a weight) is off by
// far more: a single missed tap row of es4 is ~1e-2.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/projector.hpp"
#include "fwvr/render.hpp"
#include "pipeline/slice_spread.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

double dot(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += double(a[i]) * double(b[i]);
  return s;
}
double norm(const std::vector<float>& a) { return std::sqrt(dot(a, a)); }

std::vector<float> random_values(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

Volume grid(std::array<std::size_t, 3> dims, std::array<double, 3> spacing) {
  Volume g;
  g.dims = dims;
  g.spacing = spacing;
  return g;
}

// Oblique views, views whose plane holds the z or the y axis (the line path), a pole.
std::vector<View> mixed_views() {
  return {View::degrees(37, 123), View::degrees(90, 0),   View::degrees(90, 90),
          View::degrees(0, 0),    View::degrees(61, 300), View::degrees(90, 33)};
}

struct Identity {
  double random_y = 0;  // |⟨Px, y⟩ − ⟨x, Pᵀy⟩| / (‖Px‖·‖y‖), y random
  double normal = 0;    // |‖Px‖² − ⟨x, PᵀPx⟩| / ‖Px‖²
};

Identity check_identity(Projector& p, unsigned seed) {
  const std::vector<float> x = random_values(p.volume_values(), seed);
  const std::vector<float> y = random_values(p.image_values(), seed + 1);
  std::vector<float> px(p.image_values()), pty(p.volume_values()), ptpx(p.volume_values());
  p.forward(x.data(), px.data());
  p.adjoint(y.data(), pty.data());
  p.adjoint(px.data(), ptpx.data());
  Identity r;
  const double npx = norm(px);
  REQUIRE(npx > 0);
  r.random_y = std::fabs(dot(px, y) - dot(x, pty)) / (npx * norm(y));
  r.normal = std::fabs(npx * npx - dot(x, ptpx)) / (npx * npx);
  return r;
}

}  // namespace

TEST_CASE("Projector adjoint is the transpose for every kernel, odd and even sizes, anisotropic spacing",
          "[projector][adjoint]") {
  const Volume g = grid({12, 11, 10}, {1.0, 0.8, 1.3});
  const ImageGeometry image{23, 19, 0.9};
  for (SpectrumKernel kernel :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    INFO("kernel " << spectrum_kernel_name(kernel));
    SpectrumOptions o;
    o.kernel = kernel;
    Projector p(test::device(), g, mixed_views(), image, o);
    const Identity r = check_identity(p, 7);
    CHECK(r.random_y <= 1e-5);
    CHECK(r.normal <= 1e-5);
  }
}

TEST_CASE("Projector adjoint is the transpose in world geometry, with isocentres and without the mask",
          "[projector][adjoint]") {
  Volume g = grid({16, 14, 9}, {0.7, 0.7, 1.1});
  g.has_transform = true;
  g.origin = {-20.0, 12.5, 40.0};
  // A rotation about an oblique axis (an orthonormal, non-trivial direction matrix).
  const double c = std::cos(0.4), s = std::sin(0.4);
  g.direction = {c, -s, 0, s * 0.6, c * 0.6, -0.8, s * 0.8, c * 0.8, 0.6};
  std::vector<View> views = mixed_views();
  views[0].isocenter = Vec3{-15.0, 15.0, 44.0};
  views[3].isocenter = Vec3{-18.0, 16.5, 41.0};
  for (bool mask : {true, false}) {
    INFO("mask_shadow " << mask);
    SpectrumOptions o;
    o.mask_shadow = mask;
    o.pad = 0.5;
    Projector p(test::device(), g, views, ImageGeometry{30, 26, 0.6}, o);
    const Identity r = check_identity(p, 11);
    CHECK(r.random_y <= 1e-5);
    CHECK(r.normal <= 1e-5);
  }
}

TEST_CASE("Projector forward gives FvrRenderer's images bit for bit, a new volume rebuilt in place", "[projector]") {
  Volume a = test::phantom_volume("phantom:shepp-logan:24");
  Volume b = test::phantom_volume("phantom:gaussians:24");
  REQUIRE(a.dims == b.dims);
  const std::vector<View> views = mixed_views();
  Projector p(test::device(), a, views, ImageGeometry{34, 30, 1.1});
  for (const Volume* v : {&a, &b, &a}) {
    std::vector<float> images(p.image_values());
    p.forward(v->voxels.data(), images.data());
    FvrRenderer fvr(test::device(), *v);
    for (std::size_t i = 0; i < views.size(); ++i) {
      const Image expected = fvr.render(views[i], p.image());
      const float* got = images.data() + i * expected.pixels.size();
      std::size_t differ = 0;
      for (std::size_t j = 0; j < expected.pixels.size(); ++j) differ += got[j] != expected.pixels[j];
      INFO("view " << i << " source " << v->source);
      CHECK(differ == 0);
    }
  }
}

TEST_CASE("Projector refuses what is not one linear map, and bad pointers", "[projector][errors]") {
  const Volume g = grid({8, 8, 8}, {1, 1, 1});
  const ImageGeometry image{12, 12, 1.0};
  auto usage = [&](SpectrumOptions o, const char* what) {
    INFO(what);
    try {
      Projector p(test::device(), g, mixed_views(), image, o);
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK_THAT(e.what(), Catch::Contains("Projector"));
    }
  };
  SpectrumOptions o;
  o.precision = Precision::int16;
  usage(o, "int16");
  o = {};
  o.crop = true;
  usage(o, "crop");
  o = {};
  o.taper_planes = 2;
  usage(o, "taper");
  Projector p(test::device(), g, mixed_views(), image);
  std::vector<float> x(p.volume_values());
  CHECK_THROWS_AS(p.forward(nullptr, x.data()), Error);
  CHECK_THROWS_AS(p.adjoint(nullptr, x.data()), Error);
  CHECK_THROWS_AS(Projector(test::device(), g, {View::degrees(200, 0)}, image), Error);
}

namespace {

// R(ω) by Rodrigues' formula.
Vec3 rotate(const Vec3& w, const Vec3& x) {
  const double angle = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (angle == 0) return x;
  const Vec3 k{w[0] / angle, w[1] / angle, w[2] / angle};
  const Vec3 kx{k[1] * x[2] - k[2] * x[1], k[2] * x[0] - k[0] * x[2], k[0] * x[1] - k[1] * x[0]};
  const double kd = k[0] * x[0] + k[1] * x[1] + k[2] * x[2], c = std::cos(angle), s = std::sin(angle);
  Vec3 r{};
  for (int a = 0; a < 3; ++a) r[a] = x[a] * c + kx[a] * s + k[a] * kd * (1 - c);
  return r;
}

// The view moved by the pose (ω, t): its basis rotated about the isocentre, the isocentre shifted.
View moved(const View& v, const Vec3& iso, const Vec3& w, const Vec3& t) {
  View out;
  out.basis = ViewBasis{rotate(w, v.direction()), rotate(w, v.u()), rotate(w, v.v())};
  out.isocenter = Vec3{iso[0] + t[0], iso[1] + t[1], iso[2] + t[2]};
  return out;
}

// ⟨c, I⟩ of one view, in double.
double response(Projector& p, const View& v, const std::vector<float>& c) {
  std::vector<float> image(c.size());
  p.project({v}, image.data());
  return dot(image, c);
}

// |g − g_fd| / |g| over the six components, g_fd by central differences: step h_rot radians
// for rotations, h_shift world units for the shifts.
double pose_gradient_error(Projector& p, const View& view, const Vec3& iso, const std::vector<float>& c, double h_rot,
                           double h_shift, std::array<double, 6>& g) {
  p.pose_vjp({view}, c.data(), g.data());
  double diff = 0, norm = 0;
  for (int j = 0; j < 6; ++j) {
    Vec3 w{0, 0, 0}, t{0, 0, 0};
    const double h = j < 3 ? h_rot : h_shift;
    (j < 3 ? w : t)[std::size_t(j % 3)] = h;
    Vec3 wm{-w[0], -w[1], -w[2]}, tm{-t[0], -t[1], -t[2]};
    const double fd = (response(p, moved(view, iso, w, t), c) - response(p, moved(view, iso, wm, tm), c)) / (2 * h);
    INFO("component " << j << ": analytic " << g[std::size_t(j)] << ", central difference " << fd);
    CHECK(std::fabs(g[std::size_t(j)] - fd) <= 2e-2 * std::max(std::fabs(fd), 1e-3 * std::fabs(g[std::size_t(j)]) + 1));
    diff += (g[std::size_t(j)] - fd) * (g[std::size_t(j)] - fd);
    norm += fd * fd;
  }
  return std::sqrt(diff / norm);
}

}  // namespace

// Steps: the images are float32, so a central difference carries ~1e-7·|⟨c, I⟩| / h of rounding
// and h²·|∂³| of truncation; h = 1e-3 rad (0.06°, a 0.02-bin move at the grid's edge) and
// 1e-2 world units (1/100 voxel) keep both near 1e-5 of the gradient, far inside the 1e-2 bound.
TEST_CASE("Projector pose gradients agree with central differences of the forward", "[projector][pose]") {
  Volume vol = test::phantom_volume("phantom:gaussians:32");
  // s_z = 1.15, not 1.2: with 1.2 and this image (M = 60) the slice row n = M·Δ/(2 s_z) = 25 of
  // every θ = 90° view sits exactly on the z band's edge, where the band weight steps from 1 to
  // 1/2 to 0, so the forward has only one-sided derivatives in the tilt and roll there, and a
  // central difference picks up the step (measured at (90, 0): 18.70 against the interior's
  // 18.19, 2.7 %; at (90, 17): 3.82 against 4.26). docs/projector.md states it.
  vol.spacing = {1.0, 0.9, 1.15};
  const ImageGeometry image{44, 40, 1.0};
  // (90, 17) is an orbit view (the forward's line path).
  const std::vector<View> views{View::degrees(63, 31), View::degrees(90, 17), View::degrees(20, 250)};
  SpectrumOptions o;
  o.kernel = SpectrumKernel::es6;
  o.pad = 0.5;
  Projector p(test::device(), vol, views, image, o);
  p.set_volume(vol.voxels.data());
  const Vec3 iso = vol.world_centre();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> c(std::size_t(image.width) * std::size_t(image.height));
  for (float& x : c) x = u(rng);
  for (const View& v : views) {
    INFO("view theta " << v.theta << " phi " << v.phi);
    std::array<double, 6> g{};
    CHECK(pose_gradient_error(p, v, iso, c, 1e-3, 1e-2, g) <= 1e-2);
    // A shift along the ray changes nothing.
    const Vec3 d = v.direction();
    CHECK(std::fabs(g[3] * d[0] + g[4] * d[1] + g[5] * d[2]) <=
          1e-3 * std::sqrt(g[3] * g[3] + g[4] * g[4] + g[5] * g[5]));
  }
}

TEST_CASE("Projector pose gradients on the CThead agree with central differences", "[projector][pose][realdata]") {
  if (!test::have_data()) FWVR_SKIP(test::no_data_reason());
  const Volume vol = load_volume_file(test::data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr"));
  const ImageGeometry image{160, 160, 2.0};
  const View view = View::degrees(75, 40);
  SpectrumOptions o;
  o.kernel = SpectrumKernel::es6;
  Projector p(test::device(), vol, {view}, image, o);
  p.set_volume(vol.data());
  // The cotangent of a similarity against a shifted copy: smooth where the image is.
  std::vector<float> image_now(std::size_t(image.width) * std::size_t(image.height));
  p.project({view}, image_now.data());
  std::vector<float> c(image_now.size());
  for (int r = 0; r < image.height; ++r)
    for (int col = 0; col < image.width; ++col)
      c[std::size_t(r * image.width + col)] = image_now[std::size_t(r * image.width + std::max(col - 3, 0))];
  std::array<double, 6> g{};
  CHECK(pose_gradient_error(p, view, vol.world_centre(), c, 1e-3, 1e-2, g) <= 1e-2);
}

// Small enough for scripts/check-oclgrind.sh, which runs it on the simulator: every kernel of the
// pair (spread_points, spread_slice, pose_sums) on a tiny grid, with the identity as the check.
TEST_CASE("Projector on a tiny grid: the identity and the pose sums", "[projector][tiny]") {
  const Volume g = grid({9, 8, 7}, {1.0, 1.1, 0.9});
  Projector p(test::device(), g, {View::degrees(37, 123), View::degrees(90, 30)}, ImageGeometry{11, 10, 1.0});
  const Identity r = check_identity(p, 3);
  CHECK(r.random_y <= 1e-5);
  std::vector<float> c(p.image_values(), 1.0f);
  std::vector<double> grad(12);
  p.pose_vjp(p.views(), c.data(), grad.data());
  for (double v : grad) CHECK(std::isfinite(v));
}

// The scatter's colour classes: two plane positions of one class never share a stencil bin, for
// random planes (orientation, per-axis bin steps 0.2..2, every kernel width), checked by brute
// force over a window of positions with the stencil's own first-tap rule.
TEST_CASE("Projector's colour classes keep one class's stencils apart", "[projector][classes]") {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), scale(0.2, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    Vec3 a{unit(rng), unit(rng), unit(rng)}, b{unit(rng), unit(rng), unit(rng)};
    // Orthonormal u, v (Gram-Schmidt), then the spectrum's per-axis bins per step.
    const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    for (double& x : a) x /= na;
    const double ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    for (int i = 0; i < 3; ++i) b[i] -= ab * a[i];
    const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    for (double& x : b) x /= nb;
    std::array<double, 3> bu{}, bv{};
    for (int i = 0; i < 3; ++i) {
      const double s = scale(rng);
      bu[std::size_t(i)] = a[std::size_t(i)] * s;
      bv[std::size_t(i)] = b[std::size_t(i)] * s;
    }
    for (int width : {1, 2, 4, 6, 8}) {
      const auto [cm, cn] = detail::colour_classes(bu, bv, width);
      auto first = [&](int m, int n, int axis) {
        const double q = m * bu[std::size_t(axis)] + n * bv[std::size_t(axis)];
        return width == 1 ? int(std::floor(q + 0.5)) : int(std::floor(q)) - width / 2 + 1;
      };
      bool overlap = false;
      for (int i = -3; i <= 3 && !overlap; ++i)
        for (int j = -3; j <= 3 && !overlap; ++j) {
          if (i == 0 && j == 0) continue;
          for (int m = -2; m <= 2 && !overlap; ++m)
            for (int n = -2; n <= 2 && !overlap; ++n) {
              bool all = true;
              for (int axis = 0; axis < 3; ++axis)
                all = all && std::abs(first(m + i * cm, n + j * cn, axis) - first(m, n, axis)) < width;
              overlap = all;
            }
        }
      INFO("trial " << trial << " width " << width << " classes " << cm << " x " << cn);
      CHECK_FALSE(overlap);
    }
  }
}
