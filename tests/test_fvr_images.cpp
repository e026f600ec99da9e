// Whole FVR images against analytic projections and exact identities.
#include <catch2/catch.hpp>

#include <random>

#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

std::vector<View> random_views(int count, unsigned seed) {
  // Uniform on the sphere: θ = acos(1 − 2u); deterministic integer arithmetic for portability.
  std::mt19937 rng(seed);
  std::vector<View> views;
  for (int i = 0; i < count; ++i) {
    double a = (rng() + 0.5) / 4294967296.0, b = (rng() + 0.5) / 4294967296.0;
    views.push_back({std::acos(1 - 2 * a), 2 * 3.14159265358979323846 * b});
  }
  return views;
}

double worst_rel_l2(FvrRenderer& fvr, const Phantom& phantom, const std::vector<View>& views) {
  auto geometry = fvr.default_geometry();
  double worst = 0;
  for (const View& v : views) worst = std::max(worst, rel_l2(fvr.render(v, geometry), phantom.project(v, geometry)));
  return worst;
}

// Gaussians with σ ≥ 1.7 voxels along every axis of `spacing`: the sampled blobs then
// alias by < e^{-π²σ²/(2s²)} ≈ 6e-7 of their peak spectrum, below every tolerance here.
Phantom wide_gaussians(double extent, double min_sigma) {
  Phantom p = gaussians_phantom(extent, 3);
  for (auto& g : p.gaussians) {
    double scale = std::max(1.0, min_sigma / g.sigma);
    g.sigma *= scale;
    for (double& c : g.centre) c = std::clamp(c, -extent / 2 + 6 * g.sigma, extent / 2 - 6 * g.sigma);
  }
  return p;
}

}  // namespace

TEST_CASE("Gaussian blobs match their analytic projection at 24 random views", "[fvr][accuracy]") {
  const auto views = random_views(24, 2024);
  struct Case {
    const char* name;
    std::array<std::size_t, 3> dims;
    std::array<double, 3> spacing;
    double min_sigma;
  };
  for (Case c : {Case{"isotropic 64³", {64, 64, 64}, {1, 1, 1}, 2.0},
                 Case{"anisotropic 64×56×32, spacing 1:1.125:2", {64, 56, 32}, {1, 1.125, 2}, 3.4}}) {
    Phantom phantom = wide_gaussians(63.0, c.min_sigma);
    Volume volume = sample_phantom(phantom, c.dims, c.spacing);
    volume.source = c.name;
    SECTION(std::string("default settings (es4, pad 0.2, deapodised): rel L2 <= 1e-3, ") + c.name) {
      FvrRenderer fvr(test::device(), volume, SpectrumOptions{});
      double worst = worst_rel_l2(fvr, phantom, views);
      WARN(c.name << ": default settings, worst rel L2 over 24 views = " << worst);
      CHECK(worst <= 1e-3);
    }
    SECTION(std::string("most accurate setting (es8, pad 1.0): rel L2 <= 1e-5, ") + c.name) {
      SpectrumOptions o;
      o.kernel = SpectrumKernel::es8;
      o.pad = 1.0;
      FvrRenderer fvr(test::device(), volume, o);
      double worst = worst_rel_l2(fvr, phantom, views);
      WARN(c.name << ": es8 pad 1.0, worst rel L2 over 24 views = " << worst);
      CHECK(worst <= 1e-5);
    }
    SECTION(std::string("the paper's setting (bspline3, pad 0.2), with and without deapodisation, ") + c.name) {
      SpectrumOptions o;
      o.kernel = SpectrumKernel::bspline3;
      o.pad = 0.2;
      FvrRenderer with(test::device(), volume, o);
      o.deapodize = false;
      FvrRenderer without(test::device(), volume, o);
      double e_with = worst_rel_l2(with, phantom, views), e_without = worst_rel_l2(without, phantom, views);
      WARN(c.name << ": bspline3 pad 0.2 worst rel L2: deapodised " << e_with << ", paper (prefilter only) "
                  << e_without);
      // Deapodisation removes the dishing, the dominant error of the paper's setting.
      CHECK(e_with < e_without);
    }
  }
}

TEST_CASE("mirror identity image(π−θ, φ+π)[r][c] = image(θ, φ)[r][W−1−c] to float precision", "[fvr][identity]") {
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:48", phantom, volume));
  FvrRenderer fvr(test::device(), volume, SpectrumOptions{});
  auto g = fvr.default_geometry();
  for (const View& v : random_views(6, 77)) {
    Image a = fvr.render(v, g);
    Image b = fvr.render(View{3.14159265358979323846 - v.theta, v.phi + 3.14159265358979323846}, g);
    double worst = 0;
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c)
        worst = std::max(worst, double(std::fabs(a.at(r, c) - b.at(r, g.width - 1 - c))));
    // Both views sample the same spectrum points (u → −u); only float rounding of the
    // point coordinates (≈ 1e-7 bins) and of the inverse FFT differs.
    CHECK(worst <= 1e-5 * test::max_abs(a));
  }
}

TEST_CASE("rotating the volume by 90° about z equals adding 90° to φ, to float precision", "[fvr][identity]") {
  // Non-cubic, even and odd sizes, anisotropic spacing: V'[k][j'][i'] = V[k][Ny−1−i'][j'],
  // the volume f'(x, y, z) = f(y, −x, z), whose image at (θ, φ + 90°) is f's at (θ, φ).
  Phantom phantom = gaussians_phantom(40.0, 9);
  Volume a = sample_phantom(phantom, {40, 33, 24}, {1.0, 1.2, 1.6});
  a.source = "a";
  for (auto& x : a.voxels) x += 0.05f;  // sharp box edges make the test stricter
  Volume b;
  b.dims = {a.dims[1], a.dims[0], a.dims[2]};
  b.spacing = {a.spacing[1], a.spacing[0], a.spacing[2]};
  b.source = "rotated";
  b.voxels.resize(a.count());
  for (std::size_t k = 0; k < a.dims[2]; ++k)
    for (std::size_t jp = 0; jp < b.dims[1]; ++jp)
      for (std::size_t ip = 0; ip < b.dims[0]; ++ip) b.at(ip, jp, k) = a.at(jp, a.dims[1] - 1 - ip, k);
  FvrRenderer fa(test::device(), a, SpectrumOptions{}), fb(test::device(), b, SpectrumOptions{});
  auto g = fa.default_geometry();
  for (const View& v : random_views(5, 5)) {
    Image ia = fa.render(v, g);
    Image ib = fb.render(View{v.theta, v.phi + 3.14159265358979323846 / 2}, g);
    double worst = 0;
    for (std::size_t i = 0; i < ia.pixels.size(); ++i)
      worst = std::max(worst, double(std::fabs(ia.pixels[i] - ib.pixels[i])));
    CHECK(worst <= 1e-5 * test::max_abs(ia));
  }
}

TEST_CASE("dishing: a uniform slab projects flat with deapodisation; without, it dips", "[fvr][dishing]") {
  // 64³ volume holding a 48×48×24 slab of value 1 (inset 8 voxels in x and y). At θ = 0
  // with pixels on voxel centres every ray through the slab crosses 24 voxels of length
  // 1: the exact image is 24 everywhere in the slab's 48×48 shadow (the band-limited
  // interpolant passes through the samples, so the slab's edges cause no ringing there).
  // What remains with deapodisation is interpolation aliasing, which padding controls.
  Volume slab;
  slab.dims = {64, 64, 64};
  slab.source = "slab";
  slab.voxels.assign(slab.count(), 0.0f);
  for (std::size_t k = 20; k < 44; ++k)
    for (std::size_t j = 8; j < 56; ++j)
      for (std::size_t i = 8; i < 56; ++i) slab.at(i, j, k) = 1.0f;
  ImageGeometry g{64, 64, 1.0};
  struct Profile {
    double variation, mean;
  };
  auto profile = [&](const SpectrumOptions& o) {
    FvrRenderer fvr(test::device(), slab, o);
    Image img = fvr.render(View::degrees(0, 0), g);
    double lo = 1e30, hi = -1e30, mean = 0;
    for (int r = 8; r < 56; ++r)
      for (int c = 8; c < 56; ++c) {
        lo = std::min(lo, double(img.at(r, c)));
        hi = std::max(hi, double(img.at(r, c)));
        mean += img.at(r, c);
      }
    mean /= 48.0 * 48.0;
    return Profile{(hi - lo) / mean, mean};
  };
  for (SpectrumKernel interp :
       {SpectrumKernel::es4, SpectrumKernel::bspline3, SpectrumKernel::keys, SpectrumKernel::es8}) {
    SpectrumOptions o;
    o.kernel = interp;
    Profile flat = profile(o);
    o.deapodize = false;
    Profile dished = profile(o);
    WARN(spectrum_kernel_name(interp) << " pad 0.2: (max−min)/mean of the slab's projection = " << flat.variation
                                      << " deapodised, " << dished.variation << " without (mean " << dished.mean
                                      << " vs 24)");
    CHECK(flat.variation * 5 < dished.variation);
    if (interp == SpectrumKernel::es4 ||
        interp == SpectrumKernel::es8) {  // the default kernel and the most accurate one
      CHECK(flat.variation < 1e-3);
      CHECK(flat.mean == Approx(24.0).epsilon(1e-3));
    }
  }
}
