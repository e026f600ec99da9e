// PlaneFft: the plane FFT of stage 1, whole or split for the bins known views keep.
#include "pipeline/plane_fft.hpp"

#include <algorithm>
#include <mutex>
#include <string>

#include "fwvr/error.hpp"
#include "pipeline/fftw_wisdom.hpp"

namespace fwvr::detail {

namespace {
// A split pays while it keeps at most this fraction of the columns (or rows).
constexpr std::size_t kSplitFraction = 4;  // 1/4
}  // namespace

PlaneFft::PlaneFft(long px, long py, long nx, long ny, const std::vector<std::int64_t>* keep, int threads,
                   double* plan_ms)
    : px_(px), py_(py), nx_(nx), ny_(ny), hx_(px / 2 + 1), row_(2 * (px / 2 + 1)) {
  if (keep) {
    std::vector<char> used_x(std::size_t(hx_), 0), used_y(std::size_t(py_), 0);
    for (std::int64_t off : *keep) {
      used_x[std::size_t(off % hx_)] = 1;
      used_y[std::size_t(off / hx_)] = 1;
    }
    std::vector<long> cx, cy;
    for (long x = 0; x < hx_; ++x)
      if (used_x[std::size_t(x)]) cx.push_back(x);
    for (long y = 0; y < py_; ++y)
      if (used_y[std::size_t(y)]) cy.push_back(y);
    if (cx.size() * kSplitFraction <= std::size_t(hx_))
      kept_cx_ = std::move(cx);
    else if (cy.size() * kSplitFraction <= std::size_t(py_))
      kept_cy_ = std::move(cy);
  }
  const std::size_t whole_plane = std::size_t(hx_) * std::size_t(py_);
  if (keep)
    for (int t = 0; t < threads; ++t) plane_.push_back(fftw_alloc<std::complex<float>>(whole_plane));
  if (!kept_cy_.empty())
    for (int t = 0; t < threads; ++t) {
      ytrans_.push_back(fftw_alloc<std::complex<float>>(std::size_t(py_ / 2 + 1) * std::size_t(px_)));
      line_.push_back(fftw_alloc<std::complex<float>>(std::size_t(px_)));
    }
  std::lock_guard lock(fftw_planner_mutex());
  fftw_use_threads();
  fftwf_plan_with_nthreads(1);  // executed by many threads at once, each on its own plane
  if (!kept_cx_.empty())
    plan_kept_columns(plan_ms);
  else if (!kept_cy_.empty())
    plan_kept_rows(plan_ms);
  else
    plan_whole(plan_ms);
  fftw_use_threads();
  // Planning wrote the arrays; the y transforms' columns without voxels are never written again.
  for (auto& y : ytrans_)
    std::fill(y.get(), y.get() + std::size_t(py_ / 2 + 1) * std::size_t(px_), std::complex<float>());
}

float* PlaneFft::scratch(int thread) const {
  return plane_.empty() ? nullptr : reinterpret_cast<float*>(plane_[std::size_t(thread)].get());
}

void PlaneFft::plan_whole(double* plan_ms) {
  // Planned on a scratch plane (FFTW_MEASURE writes its arrays) of the allocator's alignment:
  // thread 0's, or one made for it when the planes are transformed in their own slots.
  FftwBuffer<float> scratch;
  if (plane_.empty()) scratch = fftw_alloc<float>(std::size_t(row_) * std::size_t(py_));
  float* w = plane_.empty() ? scratch.get() : reinterpret_cast<float*>(plane_[0].get());
  alignment_ = fftwf_alignment_of(w);
  const std::string key = "r2c2d-" + std::to_string(py_) + "x" + std::to_string(px_) + "-inplace-t1";
  whole_.reset(plan_with_wisdom(
      key, 0,
      [&](unsigned flags) {
        return fftwf_plan_dft_r2c_2d(int(py_), int(px_), w, reinterpret_cast<fftwf_complex*>(w), flags);
      },
      plan_ms));
  if (!whole_) fail(ErrorKind::Other, "FFTW could not plan the preprocessing plane FFT");
}

void PlaneFft::plan_kept_columns(double* plan_ms) {
  // Planned on thread 0's plane at the offsets used: every thread's plane (same allocator,
  // same offsets) has the planned alignment.
  float* w = reinterpret_cast<float*>(plane_[0].get());
  alignment_ = fftwf_alignment_of(w);
  int n = int(px_);
  auto rows = [&](long first_row, long count, FftwPlan& plan) {
    if (count == 0) return;
    float* in = w + first_row * row_;
    const std::string key = "r2c1d-" + std::to_string(px_) + "-rows" + std::to_string(count) + "-stride" +
                            std::to_string(row_) + "-at" + std::to_string(fftwf_alignment_of(in)) + "-inplace-t1";
    plan.reset(plan_with_wisdom(
        key, 0,
        [&](unsigned flags) {
          return fftwf_plan_many_dft_r2c(1, &n, int(count), in, nullptr, 1, int(row_),
                                         reinterpret_cast<fftwf_complex*>(in), nullptr, 1, int(hx_), flags);
        },
        plan_ms));
    if (!plan) fail(ErrorKind::Other, "FFTW could not plan the preprocessing row FFTs");
  };
  rows(0, ny_ - ny_ / 2, rows_low_);
  rows(py_ - ny_ / 2, ny_ / 2, rows_high_);
  int m = int(py_);
  auto* c = reinterpret_cast<fftwf_complex*>(w);
  const std::string key = "dft1d-" + std::to_string(py_) + "-stride" + std::to_string(hx_) + "-unaligned-t1";
  column_.reset(plan_with_wisdom(
      key, FFTW_UNALIGNED,  // any column cx
      [&](unsigned flags) {
        return fftwf_plan_many_dft(1, &m, 1, c, nullptr, int(hx_), 1, c, nullptr, int(hx_), 1, FFTW_FORWARD, flags);
      },
      plan_ms));
  if (!column_) fail(ErrorKind::Other, "FFTW could not plan the preprocessing column FFT");
}

void PlaneFft::plan_kept_rows(double* plan_ms) {
  float* w = reinterpret_cast<float*>(plane_[0].get());
  alignment_ = fftwf_alignment_of(w);
  auto* yt = reinterpret_cast<fftwf_complex*>(ytrans_[0].get());
  int n = int(py_);
  auto cols = [&](long first_x, long count, FftwPlan& plan) {
    if (count == 0) return;
    const std::string key = "r2c1d-" + std::to_string(py_) + "-cols" + std::to_string(count) + "-istride" +
                            std::to_string(row_) + "-ostride" + std::to_string(px_) + "-at" +
                            std::to_string(fftwf_alignment_of(w + first_x)) + "-" +
                            std::to_string(fftwf_alignment_of(reinterpret_cast<float*>(yt + first_x))) + "-t1";
    plan.reset(plan_with_wisdom(
        key, 0,
        [&](unsigned flags) {
          return fftwf_plan_many_dft_r2c(1, &n, int(count), w + first_x, nullptr, int(row_), 1, yt + first_x, nullptr,
                                         int(px_), 1, flags);
        },
        plan_ms));
    if (!plan) fail(ErrorKind::Other, "FFTW could not plan the preprocessing column FFTs");
  };
  cols(0, nx_ - nx_ / 2, cols_low_);
  cols(px_ - nx_ / 2, nx_ / 2, cols_high_);
  int m = int(px_);
  auto* line = reinterpret_cast<fftwf_complex*>(line_[0].get());
  const std::string key = "dft1d-" + std::to_string(px_) + "-inplace-t1";
  line_plan_.reset(plan_with_wisdom(
      key, 0, [&](unsigned flags) { return fftwf_plan_dft_1d(m, line, line, FFTW_FORWARD, flags); }, plan_ms));
  if (!line_plan_) fail(ErrorKind::Other, "FFTW could not plan the preprocessing row FFT");
}

void PlaneFft::run(float* plane, int thread) const {
  if (!kept_cx_.empty()) {
    // The rows between the two runs are zeros, and stay so through the x FFTs.
    if (rows_low_) fftwf_execute_dft_r2c(rows_low_.get(), plane, reinterpret_cast<fftwf_complex*>(plane));
    if (rows_high_) {
      float* high = plane + (py_ - ny_ / 2) * row_;
      fftwf_execute_dft_r2c(rows_high_.get(), high, reinterpret_cast<fftwf_complex*>(high));
    }
    auto* c = reinterpret_cast<fftwf_complex*>(plane);
    for (long cx : kept_cx_) fftwf_execute_dft(column_.get(), c + cx, c + cx);
    return;
  }
  if (kept_cy_.empty()) {
    fftwf_execute_dft_r2c(whole_.get(), plane, reinterpret_cast<fftwf_complex*>(plane));
    return;
  }
  auto* yt = reinterpret_cast<fftwf_complex*>(ytrans_[std::size_t(thread)].get());
  if (cols_low_) fftwf_execute_dft_r2c(cols_low_.get(), plane, yt);
  if (cols_high_) {
    const long x0 = px_ - nx_ / 2;
    fftwf_execute_dft_r2c(cols_high_.get(), plane + x0, yt + x0);
  }
  // The kept rows' x FFTs, written over the (consumed) real plane as rows of the r2c layout.
  std::complex<float>* line = line_[std::size_t(thread)].get();
  auto* whole = reinterpret_cast<std::complex<float>*>(plane);
  const auto* ytc = reinterpret_cast<const std::complex<float>*>(yt);
  const long hy = py_ / 2 + 1;
  for (long cy : kept_cy_) {
    const bool mirrored = cy >= hy;
    const std::complex<float>* src = ytc + std::size_t(mirrored ? py_ - cy : cy) * std::size_t(px_);
    if (mirrored)
      for (long x = 0; x < px_; ++x) line[x] = std::conj(src[x]);
    else
      std::copy(src, src + px_, line);
    fftwf_execute_dft(line_plan_.get(), reinterpret_cast<fftwf_complex*>(line), reinterpret_cast<fftwf_complex*>(line));
    std::copy(line, line + hx_, whole + std::size_t(cy) * std::size_t(hx_));
  }
}

}  // namespace fwvr::detail
