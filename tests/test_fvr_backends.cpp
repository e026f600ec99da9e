// The two inverse-FFT backends and the kernel transforms used for deapodisation.
#include <catch2/catch.hpp>

#include <cmath>

#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "pipeline/kernel_function.hpp"
#include "test_support.hpp"

using namespace fwvr;

TEST_CASE("clFFT and FFTW backends give the same image", "[fvr][fft]") {
  // One small size only: a cold clFFT plan costs 7–13 s on PoCL.
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:32", phantom, volume));
  FvrRenderer a(test::device(), volume, {}, FftBackend::fftw), b(test::device(), volume, {}, FftBackend::clfft);
  REQUIRE(a.fft_backend() == FftBackend::fftw);
  REQUIRE(b.fft_backend() == FftBackend::clfft);
  auto g = a.default_geometry();
  View view = View::degrees(37, 123);
  Image ia = a.render(view, g), ib = b.render(view, g);
  double worst = 0;
  for (std::size_t i = 0; i < ia.pixels.size(); ++i)
    worst = std::max(worst, double(std::fabs(ia.pixels[i] - ib.pixels[i])));
  // Two float FFTs of size M² differ by ≈ log2(M²)·2^-24 of the spectrum's norm.
  CHECK(worst <= 1e-5 * test::max_abs(ia));
}

TEST_CASE("kernel transforms match their closed forms", "[fvr][kernel]") {
  constexpr double pi = 3.14159265358979323846;
  auto sinc = [&](double x) { return x == 0 ? 1.0 : std::sin(pi * x) / (pi * x); };
  for (double xi : {0.0, 0.1, 0.25, 0.41, 0.5, 0.77, 1.3}) {
    // Quadrature on 1/16-bin pieces with 16 Gauss nodes is exact for these polynomials
    // up to rounding (1e-15); the nearest kernel's jump sits on a piece boundary.
    CHECK(detail::make_kernel_function(SpectrumKernel::nearest, 1.2).transform(xi) == Approx(sinc(xi)).margin(1e-12));
    CHECK(detail::make_kernel_function(SpectrumKernel::trilinear, 1.2).transform(xi) ==
          Approx(std::pow(sinc(xi), 2)).margin(1e-12));
    CHECK(detail::make_kernel_function(SpectrumKernel::bspline3, 1.2).transform(xi) ==
          Approx(std::pow(sinc(xi), 4)).margin(1e-12));
  }
  // Keys' cubic interpolates: its taps at integer offsets are 1, 0, 0; ES is normalised to unit DC.
  auto keys = detail::make_kernel_function(SpectrumKernel::keys, 1.2);
  CHECK(keys.weight(0) == 1.0);
  CHECK(keys.weight(1) == 0.0);
  CHECK(keys.weight(2) == 0.0);
  for (SpectrumKernel es : {SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8})
    CHECK(detail::make_kernel_function(es, 1.2).transform(0) == Approx(1.0).epsilon(1e-12));
}

TEST_CASE("the grid quadrature equals the point quadrature", "[fvr][kernel]") {
  // The same nodes summed in another order, cos advanced by rotations re-seeded every 64
  // points: each rotation step rounds at ~1e-16, so 64 steps stay below 1e-13 of φ̂(0) = 1.
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    const auto k = detail::make_kernel_function(interp, 1.2);
    const double xi0 = -0.4375, step = 1.0 / 296.0;  // a padded axis's first position and spacing
    const std::vector<double> grid = k.transform_grid(xi0, step, 300);
    double worst = 0;
    for (std::size_t i = 0; i < grid.size(); ++i)
      worst = std::max(worst, std::fabs(grid[i] - k.transform(xi0 + double(i) * step)));
    INFO(spectrum_kernel_name(interp));
    CHECK(worst <= 1e-13 * std::fabs(k.transform(0)));
    const std::vector<double> w = k.pre_weights(xi0, step, 300, true, false);
    for (std::size_t i : {0u, 63u, 64u, 150u, 299u})
      CHECK(w[i] == Approx(1.0 / k.transform(xi0 + double(i) * step)).epsilon(1e-12));
  }
}
