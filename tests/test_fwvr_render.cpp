// Algorithm 2 end to end: level 0 equals FVR, every level keeps the image integral,
// and refinement brings every step closer to the exact image.
#include <catch2/catch.hpp>

#include <numeric>

#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/values.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {
double integral(const Image& im, double pixel) {
  double s = 0;
  for (float v : im.pixels) s += v;
  return s * pixel * pixel;
}
}  // namespace

TEST_CASE("FWVR level 0 equals FVR and the image integral is the same at every level", "[fwvr]") {
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:48", phantom, volume));
  for (const char* wavelet : {"bspline4", "haar", "db4", "bior4.4", "ortho-spline2"}) {
    for (bool pyramidal : {false, true}) {
      // The whole period of the inverse FFT (W = H = M): a coarse level blurs the image
      // beyond any smaller crop, and only the full period keeps the integral exactly. That
      // is a property of the spectrum's DC bin, so the images keep what lies outside the
      // volume's shadow (the mask would clear the leakage there).
      SpectrumOptions unmasked;
      unmasked.mask_shadow = false;
      FwvrRenderer fwvr(test::device(), volume, unmasked, WaveletOptions{wavelet, 2, pyramidal});
      auto g = fwvr.default_geometry();
      g.width = g.height = fwvr.slice_size(g);
      REQUIRE(fwvr.slice_size(g) == g.width);
      View view = View::degrees(70, 40);
      Image fvr = fwvr.fvr().render(view, g);
      fwvr.start(view, g);
      const double reference = integral(fvr, g.pixel);
      for (int level = fwvr.levels(); level >= 0; --level) {
        Image full = fwvr.image(level, false);
        Image native = fwvr.image(level, true);
        INFO(wavelet << (pyramidal ? " pyramidal" : " direct") << " level " << level);
        // The lowpass filters pass DC exactly (H(0) = √2, H(½) = 0), so the sum of the
        // spectrum's DC bin — the image integral — is kept; float rounding ≈ 1e-6.
        CHECK(integral(full, g.pixel) == Approx(reference).epsilon(1e-5));
        CHECK(integral(native, g.pixel * (1 << level)) == Approx(reference).epsilon(1e-5));
        CHECK(native.width == (g.width + (1 << level) - 1) >> level);
        if (level == 0) CHECK(rel_l2(full, fvr) <= 1e-5);  // perfect reconstruction, float precision
      }
    }
  }
}

TEST_CASE("FWVR refinement shrinks the error against level 0 at every step on the CT heads", "[fwvr][ct]") {
  if (!test::have_data()) {
    WARN("skipped: " << FWVR_DATA_DIR << " not present");
    return;
  }
  for (const char* name :
       {"ct_head_cthead_stanford_256x256x113_uint16le.nhdr", "ct_head_invesalius_0051_256x256x108_int16le.nhdr"}) {
    Volume v = load_volume_file(test::data_file(name));
    apply_value_mapping(v, ValueMapping{});
    FwvrRenderer fwvr(test::device(), v, {}, WaveletOptions{"bspline4", 0, false});
    REQUIRE(fwvr.levels() == 3);  // the paper's choice for 256³-class data
    auto g = fwvr.default_geometry();
    for (View view : {View::degrees(90, 166), View::degrees(35, 20)}) {
      fwvr.start(view, g);
      std::vector<Image> images;
      for (int level = 3; level >= 0; --level) images.push_back(fwvr.image(level));
      double previous = 1e9;
      for (int i = 0; i < 3; ++i) {
        double e = rel_l2(images[std::size_t(i)], images[3]);
        WARN(name << " level " << 3 - i << ": rel L2 vs level 0 = " << e);
        CHECK(e < previous);
        previous = e;
      }
      CHECK(rel_l2(images[3], fwvr.fvr().render(view, g)) <= 1e-5);
    }
  }
}

TEST_CASE("a depth the slice grid cannot hold is refused, naming the largest valid level", "[fwvr]") {
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:gaussians:16", phantom, volume));
  // 16³ → a 28-bin diagonal: db10 (20 taps) fits at no depth that keeps 20 bins per side
  // without inflating the grid; level 6 of bspline4 leaves 2 bins for a 5-tap filter.
  FwvrRenderer deep(test::device(), volume, {}, WaveletOptions{"bspline4", 6, false});
  auto g = deep.default_geometry();
  try {
    deep.start(View::degrees(40, 10), g);
    FAIL("expected an error");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Usage);
    CHECK_THAT(e.what(), Catch::Contains("largest valid level here is"));
    CHECK_THAT(e.what(), Catch::Contains("5 taps of bspline4"));
  }
  FwvrRenderer fits(test::device(), volume, {}, WaveletOptions{"bspline4", 2, false});
  CHECK_NOTHROW(fits.start(View::degrees(40, 10), g));
}
