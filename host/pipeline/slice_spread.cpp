#include "pipeline/slice_spread.hpp"

#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>

#include "cl/cl_error.hpp"
#include "cl/launch.hpp"
#include "fwvr/error.hpp"
#include "pipeline/fftw_wisdom.hpp"

namespace fwvr::detail {

SliceImageAdjoint::SliceImageAdjoint(int size)
    : size_(size),
      plane_(fftw_alloc<float>(std::size_t(size) * std::size_t(size))),
      half_(fftw_alloc<fftwf_complex>(std::size_t(size) * std::size_t(size / 2 + 1))) {
  std::lock_guard lock(fftw_planner_mutex());
  fftw_use_threads();
  const std::string key = "r2c2d-" + std::to_string(size) + "-outofplace-t" + std::to_string(omp_get_max_threads());
  plan_.reset(plan_with_wisdom(
      key, 0, [&](unsigned flags) { return fftwf_plan_dft_r2c_2d(size, size, plane_.get(), half_.get(), flags); }));
  if (!plan_) fail(ErrorKind::Other, "FFTW could not plan the 2-D adjoint FFT of size " + std::to_string(size));
}

void SliceImageAdjoint::apply(const float* image, int width, int height, std::complex<float>* out) {
  const std::size_t M = std::size_t(size_), half = M / 2 + 1;
  if (width > size_ || height > size_) fail(ErrorKind::Other, "internal: an image larger than its slice grid");
  // The crop's transpose: the image in the top-left W × H, zeros elsewhere.
  std::memset(plane_.get(), 0, M * M * sizeof(float));
  for (int r = 0; r < height; ++r)
    std::memcpy(plane_.get() + std::size_t(r) * M, image + std::size_t(r) * std::size_t(width),
                std::size_t(width) * sizeof(float));
  fftwf_execute(plan_.get());
  const auto* h = reinterpret_cast<const std::complex<float>*>(half_.get());
  for (std::size_t n = 0; n < M; ++n)
    for (std::size_t m = 0; m < half; ++m) {
      const float c = m == 0 || m == M / 2 ? 1.0f : 2.0f;
      out[n * half + m] = c * h[n * half + m];
    }
}

SliceSpreader::SliceSpreader(DeviceState& device, const DeviceSpectrum& spectrum)
    : device_(device), spectrum_(spectrum) {
  if (spectrum.geometry.precision != Precision::float32 || spectrum.partitioned() ||
      spectrum.footprint.limits_columns())
    fail(ErrorKind::Usage, "the adjoint needs a whole float32 spectrum (no int16, partition or known views)");
  kernel_ = device.kernel("slice_spread.cl", spectrum.kernel.build_options(), "spread_slice");
  points_ = device.kernel("slice_spread.cl", spectrum.kernel.build_options(), "spread_points");
  pose_ = device.kernel("slice_pose.cl", spectrum.kernel.build_options(), "pose_sums");
}

void SliceSpreader::ensure_size(int size) {
  if (size == size_) return;
  const std::size_t n = std::size_t(size) + 1;
  col_bin_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_int4), "spread tables");
  row_bin_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_int4), "spread tables");
  col_frac_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_float4), "spread tables");
  row_frac_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_float4), "spread tables");
  col_phase_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_float2), "spread tables");
  row_phase_ = create_buffer(device_, CL_MEM_READ_ONLY, n * sizeof(cl_float2), "spread tables");
  adj_ = create_buffer(device_, CL_MEM_READ_ONLY, std::size_t(size / 2 + 1) * std::size_t(size) * sizeof(cl_float2),
                       "slice adjoint");
  const std::size_t points = std::size_t(size / 2 + 2) * n;
  first_ = create_buffer(device_, CL_MEM_READ_WRITE, points * sizeof(cl_int4), "spread points");
  value_ = create_buffer(device_, CL_MEM_READ_WRITE, points * sizeof(cl_float2), "spread points");
  weights_ = create_buffer(device_, CL_MEM_READ_WRITE,
                           points * 3 * std::size_t(spectrum_.kernel.width) * sizeof(cl_float), "spread points");
  pose_sums_ =
      create_buffer(device_, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, points * 8 * sizeof(cl_float), "pose sums");
  if (!bad_) bad_ = create_buffer(device_, CL_MEM_READ_WRITE, sizeof(cl_int), "spread check");
  size_ = size;
}

SliceTables SliceSpreader::upload(const View& view, const SliceGrid& grid, const std::complex<float>* slice_adjoint) {
  const int M = grid.size;
  ensure_size(M);
  const SpectrumGeometry& g = spectrum_.geometry;
  SliceTables t = make_slice_tables(g, view, grid);
  const std::size_t n = std::size_t(M) + 1;
  cl_command_queue q = device_.queue.get();
  auto write = [&](const cl::Mem& buffer, std::size_t bytes, const void* data) {
    cl::check(clEnqueueWriteBuffer(q, buffer.get(), CL_TRUE, 0, bytes, data, 0, nullptr, nullptr),
              "clEnqueueWriteBuffer(adjoint tables)");
  };
  write(col_bin_, n * sizeof(cl_int4), t.col_bin.data());
  write(row_bin_, n * sizeof(cl_int4), t.row_bin.data());
  write(col_frac_, n * sizeof(cl_float4), t.col_frac.data());
  write(row_frac_, n * sizeof(cl_float4), t.row_frac.data());
  write(col_phase_, n * sizeof(cl_float2), t.col_phase.data());
  write(row_phase_, n * sizeof(cl_float2), t.row_phase.data());
  write(adj_, std::size_t(M / 2 + 1) * std::size_t(M) * sizeof(cl_float2), slice_adjoint);
  return t;
}

double SliceSpreader::spread(const View& view, const SliceGrid& grid, const std::complex<float>* slice_adjoint,
                             cl_mem acc) {
  const int M = grid.size;
  upload(view, grid, slice_adjoint);
  const SpectrumGeometry& g = spectrum_.geometry;
  const SlicePlane plane = slice_plane(g, view, grid);
  const std::size_t n = std::size_t(M) + 1;
  cl_command_queue q = device_.queue.get();
  // The plane's linear model in bins: its normal (the column axis is the normal's largest
  // component, so each column crosses the plane once) and the inverse of the plane's
  // projection onto the two other axes.
  const auto& bu = plane.bins_u;
  const auto& bv = plane.bins_v;
  const std::array<double, 3> normal{bu[1] * bv[2] - bu[2] * bv[1], bu[2] * bv[0] - bu[0] * bv[2],
                                     bu[0] * bv[1] - bu[1] * bv[0]};
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::fabs(normal[a]) > std::fabs(normal[axis])) axis = a;
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
  const double det = bu[a1] * bv[a2] - bv[a1] * bu[a2];
  if (!(std::fabs(det) > 0)) fail(ErrorKind::Other, "internal: a degenerate slice plane");
  cl_float4 inv{{float(bv[a2] / det), float(-bv[a1] / det), float(-bu[a2] / det), float(bu[a1] / det)}};
  cl_float4 fu{}, fv{}, fnormal{};
  for (int a = 0; a < 3; ++a) {
    fu.s[a] = float(bu[a]);
    fv.s[a] = float(bv[a]);
    fnormal.s[a] = float(normal[a]);
  }
  const auto origin = spectrum_.origin();
  cl_int4 ext = {{cl_int(g.stored[0]), cl_int(g.stored[1]), cl_int(g.stored[2]), 0}};
  cl_int4 org = {{origin[0], origin[1], origin[2], 0}};
  cl_int4 nyq = {{cl_int(g.padded[0] / 2), cl_int(g.padded[1] / 2), cl_int(g.padded[2] / 2), 0}};
  cl_int m_arg = M, axis_arg = axis;
  cl_kernel k = kernel_.get();
  const cl_int clear = 0;
  cl::check(clEnqueueWriteBuffer(q, bad_.get(), CL_FALSE, 0, sizeof clear, &clear, 0, nullptr, nullptr),
            "clEnqueueWriteBuffer(spread check)");
  set_args(points_.get(), m_arg, nyq, col_bin_.get(), col_frac_.get(), row_bin_.get(), row_frac_.get(),
           col_phase_.get(), row_phase_.get(), adj_.get(), first_.get(), value_.get(), weights_.get());
  cl::Event prepared = enqueue_kernel(device_, points_.get(), "spread_points", {std::size_t(M / 2 + 2), n});
  set_args(k, acc, ext, org, m_arg, fu, fv, inv, fnormal, axis_arg, first_.get(), value_.get(), weights_.get(),
           bad_.get());
  cl::Event spread = enqueue_kernel(device_, k, "spread_slice", {g.stored[std::size_t(a1)], g.stored[std::size_t(a2)]});
  const double ms = wait_ms(spread, "spread_slice") + event_ms(prepared.get());
  cl_int fault = 0;
  cl::check(clEnqueueReadBuffer(q, bad_.get(), CL_TRUE, 0, sizeof fault, &fault, 0, nullptr, nullptr),
            "clEnqueueReadBuffer(spread check)");
  if (fault) fail(ErrorKind::Other, "internal: the adjoint's spread lost a share (a bin beyond its run)");
  return ms;
}

std::array<double, 8> SliceSpreader::pose_sums(const View& view, const SliceGrid& grid,
                                               const std::complex<float>* slice_adjoint) {
  const int M = grid.size;
  upload(view, grid, slice_adjoint);
  const SpectrumGeometry& g = spectrum_.geometry;
  const auto origin = spectrum_.origin();
  cl_int4 ext = {{cl_int(g.stored[0]), cl_int(g.stored[1]), cl_int(g.stored[2]), 0}};
  cl_int4 org = {{origin[0], origin[1], origin[2], 0}};
  cl_int4 nyq = {{cl_int(g.padded[0] / 2), cl_int(g.padded[1] / 2), cl_int(g.padded[2] / 2), 0}};
  cl_int m_arg = M;
  cl_float dw = float(grid.step());
  const std::size_t n = std::size_t(M) + 1, points = std::size_t(M / 2 + 2) * n;
  set_args(pose_.get(), spectrum_.buffer.get(), ext, org, nyq, m_arg, dw, col_bin_.get(), col_frac_.get(),
           row_bin_.get(), row_frac_.get(), col_phase_.get(), row_phase_.get(), adj_.get(), pose_sums_.get());
  run_kernel(device_, pose_.get(), "pose_sums", {std::size_t(M / 2 + 2), n});
  pose_host_.resize(points * 8);
  cl::check(clEnqueueReadBuffer(device_.queue.get(), pose_sums_.get(), CL_TRUE, 0, points * 8 * sizeof(cl_float),
                                pose_host_.data(), 0, nullptr, nullptr),
            "clEnqueueReadBuffer(pose sums)");
  std::array<double, 8> total{};
  for (std::size_t p = 0; p < points; ++p)
    for (int i = 0; i < 8; ++i) total[std::size_t(i)] += double(pose_host_[p * 8 + std::size_t(i)]);
  return total;
}

}  // namespace fwvr::detail
