// Consumer smoke test of the installed fwvr package, written as an application that runs
// OpenCL itself: it creates its own context and queue, hands them to Device::wrap, renders
// the 32³ Gaussian phantom into its own device buffer and compares the image with the
// phantom's exact projection and with the library's own Device::open() path.
// Exit 0 when both agree (rel_l2 ≤ 1e-2 vs exact, ≤ 1e-6 between paths), 1 otherwise,
// 2 on an fwvr::Error.
#include <CL/cl.h>

#include <cstdio>
#include <exception>
#include <vector>

#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"

namespace {

struct OwnOpenCl {  // what the application owns, released by it
  cl_device_id device = nullptr;
  cl_context context = nullptr;
  cl_command_queue queue = nullptr;
  bool ok = false;
  OwnOpenCl() {
    cl_platform_id platform = nullptr;
    cl_uint n = 0;
    if (clGetPlatformIDs(1, &platform, &n) != CL_SUCCESS || n == 0) return;
    if (clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 1, &device, &n) != CL_SUCCESS || n == 0) return;
    cl_int err = CL_SUCCESS;
    context = clCreateContext(nullptr, 1, &device, nullptr, nullptr, &err);
    if (err != CL_SUCCESS) return;
    queue = clCreateCommandQueue(context, device, 0, &err);
    ok = err == CL_SUCCESS;
  }
  ~OwnOpenCl() {
    if (queue) clReleaseCommandQueue(queue);
    if (context) clReleaseContext(context);
  }
};

}  // namespace

int main() {
  try {
    fwvr::Phantom phantom;
    fwvr::Volume volume;
    if (!fwvr::parse_phantom_spec("phantom:gaussians:32", phantom, volume)) {
      std::fprintf(stderr, "consumer: phantom:gaussians:32 not recognised\n");
      return 1;
    }
    OwnOpenCl app;
    if (!app.ok) {
      std::fprintf(stderr, "consumer: could not create an OpenCL context of its own\n");
      return 1;
    }
    const fwvr::View view = fwvr::View::degrees(30, 40);
    fwvr::Device wrapped = fwvr::Device::wrap(app.context, app.device, app.queue);
    fwvr::FvrRenderer renderer(wrapped, volume, {});
    const fwvr::ImageGeometry geometry = renderer.default_geometry();
    const std::size_t pixels = std::size_t(geometry.width) * std::size_t(geometry.height);
    cl_int err = CL_SUCCESS;
    cl_mem out = clCreateBuffer(app.context, CL_MEM_READ_WRITE, pixels * sizeof(float), nullptr, &err);
    if (err != CL_SUCCESS) return 1;
    renderer.render_to(view, geometry, out);
    fwvr::Image image(geometry.width, geometry.height);
    err = clEnqueueReadBuffer(app.queue, out, CL_TRUE, 0, pixels * sizeof(float), image.pixels.data(), 0, nullptr,
                              nullptr);
    clReleaseMemObject(out);
    if (err != CL_SUCCESS) return 1;

    fwvr::Device own = fwvr::Device::open();
    fwvr::FvrRenderer reference(own, volume, {});
    const double err_exact = fwvr::rel_l2(image, phantom.project(view, geometry));
    const double err_paths = fwvr::rel_l2(image, reference.render(view, geometry));
    std::printf(
        "consumer: device '%s' (wrapped), %dx%d image into its own cl_mem, rel_l2 vs exact %.3g, vs Device::open "
        "%.3g\n",
        wrapped.info().name.c_str(), image.width, image.height, err_exact, err_paths);
    if (!(err_exact <= 1e-2) || !(err_paths <= 1e-6)) {
      std::fprintf(stderr, "consumer: rel_l2 %.3g (limit 1e-2) / %.3g (limit 1e-6)\n", err_exact, err_paths);
      return 1;
    }
    return 0;
  } catch (const fwvr::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
