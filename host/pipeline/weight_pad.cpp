// Stage 1 of preprocessing: the kernel's separable pre-weight (deapodisation, or the
// B-spline prefilter), zero padding, and the 2-D real-to-complex FFT of every z-plane of
// the box. Each thread owns one padded real plane; the plane spectra are kept for stage 2.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>

#include "fwvr/error.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

PlaneSpectra weight_pad_planes(const Volume& volume, const SpectrumGeometry& g, const InterpKernel& kernel,
                               const SpectrumOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  PlaneSpectra out;
  auto& axes = out.axes;
  for (int a = 0; a < 3; ++a) axes[a] = axis_layout(g.box[a], g.padded[a]);
  const long px = axes[0].p_size, py = axes[1].p_size;
  out.hx = px / 2 + 1;
  const long row = 2 * out.hx;  // floats per padded real row (in-place r2c)
  const long nx = axes[0].n_size, ny = axes[1].n_size, nz = axes[2].n_size;
  const long vx = long(g.dims[0]), vy = long(g.dims[1]);
  const long ox = long(g.box_offset[0]), oy = long(g.box_offset[1]), oz = long(g.box_offset[2]);

  std::array<std::vector<double>, 3> weight;
  for (int a = 0; a < 3; ++a) {
    weight[a].resize(g.box[a]);
    for (long i = 0; i < axes[a].n_size; ++i)
      weight[a][i] =
          kernel.pre_weight(axes[a].position(i) / double(axes[a].p_size), options.deapodize, options.prefilter);
  }
  const int threads = omp_get_max_threads();
  out.plane_complex = std::size_t(out.hx) * std::size_t(py);
  out.planes = fftw_alloc<std::complex<float>>(out.plane_complex * std::size_t(nz));
  std::vector<FftwBuffer<float>> plane_work;
  for (int t = 0; t < threads; ++t) plane_work.push_back(fftw_alloc<float>(std::size_t(row) * py));
  FftwPlan plan2d;
  {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    fftwf_plan_with_nthreads(1);  // executed by many threads at once, each on its own plane
    float* w = plane_work[0].get();
    plan2d.reset(fftwf_plan_dft_r2c_2d(int(py), int(px), w, reinterpret_cast<fftwf_complex*>(w), FFTW_ESTIMATE));
    fftw_use_threads();
  }
  if (!plan2d) fail(ErrorKind::Other, "FFTW could not plan the preprocessing plane FFT");
  bool finite = true;
  std::complex<float>* planes = out.planes.get();
  const std::size_t plane_complex = out.plane_complex;
#pragma omp parallel for schedule(dynamic, 1) reduction(&& : finite) num_threads(threads)
  for (long k = 0; k < nz; ++k) {
    float* plane = plane_work[std::size_t(omp_get_thread_num())].get();
    std::memset(plane, 0, sizeof(float) * std::size_t(row) * py);
    for (long j = 0; j < ny; ++j) {
      float* line = plane + axes[1].to_array(j) * row;
      double wyz = weight[1][j] * weight[2][k];
      const float* src = volume.voxels.data() + ox + vx * ((oy + j) + vy * (oz + k));
      for (long i = 0; i < nx; ++i) {
        float v = src[i];
        finite = finite && std::isfinite(v);
        line[axes[0].to_array(i)] = static_cast<float>(v * weight[0][i] * wyz);
      }
    }
    fftwf_execute_dft_r2c(plan2d.get(), plane, reinterpret_cast<fftwf_complex*>(plane));
    std::memcpy(static_cast<void*>(planes + plane_complex * std::size_t(k)), plane,
                plane_complex * sizeof(std::complex<float>));
  }
  if (!finite) fail(ErrorKind::Data, volume.source + ": volume contains NaN or Inf values");
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace fwvr::detail
