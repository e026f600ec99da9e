#include "pipeline/spectrum_adjoint.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <string>

#include "fwvr/error.hpp"
#include "pipeline/fftw_wisdom.hpp"

namespace fwvr::detail {

namespace {
constexpr double kPi = 3.14159265358979323846;

AxisFold axis_fold(long stored, long origin, const AxisLayout& axis) {
  AxisFold f;
  const long p = axis.p_size;
  f.by_residue.resize(std::size_t(p));
  for (long s = 0; s < stored; ++s) {
    const long k = s - origin;
    const long r = ((k % p) + p) % p;
    f.by_residue[std::size_t(r)].push_back({s, std::polar(1.0, 2.0 * kPi * double(k) * axis.delta / double(p))});
  }
  return f;
}

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

SpectrumAdjoint::SpectrumAdjoint(const SpectrumGeometry& geometry, const KernelFunction& kernel,
                                 const KernelOptions& options)
    : g_(geometry) {
  for (int a = 0; a < 3; ++a) {
    axes_[a] = axis_layout(g_.box[a], g_.padded[a]);
    const double p = double(axes_[a].p_size);
    weight_[a] = kernel.pre_weights(axes_[a].position(0) / p, 1.0 / p, std::size_t(axes_[a].n_size), options.deapodize,
                                    options.prefilter);
  }
  const std::array<int, 3> origin = stored_origin(g_);
  for (int a = 0; a < 3; ++a) fold_[a] = axis_fold(long(g_.stored[a]), origin[a], axes_[a]);
  const long px = axes_[0].p_size, py = axes_[1].p_size, pz = axes_[2].p_size;
  hx_ = px / 2 + 1;
  grid_ = fftw_alloc<std::complex<float>>(std::size_t(hx_) * std::size_t(py) * std::size_t(pz));
  std::lock_guard lock(fftw_planner_mutex());
  fftw_use_threads();
  fftwf_plan_with_nthreads(omp_get_max_threads());
  const std::string key = "c2r3d-" + std::to_string(pz) + "x" + std::to_string(py) + "x" + std::to_string(px) +
                          "-inplace-t" + std::to_string(omp_get_max_threads());
  auto* c = reinterpret_cast<fftwf_complex*>(grid_.get());
  plan_.reset(plan_with_wisdom(key, 0, [&](unsigned flags) {
    return fftwf_plan_dft_c2r_3d(int(pz), int(py), int(px), c, reinterpret_cast<float*>(c), flags);
  }));
  fftw_use_threads();
  if (!plan_) fail(ErrorKind::Other, "FFTW could not plan the adjoint's 3-D FFT");
}

void SpectrumAdjoint::apply(const std::complex<float>* acc, float* volume) {
  const auto t0 = Clock::now();
  const long px = axes_[0].p_size, py = axes_[1].p_size, pz = axes_[2].p_size;
  const long sx = long(g_.stored[0]), sy = long(g_.stored[1]);
  const AxisFold &fx = fold_[0], &fy = fold_[1], &fz = fold_[2];
  // F'(c) = Σ_{k ≡ c} H(k) e^{2πi k·δ/P}; the c2r input is its Hermitian part,
  // (F'(c) + conj F'(−c)) / 2, on the half grid c_x ∈ [0, P_x/2]. Each grid bin gathers its
  // own sums (no two threads write one bin), in a fixed order.
  auto folded = [&](long cx, long cy, long cz) {
    std::complex<double> sum = 0.0;
    for (const auto& ez : fz.by_residue[std::size_t(cz)])
      for (const auto& ey : fy.by_residue[std::size_t(cy)]) {
        const std::complex<double> pyz = ey.phase * ez.phase;
        const std::complex<float>* row = acc + std::size_t(sx) * std::size_t(ey.stored + sy * ez.stored);
        for (const auto& ex : fx.by_residue[std::size_t(cx)])
          sum += pyz * ex.phase * std::complex<double>(row[ex.stored]);
      }
    return sum;
  };
  std::complex<float>* grid = grid_.get();
#pragma omp parallel for schedule(dynamic, 1)
  for (long cz = 0; cz < pz; ++cz) {
    const long mz = cz == 0 ? 0 : pz - cz;
    for (long cy = 0; cy < py; ++cy) {
      const long my = cy == 0 ? 0 : py - cy;
      std::complex<float>* out = grid + std::size_t(hx_) * std::size_t(cy + py * cz);
      for (long cx = 0; cx < hx_; ++cx) {
        const long mx = cx == 0 ? 0 : px - cx;
        const std::complex<double> h = 0.5 * (folded(cx, cy, cz) + std::conj(folded(mx, my, mz)));
        out[cx] = std::complex<float>(h);
      }
    }
  }
  fold_ms = ms_since(t0);
  const auto t1 = Clock::now();
  fftwf_execute(plan_.get());
  fft_ms = ms_since(t1);
  const auto t2 = Clock::now();
  // The padding's transpose (a crop) and the pre-weight, voxel i at padded index n_i.
  const float* real = reinterpret_cast<const float*>(grid);
  const long row = 2 * hx_;
  const long nx = axes_[0].n_size, ny = axes_[1].n_size, nz = axes_[2].n_size;
  const long vx = long(g_.dims[0]), vy = long(g_.dims[1]), vz = long(g_.dims[2]);
  const long ox = long(g_.box_offset[0]), oy = long(g_.box_offset[1]), oz = long(g_.box_offset[2]);
  const bool whole = nx == vx && ny == vy && nz == vz;
  if (!whole) std::memset(volume, 0, std::size_t(vx * vy * vz) * sizeof(float));
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nz; ++k)
    for (long j = 0; j < ny; ++j) {
      const double wyz = weight_[1][std::size_t(j)] * weight_[2][std::size_t(k)];
      const float* src = real + row * (axes_[1].to_array(j) + py * axes_[2].to_array(k));
      float* dst = volume + ox + vx * ((oy + j) + vy * (oz + k));
      for (long i = 0; i < nx; ++i)
        dst[i] = static_cast<float>(double(src[axes_[0].to_array(i)]) * weight_[0][std::size_t(i)] * wyz);
    }
  weight_ms = ms_since(t2);
}

}  // namespace fwvr::detail
