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

#include "fwvr/error.hpp"
#include "pipeline/plane_fft.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

PlaneSpectra weight_pad_planes(const Volume& volume, const SpectrumGeometry& g, const KernelFunction& kernel,
                               const KernelOptions& options, const PlaneShare& share) {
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
  const long z_begin = share.z_begin, z_end = share.z_end;
  const long planes_here = z_end - z_begin;
  // A slab input holds only its planes: plane oz + k sits at oz + k - held.begin.
  const PlaneRange held = share.held;
  const long first = long(held.begin);
  if (volume.size() != volume.dims[0] * volume.dims[1] * held.count() || z_begin < 0 || z_end > nz)
    fail(ErrorKind::Other, "internal: preprocessing planes that the volume does not hold");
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
  const std::vector<std::int64_t>* keep = share.keep.empty() ? nullptr : &share.keep;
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
  const PlaneFft fft(px, py, nx, ny, keep, threads, &out.plan_ms);
  if (!keep && fftwf_alignment_of(reinterpret_cast<float*>(planes + plane_complex)) != fft.alignment())
    fail(ErrorKind::Other, "internal: preprocessing plane slots lose the FFT's alignment");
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
    float* plane =
        keep ? fft.scratch(omp_get_thread_num()) : reinterpret_cast<float*>(planes + plane_complex * std::size_t(slot));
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
    fft.run(plane, omp_get_thread_num());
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
