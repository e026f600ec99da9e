// FvrRenderer::render_many, the pipelined batch, against render() one view at a time.
#include <catch2/catch.hpp>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

// Views over the sphere, poles and the equator included, more than the two slots so that
// both buffers are reused.
std::vector<View> some_views() {
  return {View::degrees(90, 0),   View::degrees(37, 123), View::degrees(0, 0),   View::degrees(180, 45),
          View::degrees(61, 300), View::degrees(90, 90),  View::degrees(12.5, 7)};
}

}  // namespace

TEST_CASE("render_many gives render()'s images, in order, for both FFT backends", "[fvr][batch]") {
  const Volume volume = test::phantom_volume("phantom:shepp-logan:32");
  for (FftBackend backend : {FftBackend::fftw, FftBackend::clfft}) {
    INFO("backend " << fft_backend_name(backend));
    FvrRenderer fvr(test::device(), volume, {}, backend);
    // A non-square image with a pixel that is not the voxel size: the crop and strides matter.
    ImageGeometry g = fvr.default_geometry().resized(0.8, 50, 37);
    const auto views = some_views();
    std::vector<Image> expected;
    for (const View& v : views) expected.push_back(fvr.render(v, g));

    std::vector<std::size_t> order;
    std::vector<Image> got(views.size());
    fvr.render_many(views, g, [&](std::size_t i, const ImageRef& image, const FrameTimes& t) {
      order.push_back(i);
      REQUIRE(image.width == g.width);
      REQUIRE(image.height == g.height);
      got[i] = Image(image.width, image.height);
      std::memcpy(got[i].pixels.data(), image.pixels, got[i].pixels.size() * sizeof(float));
      CHECK(t.total_ms == Approx(t.tables_ms + t.slice_ms + t.ifft_ms + t.crop_ms));
    });
    REQUIRE(order.size() == views.size());
    for (std::size_t i = 0; i < order.size(); ++i) CHECK(order[i] == i);
    // The same kernels, the same FFT plan and the same inputs: the same bits, so equality is
    // exact (no tolerance), well inside the 1e-6 the batch is allowed.
    for (std::size_t i = 0; i < views.size(); ++i) {
      INFO("view " << i);
      CHECK(got[i].pixels == expected[i].pixels);
    }

    // In place into an (N, H, W) array, each view written before the sink sees it.
    const std::size_t n = std::size_t(g.width) * g.height;
    std::vector<float> stack(views.size() * n, -1.0f);
    std::size_t seen = 0;
    fvr.render_many(views, g, stack.data(), [&](std::size_t i, const ImageRef& image, const FrameTimes&) {
      CHECK(image.pixels == stack.data() + i * n);
      ++seen;
    });
    CHECK(seen == views.size());
    for (std::size_t i = 0; i < views.size(); ++i) {
      INFO("view " << i);
      CHECK(std::equal(expected[i].pixels.begin(), expected[i].pixels.end(), stack.begin() + i * n));
    }
  }
}

TEST_CASE("render_many stops at a failing view and names it", "[fvr][batch]") {
  const Volume volume = test::phantom_volume("phantom:gaussians:24");
  FvrRenderer fvr(test::device(), volume, {}, FftBackend::fftw);
  const ImageGeometry g = fvr.default_geometry();
  auto views = some_views();
  // Images rendered before any failure: what the renderer must still give afterwards.
  std::vector<Image> before;
  for (const View& v : views) before.push_back(fvr.render(v, g));
  REQUIRE(test::max_abs(before[1]) > 0);

  SECTION("a sink that throws: no later view reaches it, the error names the view") {
    std::vector<std::size_t> seen;
    try {
      fvr.render_many(views, g, [&](std::size_t i, const ImageRef& image, const FrameTimes&) {
        seen.push_back(i);
        // The views before the failing one are the images render() gave.
        CHECK(std::equal(before[i].pixels.begin(), before[i].pixels.end(), image.pixels));
        if (i == 3) throw Error(ErrorKind::Other, "disk full");
      });
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Other);
      CHECK(std::string(e.what()).find("view 3 (theta 180, phi 45 degrees)") != std::string::npos);
      CHECK(std::string(e.what()).find("disk full") != std::string::npos);
    }
    CHECK(seen == std::vector<std::size_t>{0, 1, 2, 3});
    // The renderer is intact afterwards: the same bits as before the failure, one view at a
    // time and in a batch (the same kernels, plan and inputs, so equality is exact).
    for (std::size_t i : {std::size_t(1), std::size_t(5)}) {
      INFO("view " << i << " after the failure");
      CHECK(fvr.render(views[i], g).pixels == before[i].pixels);
    }
    std::size_t again = 0;
    fvr.render_many(views, g, [&](std::size_t i, const ImageRef& image, const FrameTimes&) {
      INFO("batch view " << i << " after the failure");
      CHECK(std::equal(before[i].pixels.begin(), before[i].pixels.end(), image.pixels));
      ++again;
    });
    CHECK(again == views.size());
  }
  SECTION("an invalid view is refused before anything is rendered") {
    views[4].theta = 4.0;  // radians, beyond π
    bool called = false;
    try {
      fvr.render_many(views, g, [&](std::size_t, const ImageRef&, const FrameTimes&) { called = true; });
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK(std::string(e.what()).find("view 4") != std::string::npos);
      CHECK(std::string(e.what()).find("View::theta") != std::string::npos);
    }
    CHECK_FALSE(called);
  }
  SECTION("no views: nothing happens") {
    fvr.render_many({}, g, [&](std::size_t, const ImageRef&, const FrameTimes&) { FAIL("called"); });
  }
}
