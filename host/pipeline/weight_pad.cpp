// Stage 1 of preprocessing: the kernel's separable pre-weight (deapodisation, or the
// B-spline prefilter), zero padding, and the 2-D real-to-complex FFT of every z-plane of
// the box, each in its own slot of the plane spectra kept for stage 2.
#include <omp.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <mutex>

#include "fwvr/error.hpp"
#include "pipeline/fftw_wisdom.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

PlaneSpectra weight_pad_planes(const Volume& volume, const SpectrumGeometry& g, const InterpKernel& kernel,
                               const SpectrumOptions& options, long z_begin, long z_end,
                               const std::vector<std::int64_t>* keep) {
  const auto t0 = std::chrono::steady_clock::now();
  PlaneSpectra out;
  auto& axes = out.axes;
  for (int a = 0; a < 3; ++a) axes[a] = axis_layout(g.box[a], g.padded[a]);
  const long px = axes[0].p_size, py = axes[1].p_size;
  out.hx = px / 2 + 1;
  const long row = 2 * out.hx;  // floats per padded real row (in-place r2c)
  const long nx = axes[0].n_size, ny = axes[1].n_size, nz = axes[2].n_size;
  const long vx = long(volume.dims[0]), vy = long(volume.dims[1]);  // g.dims may be a tapered volume's original
  const long ox = long(g.box_offset[0]), oy = long(g.box_offset[1]), oz = long(g.box_offset[2]);
  if (z_end < 0) z_end = nz;
  const long planes_here = z_end - z_begin;
  // A slab input holds only its planes: plane oz + k sits at oz + k - held.begin.
  const VolumePlanes held = held_planes(volume, options);
  const long first = long(held.begin);
  if (planes_here > 0 && (oz + z_begin < first || oz + z_end > long(held.end)))
    fail(ErrorKind::Other, "internal: preprocessing planes " + std::to_string(oz + z_begin) + ".." +
                               std::to_string(oz + z_end) + " outside the planes held");

  std::array<std::vector<double>, 3> weight;
  for (int a = 0; a < 3; ++a) {
    const double p = double(axes[a].p_size);
    weight[a] = kernel.pre_weights(axes[a].position(0) / p, 1.0 / p, std::size_t(axes[a].n_size), options.deapodize,
                                   options.prefilter);
  }
  const int threads = omp_get_max_threads();
  const std::size_t whole_plane = std::size_t(out.hx) * std::size_t(py);
  out.plane_complex = keep ? keep->size() : whole_plane;
  if (keep) out.index = *keep;
  // Each plane is padded, weighted and transformed in place in its own slot of the output
  // (a slot of hx·P_y complex values is exactly the padded real plane of the in-place r2c),
  // so every byte is written once and no plane is copied. Compact planes (`keep`) are
  // transformed in a per-thread plane that stays in cache, and only the kept values leave it:
  // the whole planes' memory is never touched (on this VM a fresh page costs ~1.5 µs).
  out.planes = fftw_alloc<std::complex<float>>(out.plane_complex * std::size_t(std::max(planes_here, 1L)));
  std::complex<float>* planes = out.planes.get();
  const std::size_t plane_complex = out.plane_complex;
  std::vector<FftwBuffer<std::complex<float>>> thread_plane;
  if (keep)
    for (int t = 0; t < omp_get_max_threads(); ++t)
      thread_plane.push_back(fftw_alloc<std::complex<float>>(whole_plane));
  // Compact planes whose values lie in few columns cx (a view plane holding the y and z axes,
  // e.g. LL) need the y FFTs of those columns only: the 2-D FFT is split into the x FFTs of the
  // rows that hold voxels and the y FFTs of the kept columns. Values in few rows cy (a plane
  // holding x and z, e.g. AP): r2c along y of the columns that hold voxels, then the x FFTs of
  // the kept rows only (a row ky > P_y/2 from the conjugate of P_y - ky). Either split sums in
  // another order than FFTW's 2-D plan: the values agree to float rounding, not to the bit.
  std::vector<long> kept_cx, kept_cy;
  if (keep) {
    std::vector<char> used_x(std::size_t(out.hx), 0), used_y(std::size_t(py), 0);
    for (std::int64_t off : *keep) {
      used_x[std::size_t(off % out.hx)] = 1;
      used_y[std::size_t(off / out.hx)] = 1;
    }
    for (long cx = 0; cx < out.hx; ++cx)
      if (used_x[std::size_t(cx)]) kept_cx.push_back(cx);
    for (long cy = 0; cy < py; ++cy)
      if (used_y[std::size_t(cy)]) kept_cy.push_back(cy);
  }
  const bool split = keep && kept_cx.size() * 4 <= std::size_t(out.hx);
  const bool split_rows = keep && !split && kept_cy.size() * 4 <= std::size_t(py);
  const long hy = py / 2 + 1;
  // split_rows: per thread the y transforms G[ky][x] (ky ≤ P_y/2; columns without voxels stay
  // 0) and one row line for the x FFT.
  std::vector<FftwBuffer<std::complex<float>>> thread_g, thread_line;
  FftwPlan plan_cols_low, plan_cols_high, plan_line;
  const long rows_low = ny - ny / 2, rows_high = ny / 2;  // voxel rows at [0, rows_low), [py - rows_high, py)
  FftwPlan plan2d, plan_rows_low, plan_rows_high, plan_column;
  if (split) {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    fftwf_plan_with_nthreads(1);
    // Planned on thread 0's plane at the offsets used, so every thread's plane (same
    // allocator, same offsets) has the planned alignment.
    float* w = reinterpret_cast<float*>(thread_plane[0].get());
    int n = int(px);
    auto rows_plan = [&](long first_row, long count, FftwPlan& plan) {
      if (count == 0) return;
      float* in = w + first_row * row;
      const std::string key = "r2c1d-" + std::to_string(px) + "-rows" + std::to_string(count) + "-stride" +
                              std::to_string(row) + "-at" + std::to_string(fftwf_alignment_of(in)) + "-inplace-t1";
      plan.reset(plan_with_wisdom(
          key, 0,
          [&](unsigned flags) {
            return fftwf_plan_many_dft_r2c(1, &n, int(count), in, nullptr, 1, int(row),
                                           reinterpret_cast<fftwf_complex*>(in), nullptr, 1, int(out.hx), flags);
          },
          &out.plan_ms));
      if (!plan) fail(ErrorKind::Other, "FFTW could not plan the preprocessing row FFTs");
    };
    rows_plan(0, rows_low, plan_rows_low);
    rows_plan(py - rows_high, rows_high, plan_rows_high);
    int m = int(py);
    auto* c = reinterpret_cast<fftwf_complex*>(w);
    const std::string key = "dft1d-" + std::to_string(py) + "-stride" + std::to_string(out.hx) + "-unaligned-t1";
    plan_column.reset(plan_with_wisdom(
        key, FFTW_UNALIGNED,
        [&](unsigned flags) {
          return fftwf_plan_many_dft(1, &m, 1, c, nullptr, int(out.hx), 1, c, nullptr, int(out.hx), 1, FFTW_FORWARD,
                                     flags);
        },
        &out.plan_ms));
    if (!plan_column) fail(ErrorKind::Other, "FFTW could not plan the preprocessing column FFT");
    fftw_use_threads();
  } else if (split_rows) {
    for (int t = 0; t < omp_get_max_threads(); ++t) {
      thread_g.push_back(fftw_alloc<std::complex<float>>(std::size_t(hy) * std::size_t(px)));
      thread_line.push_back(fftw_alloc<std::complex<float>>(std::size_t(px)));
    }
    {
      std::lock_guard lock(fftw_planner_mutex());
      fftw_use_threads();
      fftwf_plan_with_nthreads(1);
      float* w = reinterpret_cast<float*>(thread_plane[0].get());
      auto* gw = reinterpret_cast<fftwf_complex*>(thread_g[0].get());
      int n = int(py);
      // The voxel columns: x in [0, nx - nx/2) and [P_x - nx/2, P_x).
      auto cols_plan = [&](long first_x, long count, FftwPlan& plan) {
        if (count == 0) return;
        const std::string key = "r2c1d-" + std::to_string(py) + "-cols" + std::to_string(count) + "-istride" +
                                std::to_string(row) + "-ostride" + std::to_string(px) + "-at" +
                                std::to_string(fftwf_alignment_of(w + first_x)) + "-" +
                                std::to_string(fftwf_alignment_of(reinterpret_cast<float*>(gw + first_x))) + "-t1";
        plan.reset(plan_with_wisdom(
            key, 0,
            [&](unsigned flags) {
              return fftwf_plan_many_dft_r2c(1, &n, int(count), w + first_x, nullptr, int(row), 1, gw + first_x,
                                             nullptr, int(px), 1, flags);
            },
            &out.plan_ms));
        if (!plan) fail(ErrorKind::Other, "FFTW could not plan the preprocessing column FFTs");
      };
      cols_plan(0, nx - nx / 2, plan_cols_low);
      cols_plan(px - nx / 2, nx / 2, plan_cols_high);
      int m = int(px);
      auto* line = reinterpret_cast<fftwf_complex*>(thread_line[0].get());
      const std::string key = "dft1d-" + std::to_string(px) + "-inplace-t1";
      plan_line.reset(plan_with_wisdom(
          key, 0, [&](unsigned flags) { return fftwf_plan_dft_1d(m, line, line, FFTW_FORWARD, flags); }, &out.plan_ms));
      if (!plan_line) fail(ErrorKind::Other, "FFTW could not plan the preprocessing row FFT");
      fftw_use_threads();
    }
    // Planning wrote the arrays; the columns without voxels are never written again.
    for (auto& yt : thread_g) std::fill(yt.get(), yt.get() + std::size_t(hy) * std::size_t(px), std::complex<float>());
  } else {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    fftwf_plan_with_nthreads(1);  // executed by many threads at once, each on its own plane
    // Planned on a scratch plane (FFTW_MEASURE writes its arrays) of the slots' alignment.
    FftwBuffer<float> scratch = fftw_alloc<float>(std::size_t(row) * py);
    float* w = scratch.get();
    const std::string key = "r2c2d-" + std::to_string(py) + "x" + std::to_string(px) + "-inplace-t1";
    plan2d.reset(plan_with_wisdom(
        key, 0,
        [&](unsigned flags) {
          return fftwf_plan_dft_r2c_2d(int(py), int(px), w, reinterpret_cast<fftwf_complex*>(w), flags);
        },
        &out.plan_ms));
    fftw_use_threads();
    if (plan2d && !keep &&
        fftwf_alignment_of(w) != fftwf_alignment_of(reinterpret_cast<float*>(planes + plane_complex)))
      fail(ErrorKind::Other, "internal: preprocessing plane slots lose the FFT's alignment");
  }
  if (!plan2d && !split && !split_rows) fail(ErrorKind::Other, "FFTW could not plan the preprocessing plane FFT");
  // Voxel i of a row goes to x index i - nx/2, wrapped: two contiguous runs.
  const long lo = nx / 2;  // i in [lo, nx) → [0, nx - lo); i in [0, lo) → [px - lo, px)
  const double* wx = weight[0].data();
  // NaN and ±Inf are the floats whose exponent bits are all set: an integer test that
  // vectorises with the weighting, unlike std::isfinite in a short-circuit.
  constexpr std::uint32_t kExponent = 0x7f800000u;
  std::uint32_t nonfinite = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(| : nonfinite) num_threads(threads)
  for (long slot = 0; slot < planes_here; ++slot) {
    const long k = z_begin + slot;
    float* plane = keep ? reinterpret_cast<float*>(thread_plane[std::size_t(omp_get_thread_num())].get())
                        : reinterpret_cast<float*>(planes + plane_complex * std::size_t(slot));
    std::uint32_t bad = 0;
    for (long y = 0; y < py; ++y) {
      // Padded row y holds volume row j (y = j - ny/2, wrapped), or zeros.
      const long j = y < ny - ny / 2 ? y + ny / 2 : y >= py - ny / 2 ? y - (py - ny / 2) : -1;
      float* line = plane + y * row;
      if (j < 0) {
        std::memset(line, 0, sizeof(float) * std::size_t(row));
        continue;
      }
      const double wyz = weight[1][j] * weight[2][k];
      const float* src = volume.data() + ox + vx * ((oy + j) + vy * (oz + k - first));
      for (long i = lo; i < nx; ++i) {
        const float v = src[i];
        bad |= std::uint32_t((std::bit_cast<std::uint32_t>(v) & kExponent) == kExponent);
        line[i - lo] = static_cast<float>(v * wx[i] * wyz);
      }
      std::memset(line + (nx - lo), 0, sizeof(float) * std::size_t(px - nx));
      for (long i = 0; i < lo; ++i) {
        const float v = src[i];
        bad |= std::uint32_t((std::bit_cast<std::uint32_t>(v) & kExponent) == kExponent);
        line[px - lo + i] = static_cast<float>(v * wx[i] * wyz);
      }
      std::memset(line + px, 0, sizeof(float) * std::size_t(row - px));
    }
    nonfinite |= bad;
    if (split) {
      // The rows between the two runs are zeros, and stay so through the x FFTs.
      if (plan_rows_low) fftwf_execute_dft_r2c(plan_rows_low.get(), plane, reinterpret_cast<fftwf_complex*>(plane));
      if (plan_rows_high) {
        float* high = plane + (py - rows_high) * row;
        fftwf_execute_dft_r2c(plan_rows_high.get(), high, reinterpret_cast<fftwf_complex*>(high));
      }
      auto* c = reinterpret_cast<fftwf_complex*>(plane);
      for (long cx : kept_cx) fftwf_execute_dft(plan_column.get(), c + cx, c + cx);
    } else if (split_rows) {
      const int tid = omp_get_thread_num();
      auto* yt = reinterpret_cast<fftwf_complex*>(thread_g[std::size_t(tid)].get());
      if (plan_cols_low) fftwf_execute_dft_r2c(plan_cols_low.get(), plane, yt);
      if (plan_cols_high) {
        const long x0 = px - nx / 2;
        fftwf_execute_dft_r2c(plan_cols_high.get(), plane + x0, yt + x0);
      }
      // The kept rows' x FFTs, written over the (consumed) real plane as rows of the r2c layout.
      std::complex<float>* line = thread_line[std::size_t(tid)].get();
      auto* whole = reinterpret_cast<std::complex<float>*>(plane);
      const auto* gc = reinterpret_cast<const std::complex<float>*>(yt);
      for (long cy : kept_cy) {
        const bool mirrored = cy >= hy;
        const std::complex<float>* src = gc + std::size_t(mirrored ? py - cy : cy) * std::size_t(px);
        if (mirrored)
          for (long x = 0; x < px; ++x) line[x] = std::conj(src[x]);
        else
          std::copy(src, src + px, line);
        fftwf_execute_dft(plan_line.get(), reinterpret_cast<fftwf_complex*>(line),
                          reinterpret_cast<fftwf_complex*>(line));
        std::copy(line, line + out.hx, whole + std::size_t(cy) * std::size_t(out.hx));
      }
    } else {
      fftwf_execute_dft_r2c(plan2d.get(), plane, reinterpret_cast<fftwf_complex*>(plane));
    }
    if (keep) {
      const auto* whole = reinterpret_cast<const std::complex<float>*>(plane);
      std::complex<float>* dst = planes + plane_complex * std::size_t(slot);
      for (std::size_t i = 0; i < plane_complex; ++i) dst[i] = whole[(*keep)[i]];
    }
  }
  const bool finite = nonfinite == 0;
  if (!finite) fail(ErrorKind::Data, volume.source + ": volume contains NaN or Inf values");
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace fwvr::detail
