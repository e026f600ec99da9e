#include "pipeline/slice_spread.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

std::pair<int, int> colour_classes(const std::array<double, 3>& bu, const std::array<double, 3>& bv, int width) {
  // Positions (Cm·i, Cn·j) apart, (i, j) ≠ 0, must be at least KW + 1 bins apart along some axis
  // (stencils start at floor(q) − KW/2 + 1, so they then share no bin), with 0.01 bins of slack
  // for a mirrored point, whose stencil sits at −q(−p) = q(p) to rounding. Checked over
  // |i|, |j| ≤ 8; beyond, σ_min·|(Cm·i, Cn·j)|/√3 ≥ σ_min·9·min(Cm, Cn)/√3 bounds the distance
  // (σ_min: the smaller singular value of [bu bv]). The cheapest Cm·Cn launches win.
  const double need = width + 1.01;
  double uu = 0, uv = 0, vv = 0;
  for (int a = 0; a < 3; ++a) uu += bu[a] * bu[a], uv += bu[a] * bv[a], vv += bv[a] * bv[a];
  const double sigma_min = std::sqrt(std::max(0.0, (uu + vv - std::sqrt((uu - vv) * (uu - vv) + 4 * uv * uv)) / 2));
  if (!(sigma_min > 0)) fail(ErrorKind::Other, "internal: a degenerate slice plane");
  auto separated = [&](int cm, int cn) {
    if (sigma_min * 9.0 * std::min(cm, cn) / std::sqrt(3.0) < need) return false;
    for (int i = -8; i <= 8; ++i)
      for (int j = -8; j <= 8; ++j) {
        if (i == 0 && j == 0) continue;
        double d = 0;
        for (int a = 0; a < 3; ++a) d = std::max(d, std::fabs(i * cm * bu[a] + j * cn * bv[a]));
        if (d < need) return false;
      }
    return true;
  };
  std::pair<int, int> best{0, 0};
  for (int cm = 1; cm <= 64; ++cm)
    for (int cn = 1; cn <= 64; ++cn) {
      if (best.first && cm * cn >= best.first * best.second) break;
      if (separated(cm, cn)) {
        best = {cm, cn};
        break;
      }
    }
  if (!best.first) fail(ErrorKind::Other, "internal: no colour classes separate the slice's stencils");
  return best;
}

namespace {
// The kernels' view of the stored spectrum: its extent, the stored index of bin 0, the Nyquist bins.
std::array<cl_int4, 3> layout_args(const DeviceSpectrum& spectrum) {
  const SpectrumGeometry& g = spectrum.geometry;
  const auto origin = spectrum.origin();
  return {cl_int4{{cl_int(g.stored[0]), cl_int(g.stored[1]), cl_int(g.stored[2]), 0}},
          cl_int4{{origin[0], origin[1], origin[2], 0}},
          cl_int4{{cl_int(g.padded[0] / 2), cl_int(g.padded[1] / 2), cl_int(g.padded[2] / 2), 0}}};
}
}  // namespace

SliceSpreader::SliceSpreader(DeviceState& device, const DeviceSpectrum& spectrum)
    : device_(device), spectrum_(spectrum) {
  if (spectrum.geometry.precision != Precision::float32 || spectrum.partitioned() ||
      spectrum.footprint.limits_columns())
    fail(ErrorKind::Usage, "the adjoint needs a whole float32 spectrum (no int16, partition or known views)");
  points_ = device.kernel("slice_spread.cl", spectrum.kernel.build_options(), "spread_points");
  scatter_ = device.kernel("slice_spread.cl", spectrum.kernel.build_options(), "spread_scatter");
  pose_ = device.kernel("slice_pose.cl", spectrum.kernel.build_options(), "pose_sums");
}

void SliceSpreader::ensure_size(int size) {
  if (size == size_) return;
  const std::size_t n = std::size_t(size) + 1;
  tables_.create(device_, size, "adjoint tables");
  adj_ = create_buffer(device_, CL_MEM_READ_ONLY, std::size_t(size / 2 + 1) * std::size_t(size) * sizeof(cl_float2),
                       "slice adjoint");
  const std::size_t points = std::size_t(size / 2 + 2) * n;
  first_ = create_buffer(device_, CL_MEM_READ_WRITE, points * sizeof(cl_int4), "spread points");
  value_ = create_buffer(device_, CL_MEM_READ_WRITE, points * sizeof(cl_float2), "spread points");
  weights_ = create_buffer(device_, CL_MEM_READ_WRITE,
                           points * 3 * std::size_t(spectrum_.kernel.width) * sizeof(cl_float), "spread points");
  pose_sums_ =
      create_buffer(device_, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, points * 8 * sizeof(cl_float), "pose sums");
  size_ = size;
}

void SliceSpreader::upload(const View& view, const SliceGrid& grid, const std::complex<float>* slice_adjoint) {
  const int M = grid.size;
  ensure_size(M);
  cl_command_queue q = device_.queue.get();
  tables_.write(q, make_slice_tables(spectrum_.geometry, view, grid), true);
  cl::check(clEnqueueWriteBuffer(q, adj_.get(), CL_TRUE, 0, std::size_t(M / 2 + 1) * std::size_t(M) * sizeof(cl_float2),
                                 slice_adjoint, 0, nullptr, nullptr),
            "clEnqueueWriteBuffer(slice adjoint)");
}

double SliceSpreader::spread(const View& view, const SliceGrid& grid, const std::complex<float>* slice_adjoint,
                             cl_mem acc) {
  const int M = grid.size;
  upload(view, grid, slice_adjoint);
  const SlicePlane plane = slice_plane(spectrum_.geometry, view, grid);
  const std::size_t n = std::size_t(M) + 1;
  const auto& bu = plane.bins_u;
  const auto& bv = plane.bins_v;
  const auto [ext, org, nyq] = layout_args(spectrum_);
  cl_int m_arg = M;
  const auto [cls_m, cls_n] = colour_classes(bu, bv, spectrum_.kernel.width);
  const std::size_t span_m = (std::size_t(M) + std::size_t(cls_m)) / std::size_t(cls_m);
  const std::size_t span_n = (std::size_t(M) + std::size_t(cls_n)) / std::size_t(cls_n);
  // The classes' launches run back to back on the in-order queue: timed from the first enqueue
  // to the last one's completion (their events are not kept).
  const auto t0 = std::chrono::steady_clock::now();
  set_args(points_.get(), m_arg, nyq, tables_.col_bin.get(), tables_.col_frac.get(), tables_.row_bin.get(),
           tables_.row_frac.get(), tables_.col_phase.get(), tables_.row_phase.get(), adj_.get(), first_.get(),
           value_.get(), weights_.get());
  enqueue_kernel(device_, points_.get(), "spread_points", {std::size_t(M / 2 + 2), n});
  cl_kernel sk = scatter_.get();
  cl::Event last;
  for (cl_int cm = 0; cm < cls_m; ++cm)
    for (cl_int cn = 0; cn < cls_n; ++cn) {
      set_args(sk, acc, ext, org, m_arg, cls_m, cls_n, cm, cn, first_.get(), value_.get(), weights_.get());
      last = enqueue_kernel(device_, sk, "spread_scatter", {span_m, span_n});
    }
  wait_ms(last, "spread_scatter");
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::array<double, 8> SliceSpreader::pose_sums(const View& view, const SliceGrid& grid,
                                               const std::complex<float>* slice_adjoint) {
  const int M = grid.size;
  upload(view, grid, slice_adjoint);
  const auto [ext, org, nyq] = layout_args(spectrum_);
  cl_int m_arg = M;
  cl_float dw = float(grid.step());
  const std::size_t n = std::size_t(M) + 1, points = std::size_t(M / 2 + 2) * n;
  set_args(pose_.get(), spectrum_.buffer.get(), ext, org, nyq, m_arg, dw, tables_.col_bin.get(), tables_.col_frac.get(),
           tables_.row_bin.get(), tables_.row_frac.get(), tables_.col_phase.get(), tables_.row_phase.get(), adj_.get(),
           pose_sums_.get());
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
