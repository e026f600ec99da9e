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
#include "fwvr/projector.hpp"
#include "fwvr/render.hpp"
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
