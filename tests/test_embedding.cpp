// An application that runs OpenCL itself hands the library its own context and queue
// (Device::wrap) and gets images in its own buffers (render_to, render_async). The
// references: the same renderer on a Device the library opened itself, and the phantom's
// exact projection.
#include <CL/cl.h>

#include <catch2/catch.hpp>

#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "test_support.hpp"

namespace {

using namespace fwvr;

// What a host application owns: its platform's first device, a context, an in-order queue.
struct AppOpenCl {
  cl_platform_id platform = nullptr;
  cl_device_id device = nullptr;
  cl_context context = nullptr;
  cl_command_queue queue = nullptr;
  explicit AppOpenCl(cl_command_queue_properties props) {
    // The device the library's own Device::open() picks (index 0 or FWVR_DEVICE), for a fair comparison.
    const DeviceInfo want = test::device().info();
    cl_uint np = 0;
    REQUIRE(clGetPlatformIDs(0, nullptr, &np) == CL_SUCCESS);
    std::vector<cl_platform_id> ps(np);
    REQUIRE(clGetPlatformIDs(np, ps.data(), nullptr) == CL_SUCCESS);
    for (cl_platform_id p : ps) {
      cl_uint nd = 0;
      if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &nd) != CL_SUCCESS) continue;
      std::vector<cl_device_id> ds(nd);
      REQUIRE(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, nd, ds.data(), nullptr) == CL_SUCCESS);
      for (cl_device_id d : ds) {
        char name[512] = {};
        clGetDeviceInfo(d, CL_DEVICE_NAME, sizeof name - 1, name, nullptr);
        if (!device && want.name == name) {
          platform = p;
          device = d;
        }
      }
    }
    REQUIRE(device);
    cl_int err = CL_SUCCESS;
    context = clCreateContext(nullptr, 1, &device, nullptr, nullptr, &err);
    REQUIRE(err == CL_SUCCESS);
    queue = clCreateCommandQueue(context, device, props, &err);
    REQUIRE(err == CL_SUCCESS);
  }
  ~AppOpenCl() {
    clReleaseCommandQueue(queue);
    clReleaseContext(context);
  }
  cl_uint context_refs() const {
    cl_uint n = 0;
    clGetContextInfo(context, CL_CONTEXT_REFERENCE_COUNT, sizeof n, &n, nullptr);
    return n;
  }
  std::vector<float> read(cl_mem m, std::size_t offset, std::size_t count) const {
    std::vector<float> v(count);
    REQUIRE(clEnqueueReadBuffer(queue, m, CL_TRUE, offset, count * sizeof(float), v.data(), 0, nullptr, nullptr) ==
            CL_SUCCESS);
    return v;
  }
};

Image as_image(const std::vector<float>& v, int w, int h) {
  Image im(w, h);
  im.pixels = v;
  return im;
}

}  // namespace

TEST_CASE("a wrapped application context renders into the application's buffers", "[embedding]") {
  AppOpenCl app(CL_QUEUE_PROFILING_ENABLE);
  const cl_uint refs_before = app.context_refs();
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:gaussians:40", phantom, volume));
  const View view = View::degrees(60, 30);
  const ImageGeometry g{48, 40, 1.1};
  // The reference: the library's own device and the plain render().
  FvrRenderer own(test::device(), volume, {}, FftBackend::fftw);
  const Image reference = own.render(view, g);
  REQUIRE(rel_l2(reference, phantom.project(view, g)) < 5e-3);

  for (FftBackend fft : {FftBackend::fftw, FftBackend::clfft}) {
    INFO("backend " << fft_backend_name(fft));
    {
      Device wrapped = Device::wrap(app.context, app.device, app.queue);
      CHECK(wrapped.context() == app.context);
      CHECK(wrapped.queue() == app.queue);
      CHECK(app.context_refs() > refs_before);  // the library holds its own reference meanwhile
      FvrRenderer r(wrapped, volume, {}, fft);
      // render() on the wrapped device equals the library-opened one.
      CHECK(rel_l2(r.render(view, g), reference) < 1e-6);

      // render_to: into the application's buffer at an offset, around which nothing is touched.
      const std::size_t pixels = std::size_t(g.width) * g.height, pad = 16;
      std::vector<float> sentinel(pixels + 2 * pad, -7.0f);
      cl_int err = CL_SUCCESS;
      cl_mem out = clCreateBuffer(app.context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR,
                                  sentinel.size() * sizeof(float), sentinel.data(), &err);
      REQUIRE(err == CL_SUCCESS);
      FrameTimes t;
      r.render_to(view, g, out, pad * sizeof(float), &t);
      auto all = app.read(out, 0, sentinel.size());
      CHECK(rel_l2(as_image(std::vector<float>(all.begin() + pad, all.begin() + pad + std::ptrdiff_t(pixels)), g.width,
                            g.height),
                   reference) < 1e-6);
      CHECK(all.front() == -7.0f);
      CHECK(all[pad - 1] == -7.0f);
      CHECK(all[pad + pixels] == -7.0f);
      CHECK(all.back() == -7.0f);

      // render_async: the event completes with the image in place; the application's next
      // command (a copy) follows it on the same queue without a host wait in between.
      cl_mem copy = clCreateBuffer(app.context, CL_MEM_READ_WRITE, pixels * sizeof(float), nullptr, &err);
      REQUIRE(err == CL_SUCCESS);
      const View other = View::degrees(100, 250);
      cl_event done = r.render_async(other, g, out, 0);
      REQUIRE(done);
      REQUIRE(clEnqueueCopyBuffer(app.queue, out, copy, 0, 0, pixels * sizeof(float), 1, &done, nullptr) == CL_SUCCESS);
      REQUIRE(clWaitForEvents(1, &done) == CL_SUCCESS);
      clReleaseEvent(done);
      CHECK(rel_l2(as_image(app.read(copy, 0, pixels), g.width, g.height), own.render(other, g)) < 1e-6);

      // A buffer too small for the image is a usage error naming the sizes, not an overrun.
      cl_mem small = clCreateBuffer(app.context, CL_MEM_READ_WRITE, 64, nullptr, &err);
      REQUIRE(err == CL_SUCCESS);
      try {
        r.render_to(view, g, small);
        FAIL("no error for a 64-byte buffer");
      } catch (const Error& e) {
        CHECK(e.kind() == ErrorKind::Usage);
        CHECK(std::string(e.what()).find("64 bytes") != std::string::npos);
      }
      clReleaseMemObject(small);
      clReleaseMemObject(copy);
      clReleaseMemObject(out);
    }
    // Nothing taken over: with the Device and renderer gone the application's queue still
    // works and, with FFTW, its context is back to its own references. clFFT keeps the
    // programs it compiled in a per-context cache until clfftTeardown (process exit),
    // which holds context references of its own.
    // (After clFinish: PoCL drops an event's context reference when it retires the command.)
    CHECK(clFinish(app.queue) == CL_SUCCESS);
    if (fft == FftBackend::fftw) CHECK(app.context_refs() == refs_before);
  }
}

TEST_CASE("a wrapped queue without profiling renders, with device times read as 0", "[embedding]") {
  AppOpenCl app(0);
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:gaussians:40", phantom, volume));
  Device wrapped = Device::wrap(app.context, app.device, app.queue);
  FvrRenderer r(wrapped, volume, {}, FftBackend::fftw);
  const ImageGeometry g{48, 40, 1.1};
  FrameTimes t;
  const Image im = r.render(View::degrees(30, 40), g, &t);
  CHECK(rel_l2(im, phantom.project(View::degrees(30, 40), g)) < 5e-3);
  CHECK(t.slice_ms == 0.0);
}

TEST_CASE("Device::wrap refuses null handles and a queue of another context", "[embedding]") {
  AppOpenCl a(CL_QUEUE_PROFILING_ENABLE), b(CL_QUEUE_PROFILING_ENABLE);
  CHECK_THROWS_AS(Device::wrap(nullptr, a.device, a.queue), Error);
  try {
    Device::wrap(a.context, a.device, b.queue);
    FAIL("a foreign queue was accepted");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Usage);
    CHECK(std::string(e.what()).find("another context") != std::string::npos);
  }
}
