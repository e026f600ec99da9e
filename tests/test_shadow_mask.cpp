// Images are exactly 0 where the ray misses the volume's box, and unchanged where it meets it:
// against an independent slab test of each pixel's ray, for render() (host) and render_to()
// (the device kernel), which must agree.
#include <catch2/catch.hpp>

#include <CL/cl.h>

#include <cmath>

#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

// Does the ray of pixel (r, c) meet the box [-N s/2, N s/2] grown by `grow` per side?
bool ray_meets_box(const Volume& v, const View& view, const ImageGeometry& g, int r, int c, double grow) {
  const Vec3 d = view.direction(), u = view.u(), w = view.v();
  double tmin = -1e300, tmax = 1e300;
  for (int a = 0; a < 3; ++a) {
    const double h = double(v.dims[a]) * v.spacing[a] / 2 + grow;
    const double s = g.column_offset(c) * u[a] + g.row_offset(r) * w[a];
    if (std::fabs(d[a]) < 1e-12) {
      if (std::fabs(s) > h) return false;
      continue;
    }
    const double t0 = (-h - s) / d[a], t1 = (h - s) / d[a];
    tmin = std::max(tmin, std::min(t0, t1));
    tmax = std::min(tmax, std::max(t0, t1));
  }
  return tmin <= tmax;
}

}  // namespace

TEST_CASE("pixels whose ray misses the box are 0, the rest unchanged, host and device alike", "[shadow]") {
  Phantom p;
  Volume v;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:16", p, v));  // reaches its faces: leakage all around
  v.spacing = {1.0, 1.25, 1.5};
  SpectrumOptions masked, open;
  masked.pad = open.pad = 0.1;  // little padding: wrapped copies land in the image
  open.mask_shadow = false;
  FvrRenderer with(test::device(), v, masked, FftBackend::fftw), without(test::device(), v, open, FftBackend::fftw);
  const ImageGeometry g = with.default_geometry();
  cl_int err = CL_SUCCESS;
  cl_context ctx = nullptr;
  REQUIRE(clGetCommandQueueInfo(test::device().queue(), CL_QUEUE_CONTEXT, sizeof ctx, &ctx, nullptr) == CL_SUCCESS);
  const std::size_t bytes = std::size_t(g.width) * std::size_t(g.height) * sizeof(float);
  cl_mem buffer = clCreateBuffer(ctx, CL_MEM_READ_WRITE, bytes + 64, nullptr, &err);
  REQUIRE(err == CL_SUCCESS);
  for (const View& view : {View::degrees(0, 0), View::degrees(90, 0), View::degrees(63, 27), View::degrees(140, 200)}) {
    const Image a = with.render(view, g), b = without.render(view, g);
    with.render_to(view, g, buffer, 64);
    Image dev(g.width, g.height);
    REQUIRE(clEnqueueReadBuffer(test::device().queue(), buffer, CL_TRUE, 64, bytes, dev.pixels.data(), 0, nullptr,
                                nullptr) == CL_SUCCESS);
    int cleared = 0;
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const float x = a.at(r, c), y = b.at(r, c), z = dev.at(r, c);
        // The mask keeps rays within 1e-5 of the box's size of a face (rounding): decide only
        // pixels clearly inside or outside it.
        if (ray_meets_box(v, view, g, r, c, -1e-4)) {
          CHECK(x == y);  // unchanged where the ray meets the box
        } else if (!ray_meets_box(v, view, g, r, c, 1e-4)) {
          CHECK(x == 0.0f);
          cleared += y != 0.0f;
        }
        CHECK(z == x);  // the device kernel decides as the host does
      }
    INFO("view " << view.theta << ", " << view.phi << ": " << cleared << " pixels cleared");
    CHECK(cleared > 0);  // the unmasked image does leak there
  }
  clReleaseMemObject(buffer);
}
