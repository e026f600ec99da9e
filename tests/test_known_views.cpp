// SpectrumOptions::known_views: a spectrum built only where the known views' slices read it
// gives those views' images as the whole spectrum does, with the bins left unbuilt poisoned
// with NaN so that a bin missed cannot pass unseen; any other view or geometry is refused.
// The bins read are the same sums except where a plane FFT is split into row and column FFTs
// (few columns or rows kept): float32 FFTs in another order round differently. Each image
// carries float32 rounding of ≈ 7.7e-7 rel L2 (the planner's rounding_error for these sizes),
// so two of them differ by at most ~1e-6 rel L2 (DESIGN.md's metric, and the bound for
// outputs that are not bit-identical); the largest pixel difference is held to 1e-5 of the
// peak (CThead AP measures 2.3e-6, 21 ulps of its peak). A bin missed gives errors of order 1.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

// Axis views (a plane holding whole z columns, or whole rows), the poles, oblique views.
std::vector<View> some_views() {
  return {View::degrees(90, 0),   View::degrees(90, 90),  View::degrees(0, 0),    View::degrees(180, 45),
          View::degrees(37, 123), View::degrees(61, 300), View::degrees(12.5, 7), View::degrees(90, 33)};
}

// Both bounds above: rel L2 ≤ 1e-6 and max |a - b| ≤ 1e-5 · max |b|.
bool same_to_rounding(const Image& a, const Image& b) {
  REQUIRE(a.pixels.size() == b.pixels.size());
  double d = 0, num = 0, den = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const double e = double(a.pixels[i]) - double(b.pixels[i]);
    d = std::max(d, std::fabs(e));
    num += e * e;
    den += double(b.pixels[i]) * double(b.pixels[i]);
  }
  INFO("rel L2 " << std::sqrt(num / den) << ", peak-relative max " << d / test::max_abs(b));
  CHECK(std::sqrt(num / den) <= 1e-6);
  CHECK(d <= 1e-5 * test::max_abs(b));
  return std::sqrt(num / den) <= 1e-6 && d <= 1e-5 * test::max_abs(b);
}

struct Poison {
  Poison() { setenv("FWVR_TEST_POISON_UNBUILT_BINS", "1", 1); }
  ~Poison() { unsetenv("FWVR_TEST_POISON_UNBUILT_BINS"); }
};

}  // namespace

TEST_CASE("known views: each kernel gives the whole spectrum's images from a few percent of its bins",
          "[fvr][known_views]") {
  Poison poison;
  // Anisotropic, odd and even sizes: every axis layout (δ = 0 and 1/2) and a z padding of its own.
  Volume volume = test::phantom_volume("phantom:shepp-logan:32");
  volume.spacing = {1.0, 1.25, 0.8};
  SpectrumOptions whole;
  whole.pad = 0.25;
  FvrRenderer reference_fvr(test::device(), volume, whole, FftBackend::fftw);
  // Pixels finer than the voxels and a non-square image: the grid's corners lie beyond the
  // band (the strip's out-of-band loads) and the Nyquist row and column take their sums.
  const ImageGeometry g = reference_fvr.default_geometry().resized(0.7, 61, 48);
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    INFO("interp " << spectrum_kernel_name(interp));
    SpectrumOptions full = whole;
    full.kernel = interp;
    FvrRenderer reference(test::device(), volume, full, FftBackend::fftw);
    for (const View& view : some_views()) {
      INFO("view theta " << view.theta << " phi " << view.phi);
      SpectrumOptions known = full;
      known.known_views = {view};
      known.known_geometry = g;
      FvrRenderer fvr(test::device(), volume, known, FftBackend::fftw);
      // One view: the plane's stencil is a slab of a few bins (here 32³ → ~40³ padded, so a
      // slab of width + 2 bins is ~1/4 of the bins at most).
      CHECK(fvr.bins_built() < 0.5);
      const Image expected = reference.render(view, g);
      const Image got = fvr.render(view, g);  // NaN anywhere a missing bin was read: Error(Data)
      CHECK(same_to_rounding(got, expected));
    }
  }
}

TEST_CASE("known views: several views, an isocentre, a cropped box; other views and geometries are refused",
          "[fvr][known_views]") {
  Poison poison;
  Volume volume = test::phantom_volume("phantom:gaussians:32");
  // Zero the faces so that crop has a box to find.
  for (std::size_t z = 0; z < volume.dims[2]; ++z)
    for (std::size_t y = 0; y < volume.dims[1]; ++y)
      for (std::size_t x = 0; x < volume.dims[0]; ++x)
        if (x < 3 || y < 5 || z > 27) volume.voxels[x + volume.dims[0] * (y + volume.dims[1] * z)] = 0.0f;
  SpectrumOptions full;
  full.crop = true;
  FvrRenderer reference(test::device(), volume, full, FftBackend::fftw);
  const ImageGeometry g = reference.default_geometry();
  View shifted = View::degrees(70, 20);
  shifted.isocenter = Vec3{3.0, -2.5, 1.0};
  const std::vector<View> views = {View::degrees(90, 0), View::degrees(25, 250), shifted};
  SpectrumOptions known = full;
  known.known_views = views;
  known.known_geometry = g;
  FvrRenderer fvr(test::device(), volume, known, FftBackend::fftw);
  CHECK(fvr.bins_built() < 1.0);
  for (const View& v : views) CHECK(same_to_rounding(fvr.render(v, g), reference.render(v, g)));
  // The isocentre moves the phases only, not the bins read: the same plane about another point.
  View moved = View::degrees(70, 20);
  CHECK(same_to_rounding(fvr.render(moved, g), reference.render(moved, g)));
  // The batch takes the same check.
  std::size_t seen = 0;
  fvr.render_many(views, g, [&](std::size_t, const ImageRef&, const FrameTimes&) { ++seen; });
  CHECK(seen == views.size());

  auto refused = [&](const View& v, const ImageGeometry& geometry) {
    try {
      fvr.render(v, geometry);
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK(std::string(e.what()).find("known_views") != std::string::npos);
      return true;
    }
    return false;
  };
  CHECK(refused(View::degrees(90, 1), g));
  CHECK(refused(View::degrees(90, 0), g.resized(0.9)));
  CHECK(refused(View::degrees(90, 0), g.resized(0, g.width + 8, g.height)));
}

TEST_CASE("known views: int16 builds the whole spectrum, FWVR and an unset geometry are refused",
          "[fvr][known_views]") {
  Poison poison;
  const Volume volume = test::phantom_volume("phantom:shepp-logan:32");
  SpectrumOptions o;
  o.precision = Precision::int16;
  FvrRenderer reference(test::device(), volume, o, FftBackend::fftw);
  const ImageGeometry g = reference.default_geometry();
  o.known_views = {View::degrees(40, 10)};
  o.known_geometry = g;
  FvrRenderer fvr(test::device(), volume, o, FftBackend::fftw);
  // Block scales span whole blocks: int16 computes every bin, and still serves the known view only.
  CHECK(fvr.bins_built() == 1.0);
  CHECK(fvr.render(View::degrees(40, 10), g).pixels == reference.render(View::degrees(40, 10), g).pixels);
  CHECK_THROWS_AS(fvr.render(View::degrees(41, 10), g), Error);

  SpectrumOptions f;
  f.known_views = {View::degrees(40, 10)};
  CHECK_THROWS_AS(FvrRenderer(test::device(), volume, f, FftBackend::fftw), Error);  // no known_geometry
  f.known_geometry = g;
  CHECK_THROWS_AS(FwvrRenderer(test::device(), volume, f, WaveletOptions{}, FftBackend::fftw), Error);
}
