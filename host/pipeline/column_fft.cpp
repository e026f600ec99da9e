// Stage 2 of preprocessing: for every stored column (x, y), halo included, the canonical
// column of the plane spectra it comes from (periodicity, anti-periodicity, conjugate
// symmetry), its zero-padded z FFT and the centring phases, written over all stored z
// into the mapped device buffer. int16: a slab holds whole scale blocks, so each block is
// quantised once, by the one rule of pipeline/quantise.hpp. Every stored value comes
// straight from its own FFT column, so the halo is exact.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <mutex>

#include "fwvr/error.hpp"
#include "pipeline/fftw_wisdom.hpp"
#include "pipeline/quantise.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

namespace {
// Canonical index c in [-P/2, P/2) of k on axis a, accumulating the (anti)periodic sign.
long canon(const std::array<AxisLayout, 3>& axes, long k, int a, double& sign) {
  long p = axes[a].p_size;
  long j = static_cast<long>(std::floor((double(k) + double(p / 2)) / double(p)));
  if (j % 2 != 0) sign *= axes[a].sign;
  return k - j * p;
}
}  // namespace

void column_sources(const std::array<AxisLayout, 3>& axes, std::array<int, 3> origin, long sx, long y,
                    const std::array<std::vector<std::complex<double>>, 3>& phase, ColumnSource* out) {
  const long px = axes[0].p_size, py = axes[1].p_size;
  const long ky = y - origin[1];
  for (long x = 0; x < sx; ++x) {
    double sign = 1.0;
    long cx = canon(axes, x - origin[0], 0, sign);
    const bool conj = cx < 0;
    if (conj) cx = -cx;
    const long cy = canon(axes, conj ? -ky : ky, 1, sign);
    ColumnSource& c = out[x];
    c.cx = cx;
    c.cy = cy < 0 ? cy + py : cy;
    c.conj = conj;
    if (!phase[0].empty()) c.phase = sign * phase[0][std::size_t(cx + px / 2)] * phase[1][std::size_t(cy + py / 2)];
  }
}

double column_ffts(PlaneSpectra& in, const SpectrumGeometry& g, const BinFootprint& footprint, void* mapped,
                   std::vector<float>& scales, double& plan_ms) {
  const BinFootprint& fp = footprint;
  const bool int16 = g.precision == Precision::int16;
  // int16 quantises whole scale blocks: every column of whole rows over all z.
  if (int16 && (fp.limits_columns() || fp.box_size(0) != long(g.stored[0]) || fp.box_size(2) != long(g.stored[2])))
    fail(ErrorKind::Other, "internal: an int16 spectrum's footprint must hold whole rows");
  const std::array<int, 3> origin = stored_origin(g);
  constexpr double kPi = 3.14159265358979323846;
  constexpr long kPrefetchPlanes = 4;
  const auto t0 = std::chrono::steady_clock::now();
  const auto& axes = in.axes;
  const long pz = axes[2].p_size;
  const long hx = in.hx, nz = axes[2].n_size;
  const long sx = long(g.stored[0]), sz = long(g.stored[2]);
  const int threads = omp_get_max_threads();
  const int slab_rows = g.precision == Precision::int16 ? int(g.quant_block[1]) : 1;
  std::vector<FftwBuffer<std::complex<float>>> column_work, slab_work;
  for (int t = 0; t < threads; ++t) column_work.push_back(fftw_alloc<std::complex<float>>(std::size_t(sx) * pz));
  FftwPlan plan_z, plan_one;
  {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    fftwf_plan_with_nthreads(1);  // executed by many threads at once, each on its own columns
    int n = int(pz);
    auto* c = reinterpret_cast<fftwf_complex*>(column_work[0].get());
    // The sx columns of a row side by side (z-major, column x at stride sx): FFTW then runs
    // its SIMD across the columns, and the gather before and the phase loop after both walk
    // x contiguously, so they vectorise too.
    const std::string key = "dft1d-" + std::to_string(pz) + "-many" + std::to_string(sx) + "-interleaved-inplace-t1";
    plan_z.reset(plan_with_wisdom(
        key, 0,
        [&](unsigned flags) {
          return fftwf_plan_many_dft(1, &n, int(sx), c, nullptr, int(sx), 1, c, nullptr, int(sx), 1, FFTW_FORWARD,
                                     flags);
        },
        &plan_ms));
    // A footprint of some columns (known views): a row of few columns read transforms those
    // alone, one column at a time in the same z-major rows (any x, so unaligned).
    if (fp.limits_columns()) {
      const std::string one = "dft1d-" + std::to_string(pz) + "-stride" + std::to_string(sx) + "-unaligned-t1";
      plan_one.reset(plan_with_wisdom(
          one, FFTW_UNALIGNED,
          [&](unsigned flags) {
            return fftwf_plan_many_dft(1, &n, 1, c, nullptr, int(sx), 1, c, nullptr, int(sx), 1, FFTW_FORWARD, flags);
          },
          &plan_ms));
    }
    fftw_use_threads();
  }
  if (!plan_z || (fp.limits_columns() && !plan_one))
    fail(ErrorKind::Other, "FFTW could not plan the preprocessing column FFT");
  std::array<std::vector<std::complex<double>>, 3> phase;  // e^{-2πi c δ / P} for canonical c + P/2
  for (int a = 0; a < 3; ++a) {
    long p = axes[a].p_size;
    phase[a].resize(p + 1);
    for (long c = -p / 2; c <= p / 2; ++c)
      phase[a][c + p / 2] = std::polar(1.0, -2.0 * kPi * double(c) * axes[a].delta / double(p));
  }
  // Per stored z, for kz = z - origin and for -kz: the z-FFT index and sign·phase.
  std::vector<long> iz_tab[2];
  std::vector<std::complex<double>> pz_tab[2];
  for (int r = 0; r < 2; ++r) {
    iz_tab[r].resize(std::size_t(sz));
    pz_tab[r].resize(std::size_t(sz));
    for (long z = 0; z < sz; ++z) {
      long kz = r == 0 ? z - origin[2] : -(z - origin[2]);
      double sign = 1.0;
      long cz = canon(axes, kz, 2, sign);
      iz_tab[r][std::size_t(z)] = cz < 0 ? cz + pz : cz;
      pz_tab[r][std::size_t(z)] = sign * phase[2][cz + pz / 2];
    }
  }
  std::vector<long> to_z(static_cast<std::size_t>(nz));
  for (long k = 0; k < nz; ++k) to_z[std::size_t(k)] = axes[2].to_array(k);

  auto* out_f32 = static_cast<std::complex<float>*>(mapped);
  auto* out_i16 = static_cast<std::int16_t*>(mapped);
  const long qx = long(g.quant_block[0]), qz = long(g.quant_block[2]);
  // The rows written: the box's (a partition's slab starts at a multiple of the block's rows).
  const long row0 = fp.box_begin[1], row_end = fp.box_end[1], held = row_end - row0;
  const long bx_n = long(g.scale_blocks[0]), bz_n = long(g.scale_blocks[2]);
  const long by_n = int16 ? (held + long(g.quant_block[1]) - 1) / long(g.quant_block[1]) : 0;
  if (int16 && row0 % long(g.quant_block[1]) != 0)
    fail(ErrorKind::Other, "internal: a spectrum slab starts inside an int16 scale block");
  scales.assign(int16 ? std::size_t(bx_n * by_n * bz_n) : 1, 0.0f);
  if (int16)
    for (int t = 0; t < threads; ++t)
      slab_work.push_back(fftw_alloc<std::complex<float>>(std::size_t(sx) * slab_rows * sz));
  const long slabs = (held + slab_rows - 1) / slab_rows;
  // The float32 output's layout: the footprint's box.
  const long box_x0 = fp.box_begin[0], box_nx = fp.box_size(0);
  const long box_y0 = fp.box_begin[1], box_ny = fp.box_size(1);
  const long box_z0 = fp.box_begin[2];
  const bool compact = !in.index.empty();

#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num();
    std::complex<float>* cols = column_work[std::size_t(tid)].get();
    std::complex<float>* slab = int16 ? slab_work[std::size_t(tid)].get() : nullptr;
    std::vector<ColumnSource> source(static_cast<std::size_t>(sx));
    std::vector<std::int64_t> col_off(static_cast<std::size_t>(sx));  // the value's offset in a plane
    std::vector<double> phase_re(static_cast<std::size_t>(sx)), phase_im(static_cast<std::size_t>(sx));
    struct ConjRun {
      long begin, end;
      bool conj;
      bool read;  // false: columns outside the footprint, not written
    };
    std::vector<ConjRun> runs;  // the row's x in runs of one conjugation
    std::vector<long> read_x;   // the row's columns in the footprint
    std::vector<double> block_max(int16 ? std::size_t(bx_n * bz_n) : 0);
#pragma omp for schedule(dynamic, 1)
    for (long s = 0; s < slabs; ++s) {
      const long y0 = row0 + s * slab_rows, y1 = std::min(row_end, y0 + slab_rows);
      for (long y = y0; y < y1; ++y) {
        // The stored z written: the hull of the row's z in the footprint.
        const auto [z_begin, z_end] = fp.row_z_range(y);
        if (z_end <= z_begin) continue;  // no column of the row is in the footprint
        column_sources(axes, origin, sx, y, phase, source.data());
        runs.clear();
        read_x.clear();
        for (long x = 0; x < sx; ++x) {
          const ColumnSource& c = source[std::size_t(x)];
          const bool read = fp.read(x, y);
          std::int64_t off = std::int64_t(c.cy) * hx + c.cx;
          if (compact) {
            const auto it = std::lower_bound(in.index.begin(), in.index.end(), off);
            if (it != in.index.end() && *it == off)
              off = it - in.index.begin();
            else if (read)
              fail(ErrorKind::Other, "internal: a column read lacks its plane values");
            else
              off = 0;  // gathered and transformed with the row, never written
          }
          col_off[std::size_t(x)] = off;
          if (read) read_x.push_back(x);
          phase_re[std::size_t(x)] = c.phase.real(), phase_im[std::size_t(x)] = c.phase.imag();
          if (runs.empty() || runs.back().conj != c.conj || runs.back().read != read)
            runs.push_back({x, x + 1, c.conj, read});
          else
            runs.back().end = x + 1;
        }
        // A row of few columns read (a view whose plane holds the z axis) zeroes, gathers and
        // transforms only those; the others hold what an earlier row left, and are not written.
        const bool few_read = fp.limits_columns() && read_x.size() * 4 <= std::size_t(sx);
        if (few_read) {
          for (long z = 0; z < pz; ++z)
            for (long x : read_x) cols[std::size_t(z) * std::size_t(sx) + std::size_t(x)] = 0.0f;
        } else {
          std::memset(static_cast<void*>(cols), 0, sizeof(std::complex<float>) * std::size_t(sx) * pz);
        }
        for (long k = 0; k < nz; ++k) {
          const std::complex<float>* plane = in.planes.get() + in.plane_complex * std::size_t(k);
          const long zk = to_z[std::size_t(k)];
          // The gather reads short runs from planes ~0.4 MB apart, which the hardware
          // prefetcher does not anticipate: ask for the runs of a few planes ahead (one
          // request per cache line of 8 values).
          if (k + kPrefetchPlanes < nz) {
            const std::complex<float>* ahead = plane + in.plane_complex * std::size_t(kPrefetchPlanes);
            for (long x = 0; x < sx; x += 8) __builtin_prefetch(ahead + col_off[std::size_t(x)]);
          }
          std::complex<float>* row_z = cols + std::size_t(zk) * std::size_t(sx);
          if (few_read) {
            for (long x : read_x) row_z[x] = plane[col_off[std::size_t(x)]];
          } else {
            for (long x = 0; x < sx; ++x) row_z[x] = plane[col_off[std::size_t(x)]];
          }
        }
        if (few_read) {
          auto* c = reinterpret_cast<fftwf_complex*>(cols);
          for (long x : read_x) fftwf_execute_dft(plan_one.get(), c + x, c + x);
        } else {
          fftwf_execute_dft(plan_z.get(), reinterpret_cast<fftwf_complex*>(cols),
                            reinterpret_cast<fftwf_complex*>(cols));
        }
        for (long z = z_begin; z < z_end; ++z) {
          std::complex<float>* dst =
              int16 ? slab + std::size_t(sx) * (std::size_t(y - y0) + std::size_t(slab_rows) * std::size_t(z))
                    : out_f32 + std::size_t(box_nx) *
                                    (std::size_t(y - box_y0) + std::size_t(box_ny) * std::size_t(z - box_z0));
          // Column x's value at stored z is FFT bin iz_tab[r][z] (r: the conjugated columns
          // read the bin of -kz), times its phase and sign; written out in double as before.
          const float* a0 = reinterpret_cast<const float*>(cols + std::size_t(iz_tab[0][std::size_t(z)]) * sx);
          const float* a1 = reinterpret_cast<const float*>(cols + std::size_t(iz_tab[1][std::size_t(z)]) * sx);
          const std::complex<double> q0 = pz_tab[0][std::size_t(z)], q1 = pz_tab[1][std::size_t(z)];
          float* out = reinterpret_cast<float*>(dst);
          const double *pre = phase_re.data(), *pim = phase_im.data();
          for (const ConjRun& run : runs) {
            if (!run.read) continue;
            // One source row, phase and sign per run, so the loop is branch-free and vectorises.
            const float* a = run.conj ? a1 : a0;
            const double qr = run.conj ? q1.real() : q0.real(), qi = run.conj ? q1.imag() : q0.imag();
            const double sign = run.conj ? -1.0 : 1.0;  // exact: the conjugate's imaginary part
            for (long x = run.begin; x < run.end; ++x) {
              // Written out: std::complex's operator* checks for NaN/Inf (__muldc3) and is 5× slower.
              const double fr = pre[x] * qr - pim[x] * qi, fi = pre[x] * qi + pim[x] * qr;
              const double ar = a[2 * x], ai = a[2 * x + 1];
              out[2 * (x - box_x0)] = static_cast<float>(ar * fr - ai * fi);
              out[2 * (x - box_x0) + 1] = static_cast<float>(sign * (ar * fi + ai * fr));
            }
          }
        }
      }
      if (!int16) continue;
      // Quantise the slab's blocks: scale = max(|re|, |im|) / 32767 per block.
      const long slab_held = y1 - y0, by = (y0 - row0) / long(g.quant_block[1]);
      std::fill(block_max.begin(), block_max.end(), 0.0);
      for (long z = 0; z < sz; ++z)
        for (long yy = 0; yy < slab_held; ++yy) {
          const std::complex<float>* src =
              slab + std::size_t(sx) * (std::size_t(yy) + std::size_t(slab_rows) * std::size_t(z));
          double* bm = block_max.data() + (z / qz) * bx_n;
          for (long x = 0; x < sx; ++x) {
            double m = std::max(std::fabs(double(src[x].real())), std::fabs(double(src[x].imag())));
            double& b = bm[x / qx];
            if (m > b) b = m;
          }
        }
      for (long bz = 0; bz < bz_n; ++bz)
        for (long bx = 0; bx < bx_n; ++bx) {
          double m = block_max[std::size_t(bz * bx_n + bx)];
          scales[std::size_t(bx + bx_n * (by + by_n * bz))] = int16_scale(m);
        }
      for (long z = 0; z < sz; ++z)
        for (long yy = 0; yy < slab_held; ++yy) {
          const std::complex<float>* src =
              slab + std::size_t(sx) * (std::size_t(yy) + std::size_t(slab_rows) * std::size_t(z));
          std::int16_t* dst =
              out_i16 + 2 * std::size_t(sx) * (std::size_t(y0 - row0 + yy) + std::size_t(held) * std::size_t(z));
          const double* bm = block_max.data() + (z / qz) * bx_n;
          for (long x = 0; x < sx; ++x) {
            const double inv = int16_inverse(int16_scale(bm[x / qx]));
            dst[2 * x] = int16_round(src[x].real(), inv);
            dst[2 * x + 1] = int16_round(src[x].imag(), inv);
          }
        }
    }
  }
  in.planes.reset();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace fwvr::detail
