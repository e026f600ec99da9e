#include "render/spectrum.hpp"

#include <omp.h>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <vector>

#include "device/cl_error.hpp"
#include "fwvr/error.hpp"
#include "render/fftw_util.hpp"

namespace fwvr::detail {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
constexpr double kPi = 3.14159265358979323846;

bool smooth_2357(std::size_t n) {
  for (std::size_t p : {2, 3, 5, 7})
    while (n % p == 0) n /= p;
  return n == 1;
}

// Per-axis facts about the centred placement. Voxel i sits at world (n + δ)·s with
// n = i - ⌊N/2⌋ the (wrapped) index in the padded array and δ = 1/2 for even N.
struct AxisLayout {
  long n_size, p_size;
  double delta;   // 0 or 1/2
  double sign;    // G(k + P) = sign · G(k): -1 for even N (half-integer positions)
  long to_array(long i) const { long n = i - n_size / 2; return n < 0 ? n + p_size : n; }
  double position(long i) const { return static_cast<double>(i - n_size / 2) + delta; }
};

AxisLayout axis_layout(std::size_t n, std::size_t p) {
  bool even = n % 2 == 0;
  return {static_cast<long>(n), static_cast<long>(p), even ? 0.5 : 0.0, even ? -1.0 : 1.0};
}

}  // namespace

std::size_t fast_size_multiple(std::size_t n, std::size_t multiple) {
  std::size_t m = (n + multiple - 1) / multiple * multiple;
  while (!smooth_2357(m)) m += multiple;
  return m;
}
std::size_t fast_even_size(std::size_t n) { return fast_size_multiple(std::max<std::size_t>(n, 2), 2); }

SpectrumGeometry plan_spectrum(const Volume& volume, const SpectrumOptions& options) {
  if (!(options.pad >= 0.0) || options.pad > 4.0)
    fail(ErrorKind::Usage, "--pad " + std::to_string(options.pad) + ": must be between 0 and 4");
  for (int a = 0; a < 3; ++a)
    if (volume.dims[a] < 2) fail(ErrorKind::Data, volume.source + ": dimension " + std::to_string(volume.dims[a]) + " along axis " + "xyz"[a] + " is too small (need >= 2)");
  SpectrumGeometry g;
  g.dims = volume.dims;
  g.spacing = volume.spacing;
  double oversampling = 1e9;
  for (int a = 0; a < 3; ++a) {
    auto target = static_cast<std::size_t>(std::ceil(static_cast<double>(volume.dims[a]) * (1.0 + options.pad) - 1e-9));
    g.padded[a] = fast_even_size(std::max(target, volume.dims[a]));
    oversampling = std::min(oversampling, static_cast<double>(g.padded[a]) / static_cast<double>(volume.dims[a]));
  }
  auto kernel = make_interp_kernel(options.interp, oversampling);
  g.es_beta = kernel.beta;
  g.halo = kernel.width / 2 + 1;
  g.stored = {g.padded[0] / 2 + 1 + 2 * g.halo, g.padded[1] + 1 + 2 * g.halo, g.padded[2] + 1 + 2 * g.halo};
  return g;
}

DeviceSpectrum build_device_spectrum(DeviceState& device, const Volume& volume, const SpectrumOptions& options) {
  auto t_start = Clock::now();
  DeviceSpectrum out;
  out.geometry = plan_spectrum(volume, options);
  const auto& g = out.geometry;
  double oversampling = 1e9;
  for (int a = 0; a < 3; ++a) oversampling = std::min(oversampling, double(g.padded[a]) / double(g.dims[a]));
  out.kernel = make_interp_kernel(options.interp, oversampling);

  std::array<AxisLayout, 3> axes;
  for (int a = 0; a < 3; ++a) axes[a] = axis_layout(g.dims[a], g.padded[a]);
  const long px = axes[0].p_size, py = axes[1].p_size, pz = axes[2].p_size;
  const long hx = px / 2 + 1;  // complex columns of the r2c output
  const long row = 2 * hx;     // floats per padded real row (in-place r2c)

  // 1. Separable pre-weights (deapodisation / prefilter) and zero-padded placement.
  auto t0 = Clock::now();
  std::array<std::vector<double>, 3> weight;
  for (int a = 0; a < 3; ++a) {
    weight[a].resize(g.dims[a]);
    for (long i = 0; i < axes[a].n_size; ++i)
      weight[a][i] = out.kernel.pre_weight(axes[a].position(i) / double(axes[a].p_size), options.deapodize, options.prefilter);
  }
  std::size_t real_count = static_cast<std::size_t>(row) * py * pz;
  auto data = fftw_alloc<float>(real_count);
  FftwPlan plan;
  {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    plan.reset(fftwf_plan_dft_r2c_3d(int(pz), int(py), int(px), data.get(), reinterpret_cast<fftwf_complex*>(data.get()), FFTW_ESTIMATE));
  }
  if (!plan) fail(ErrorKind::Other, "FFTW could not plan the 3-D FFT");
  const long nx = axes[0].n_size, ny = axes[1].n_size, nz = axes[2].n_size;
  bool finite = true;
#pragma omp parallel for schedule(static)
  for (long z = 0; z < pz; ++z) std::memset(data.get() + z * row * py, 0, sizeof(float) * row * py);
#pragma omp parallel for schedule(static) reduction(&& : finite)
  for (long k = 0; k < nz; ++k) {
    float* plane = data.get() + axes[2].to_array(k) * row * py;
    for (long j = 0; j < ny; ++j) {
      float* line = plane + axes[1].to_array(j) * row;
      double wyz = weight[1][j] * weight[2][k];
      const float* src = volume.voxels.data() + nx * (j + ny * k);
      for (long i = 0; i < nx; ++i) {
        float v = src[i];
        finite = finite && std::isfinite(v);
        line[axes[0].to_array(i)] = static_cast<float>(v * weight[0][i] * wyz);
      }
    }
  }
  if (!finite) fail(ErrorKind::Data, volume.source + ": volume contains NaN or Inf values");
  out.times.weight_pad_ms = ms_since(t0);

  // 2. 3-D real-to-complex FFT, in place.
  t0 = Clock::now();
  fftwf_execute(plan.get());
  out.times.fft3d_ms = ms_since(t0);

  // 3. Spectrum of the centred volume with halo, written straight into a host-visible
  //    device buffer (zero-copy on CPU devices).
  t0 = Clock::now();
  const auto* spec = reinterpret_cast<const std::complex<float>*>(data.get());
  std::array<std::vector<std::complex<double>>, 3> phase;  // e^{-2πi c δ / P} for canonical c + P/2
  for (int a = 0; a < 3; ++a) {
    long p = axes[a].p_size;
    phase[a].resize(p + 1);
    for (long c = -p / 2; c <= p / 2; ++c)
      phase[a][c + p / 2] = std::polar(1.0, -2.0 * kPi * double(c) * axes[a].delta / double(p));
  }
  // Canonical index c in [-P/2, P/2) of k, accumulating the (anti)periodic sign.
  auto canon = [&](long k, int a, double& sign) {
    long p = axes[a].p_size;
    long j = static_cast<long>(std::floor((double(k) + double(p / 2)) / double(p)));
    if (j % 2 != 0) sign *= axes[a].sign;
    return k - j * p;
  };
  // G at kx in [0, Px/2] (stored by the r2c FFT) and any ky, kz.
  auto g_nonneg = [&](long kx, long ky, long kz) {
    double sign = 1.0;
    long cy = canon(ky, 1, sign), cz = canon(kz, 2, sign);
    long iy = cy < 0 ? cy + py : cy, iz = cz < 0 ? cz + pz : cz;
    std::complex<double> a = spec[kx + hx * (iy + py * iz)];
    return sign * a * phase[0][kx + px / 2] * phase[1][cy + py / 2] * phase[2][cz + pz / 2];
  };
  auto g_any = [&](long kx, long ky, long kz) {
    double sign = 1.0;
    long cx = canon(kx, 0, sign);
    if (cx >= 0) return sign * g_nonneg(cx, ky, kz);
    return sign * std::conj(g_nonneg(-cx, -ky, -kz));  // real volume: G(-k) = conj G(k)
  };
  std::size_t stored_count = g.stored[0] * g.stored[1] * g.stored[2];
  out.buffer = create_buffer(device, CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, stored_count * sizeof(cl_float2), "spectrum");
  cl_int err = CL_SUCCESS;
  auto* mapped = static_cast<std::complex<float>*>(clEnqueueMapBuffer(device.queue.get(), out.buffer.get(), CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, stored_count * sizeof(cl_float2), 0, nullptr, nullptr, &err));
  cl::check(err, "clEnqueueMapBuffer(spectrum)");
  auto origin = out.origin();
  const long sx = long(g.stored[0]), sy = long(g.stored[1]), sz = long(g.stored[2]);
  // Rows are handled whole: the row's canonical (y, z), sign and phase are found once,
  // and the stored kx ∈ [0, Px/2] part is a straight multiply; only the few halo
  // columns (kx < 0 or > Px/2) take the general conjugate-symmetric path.
#pragma omp parallel for schedule(static)
  for (long z = 0; z < sz; ++z)
    for (long y = 0; y < sy; ++y) {
      const long ky = y - origin[1], kz = z - origin[2];
      std::complex<float>* dst = mapped + sx * (y + sy * z);
      for (long x = 0; x < origin[0]; ++x) dst[x] = std::complex<float>(g_any(x - origin[0], ky, kz));
      double sign = 1.0;
      long cy = canon(ky, 1, sign), cz = canon(kz, 2, sign);
      long iy = cy < 0 ? cy + py : cy, iz = cz < 0 ? cz + pz : cz;
      const std::complex<double> row_phase = sign * phase[1][cy + py / 2] * phase[2][cz + pz / 2];
      const std::complex<float>* src = spec + hx * (iy + py * iz);
      // Written out: std::complex's operator* checks for NaN/Inf (__muldc3) and is 5× slower.
      for (long kx = 0; kx <= px / 2; ++kx) {
        const std::complex<double> p = phase[0][kx + px / 2];
        const double pr = p.real() * row_phase.real() - p.imag() * row_phase.imag();
        const double pi = p.real() * row_phase.imag() + p.imag() * row_phase.real();
        const double ar = src[kx].real(), ai = src[kx].imag();
        dst[kx + origin[0]] = {static_cast<float>(ar * pr - ai * pi), static_cast<float>(ar * pi + ai * pr)};
      }
      for (long x = origin[0] + px / 2 + 1; x < sx; ++x) dst[x] = std::complex<float>(g_any(x - origin[0], ky, kz));
    }
  out.times.halo_ms = ms_since(t0);
  t0 = Clock::now();
  cl::Event unmap_done;
  cl::check(clEnqueueUnmapMemObject(device.queue.get(), out.buffer.get(), mapped, 0, nullptr, unmap_done.out()), "clEnqueueUnmapMemObject(spectrum)");
  cl_event unmap_event = unmap_done.get();
  cl::check(clWaitForEvents(1, &unmap_event), "clWaitForEvents(spectrum)");
  out.times.upload_ms = ms_since(t0);
  out.times.total_ms = ms_since(t_start);
  return out;
}

}  // namespace fwvr::detail
