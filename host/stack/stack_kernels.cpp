// The stack's device work: buffers, the view_interp launch (kernels/view_interp.cl),
// the column mirror of a level-0 plane and read-back of coefficient planes.
#include <cmath>

#include "cl/launch.hpp"
#include "stack/stack_impl.hpp"

namespace fwvr::detail {

void ViewStackImpl::allocate() {
  auto& st = state();
  info.bytes = plane_bytes() * std::size_t(info.nodes);
  stack = create_buffer(st, CL_MEM_READ_WRITE, info.bytes, "view-interpolation stack");
  cl_mem_flags flags = fwvr->plane_flags(info.coef_size);
  out = create_buffer(st, flags, plane_bytes(), "interpolated coefficients");
  kernel = st.kernel("view_interp.cl", "", "view_interp");
}

double ViewStackImpl::run(const Weights& w) {
  cl_int16 node{}, flags{};
  cl_float16 weight{};
  for (int q = 0; q < 16; ++q) {
    node.s[q] = q < w.count ? w.node[q] : 0;
    flags.s[q] = q < w.count ? w.flags[q] : 0;
    weight.s[q] = q < w.count ? w.weight[q] : 0.0f;
  }
  const cl_int n = info.coef_size, count = w.count;
  const float col_shift = float((info.geometry.width - 1) / double(info.slice_size));
  const float row_shift = float((info.geometry.height - 1) / double(info.slice_size));
  cl_kernel k = kernel.get();
  cl_mem st = stack.get(), o = out.get();
  set_args(k, st, n, count, node, weight, flags, col_shift, row_shift, o);
  return run_kernel(state(), k, "view_interp", {std::size_t(n), std::size_t(n)});
}

void ViewStackImpl::mirror_columns(cl_mem src, int n, cl_mem dst) {
  if (!mirror_kernel) {
    mirror_kernel = state().kernel("view_interp.cl", "", "mirror_columns");
    const double shift = (info.geometry.width - 1) / double(info.slice_size);
    std::vector<cl_float2> phase(static_cast<std::size_t>(n));
    for (int l = 0; l < n; ++l) {
      const int m = l < n / 2 ? l : l - n;
      // The Nyquist column is its own mirror: the real part keeps the image real.
      const double angle = -2 * kPi * m * shift;
      phase[std::size_t(l)] = m == -n / 2 ? cl_float2{{float(std::cos(angle)), 0.0f}}
                                          : cl_float2{{float(std::cos(angle)), float(std::sin(angle))}};
    }
    mirror_phase = create_buffer(state(), CL_MEM_READ_ONLY, phase.size() * sizeof(cl_float2), "mirror phase");
    cl::check(clEnqueueWriteBuffer(state().queue.get(), mirror_phase.get(), CL_TRUE, 0,
                                   phase.size() * sizeof(cl_float2), phase.data(), 0, nullptr, nullptr),
              "clEnqueueWriteBuffer(mirror phase)");
  }
  cl_kernel k = mirror_kernel.get();
  const cl_int nn = n;
  cl_mem ph = mirror_phase.get();
  set_args(k, src, nn, ph, dst);
  enqueue_kernel(state(), k, "mirror_columns", {std::size_t(n), std::size_t(n)});
}

std::vector<std::complex<float>> ViewStackImpl::read(cl_mem buffer, std::size_t offset) {
  std::vector<std::complex<float>> v(std::size_t(info.coef_size) * info.coef_size);
  cl::check(
      clEnqueueReadBuffer(state().queue.get(), buffer, CL_TRUE, offset, plane_bytes(), v.data(), 0, nullptr, nullptr),
      "clEnqueueReadBuffer(stack)");
  return v;
}

}  // namespace fwvr::detail
