#pragma once
// Shared fixtures of the stream tests: one 32³ phantom with an FWVR renderer (M = 2) per
// wavelet, and a separate client device (the client reconstructs on its own context).
#include <catch2/catch.hpp>

#include <cmath>

#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/phantom.hpp"
#include "test_support.hpp"

namespace streamtest {

struct Fixture {
  fwvr::Volume volume;
  fwvr::FwvrRenderer renderer;
  fwvr::ImageGeometry geometry;
  static fwvr::Volume make_volume() {
    fwvr::Phantom phantom;
    fwvr::Volume v;
    REQUIRE(fwvr::parse_phantom_spec("phantom:gaussians:32", phantom, v));
    return v;
  }
  explicit Fixture(const char* wavelet)
      : volume(make_volume()),
        renderer(fwvr::test::device(), volume, {}, fwvr::WaveletOptions{wavelet, 2}),
        geometry(renderer.default_geometry()) {}
};

inline Fixture& fixture() {
  static Fixture f("bspline4");
  return f;
}
inline Fixture& ortho_fixture() {
  static Fixture f("ortho-spline4");
  return f;
}

inline fwvr::Device& client_device() {
  static fwvr::Device d = fwvr::Device::open();
  return d;
}

inline double l2_diff(const fwvr::Image& a, const fwvr::Image& b) {
  REQUIRE(a.pixels.size() == b.pixels.size());
  double s = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    s += (double(a.pixels[i]) - b.pixels[i]) * (double(a.pixels[i]) - b.pixels[i]);
  return std::sqrt(s);
}

}  // namespace streamtest
