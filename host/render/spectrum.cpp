#include "render/spectrum.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

#include "device/cl_error.hpp"
#include "fwvr/error.hpp"
#include "render/fftw_util.hpp"
#include "render/slice_extractor.hpp"
#include "validation/host_memory.hpp"
#include "validation/numeric_limits.hpp"

namespace fwvr {

Precision parse_precision(const std::string& name) {
  if (name == "float32" || name == "float") return Precision::float32;
  if (name == "int16") return Precision::int16;
  fail(ErrorKind::Usage, "--precision '" + name + "': expected float32 or int16");
}
std::string precision_name(Precision p) { return p == Precision::int16 ? "int16" : "float32"; }

}  // namespace fwvr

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

// Byte counts in double, so absurd dimensions cannot overflow; saturated on the way out.
std::size_t to_bytes(double b) {
  return b >= 1.8e19 ? std::size_t(-1) : static_cast<std::size_t>(b);
}
std::string mib(std::size_t b) {
  std::ostringstream s;
  double m = double(b) / (1024.0 * 1024.0);
  if (m >= 10240) s << std::fixed << std::setprecision(1) << m / 1024.0 << " GiB";
  else s << static_cast<long long>(std::ceil(m)) << " MiB";
  return s.str();
}

}  // namespace

std::size_t fast_size_multiple(std::size_t n, std::size_t multiple) {
  std::size_t m = (n + multiple - 1) / multiple * multiple;
  while (!smooth_2357(m)) m += multiple;
  return m;
}
std::size_t fast_even_size(std::size_t n) { return fast_size_multiple(std::max<std::size_t>(n, 2), 2); }

void content_box(const Volume& volume, float threshold, std::array<std::size_t, 3>& offset, std::array<std::size_t, 3>& box) {
  const long nx = long(volume.dims[0]), ny = long(volume.dims[1]), nz = long(volume.dims[2]);
  long lo[3] = {nx, ny, nz}, hi[3] = {-1, -1, -1};
#pragma omp parallel
  {
    long tlo[3] = {nx, ny, nz}, thi[3] = {-1, -1, -1};
#pragma omp for schedule(static)
    for (long k = 0; k < nz; ++k)
      for (long j = 0; j < ny; ++j) {
        const float* line = volume.voxels.data() + nx * (j + ny * k);
        long first = -1, last = -1;
        for (long i = 0; i < nx; ++i)
          if (std::fabs(line[i]) > threshold) { first = i; break; }
        if (first < 0) continue;
        for (long i = nx - 1; i >= first; --i)
          if (std::fabs(line[i]) > threshold) { last = i; break; }
        tlo[0] = std::min(tlo[0], first); thi[0] = std::max(thi[0], last);
        tlo[1] = std::min(tlo[1], j); thi[1] = std::max(thi[1], j);
        tlo[2] = std::min(tlo[2], k); thi[2] = std::max(thi[2], k);
      }
#pragma omp critical
    for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], tlo[a]); hi[a] = std::max(hi[a], thi[a]); }
  }
  for (int a = 0; a < 3; ++a) {
    long n = long(volume.dims[a]);
    if (hi[a] < 0) { lo[a] = 0; hi[a] = n - 1; }  // nothing above the threshold: keep it all
    if (hi[a] - lo[a] + 1 < 2) {                  // the plan needs ≥ 2 samples per axis
      if (lo[a] + 1 < n) hi[a] = lo[a] + 1;
      else lo[a] = hi[a] - 1;
    }
    offset[a] = std::size_t(lo[a]);
    box[a] = std::size_t(hi[a] - lo[a] + 1);
  }
}

SpectrumGeometry plan_spectrum_box(const Volume& volume, std::array<std::size_t, 3> box_offset,
                                   std::array<std::size_t, 3> box, const SpectrumOptions& options) {
  if (!(options.pad >= 0.0) || options.pad > 4.0)
    fail(ErrorKind::Usage, "--pad " + std::to_string(options.pad) + ": must be between 0 and 4");
  for (int a = 0; a < 3; ++a)
    if (volume.dims[a] < 2) fail(ErrorKind::Data, volume.source + ": dimension " + std::to_string(volume.dims[a]) + " along axis " + "xyz"[a] + " is too small (need >= 2)");
  validation::check_spacing(volume.spacing, volume.source + ": Volume::spacing", ErrorKind::Data);
  SpectrumGeometry g;
  g.dims = volume.dims;
  g.spacing = volume.spacing;
  g.box = box;
  g.box_offset = box_offset;
  for (int a = 0; a < 3; ++a)
    g.box_centre[a] = (double(box_offset[a]) + (double(box[a]) - 1.0) / 2.0 - (double(volume.dims[a]) - 1.0) / 2.0) * volume.spacing[a];
  for (int a = 0; a < 3; ++a) {
    auto target = static_cast<std::size_t>(std::ceil(static_cast<double>(box[a]) * (1.0 + options.pad) - 1e-9));
    g.padded[a] = fast_even_size(std::max(target, box[a]));
  }
  if (options.cubic_padding) {
    std::size_t p = std::max({g.padded[0], g.padded[1], g.padded[2]});
    g.padded = {p, p, p};
  }
  double oversampling = 1e9;
  for (int a = 0; a < 3; ++a) oversampling = std::min(oversampling, static_cast<double>(g.padded[a]) / static_cast<double>(box[a]));
  auto kernel = make_interp_kernel(options.interp, oversampling);
  g.es_beta = kernel.beta;
  g.halo = kernel.width / 2 + 1;
  g.stored = {g.padded[0] / 2 + 1 + 2 * g.halo, g.padded[1] + 1 + 2 * g.halo, g.padded[2] + 1 + 2 * g.halo};
  g.precision = options.precision;
  if (g.precision == Precision::int16) {
    for (int a = 0; a < 3; ++a) {
      int q = options.quant_block[a];
      if (q < 0) fail(ErrorKind::Usage, "quantisation block " + std::to_string(q) + ": must be >= 0");
      g.quant_block[a] = q == 0 ? g.stored[a] : std::min<std::size_t>(std::size_t(q), g.stored[a]);
      g.scale_blocks[a] = (g.stored[a] + g.quant_block[a] - 1) / g.quant_block[a];
    }
  }
  return g;
}

SpectrumGeometry plan_spectrum(const Volume& volume, const SpectrumOptions& options) {
  std::array<std::size_t, 3> offset{0, 0, 0}, box = volume.dims;
  if (options.crop) {
    if (volume.voxels.size() != volume.count())
      fail(ErrorKind::Data, volume.source + ": " + std::to_string(volume.voxels.size()) + " voxels for dims of " + std::to_string(volume.count()));
    content_box(volume, options.crop_threshold, offset, box);
  }
  return plan_spectrum_box(volume, offset, box, options);
}

MemoryPlan plan_memory(const SpectrumGeometry& g, std::size_t volume_voxels, const ImageGeometry& image, const DeviceInfo& device) {
  MemoryPlan p;
  const double px = double(g.padded[0]), py = double(g.padded[1]), pz = double(g.padded[2]);
  const double hx = std::floor(px / 2) + 1;
  const double bins = double(g.stored[0]) * double(g.stored[1]) * double(g.stored[2]);
  const double threads = omp_get_max_threads();
  auto blocks8 = [&](int a) { return std::ceil(double(g.stored[a]) / 8.0); };
  double scales_i16 = g.precision == Precision::int16 ? double(g.scale_bytes()) : 4.0 * blocks8(0) * blocks8(1) * blocks8(2);
  p.voxels = volume_voxels;
  p.volume_host = to_bytes(4.0 * double(volume_voxels));
  p.planes_host = to_bytes(8.0 * double(g.box[2]) * py * hx);
  // Per thread: one padded real plane, and a slab of z columns (quant_block[1] rows × all x).
  double slab_rows = g.precision == Precision::int16 ? double(g.quant_block[1]) : 1.0;
  p.work_host = to_bytes(threads * (8.0 * hx * py + 8.0 * double(g.stored[0]) * pz + slab_rows * 8.0 * double(g.stored[0]) * double(g.stored[2])));
  p.spectrum_float32 = to_bytes(8.0 * bins);
  p.spectrum_int16 = to_bytes(4.0 * bins + scales_i16);
  p.spectrum_device = g.precision == Precision::int16 ? p.spectrum_int16 : p.spectrum_float32;
  // A grid beyond the slice-grid limit is sized in double, so the plan can still name it.
  const double need = std::ceil(validation::diagonal(g.dims, g.spacing) / image.pixel - 1e-9);
  const bool too_fine = !(need <= validation::kMaxSliceGrid);
  double m = too_fine ? need : slice_grid_size(g, image, 4);
  p.slice_size = too_fine ? std::numeric_limits<int>::max() : int(m);
  p.slice_device = to_bytes(8.0 * (std::floor(m / 2) + 1) * m);
  p.ifft_host = to_bytes(8.0 * (std::floor(m / 2) + 1) * m + 4.0 * m * m);
  p.image_host = to_bytes(4.0 * double(image.width) * double(image.height));
  p.unified = device.is_cpu;
  double tables = 6.0 * 16.0 * (m + 1);
  double dev_total = double(p.spectrum_device) + double(p.slice_device) + tables;
  p.device_total = to_bytes(dev_total);
  p.host_peak = to_bytes(double(p.volume_host) + double(p.planes_host) + double(p.work_host) + (p.unified ? double(p.spectrum_device) : 0.0));
  p.host_render = to_bytes(double(p.volume_host) + double(p.ifft_host) + double(p.image_host) + (p.unified ? dev_total : 0.0));

  p.device_global = device.global_memory;
  p.device_max_allocation = device.max_allocation;
  p.host_ram = validation::available_host_memory().available;  // available now, not total RAM
  if (const char* env = std::getenv("FWVR_MEMORY_LIMIT_MB"); env && *env) {
    char* end = nullptr;
    double mb = std::strtod(env, &end);
    if (end != env && mb >= 0) {
      std::size_t cap = to_bytes(mb * 1024.0 * 1024.0);
      p.device_global = std::min(p.device_global, cap);
      p.device_max_allocation = std::min(p.device_max_allocation, cap);
      p.host_ram = std::min(p.host_ram, cap);
      p.limited_by_env = true;
    }
  }
  const std::string limit_note = p.limited_by_env ? " (FWVR_MEMORY_LIMIT_MB)" : "";
  std::ostringstream what;
  what << g.stored[0] << "x" << g.stored[1] << "x" << g.stored[2] << " bins, " << precision_name(g.precision) << ", padded "
       << g.padded[0] << "x" << g.padded[1] << "x" << g.padded[2];
  if (p.spectrum_device > p.device_max_allocation) {
    p.problem_kind = ErrorKind::Device;
    p.problem = "the spectrum needs " + mib(p.spectrum_device) + " in one buffer (" + what.str() + "), more than the device's max allocation of " +
                mib(p.device_max_allocation) + limit_note;
  } else if (p.device_total > p.device_global) {
    p.problem_kind = ErrorKind::Device;
    p.problem = "the device needs " + mib(p.device_total) + " (spectrum " + mib(p.spectrum_device) + ", slice " + mib(p.slice_device) +
                "), more than its global memory of " + mib(p.device_global) + limit_note;
  } else if (p.host_peak > p.host_ram || p.host_render > p.host_ram) {
    p.problem_kind = ErrorKind::Data;
    p.problem = "preprocessing needs " + mib(std::max(p.host_peak, p.host_render)) + " of host memory (volume " + mib(p.volume_host) +
                ", plane spectra " + mib(p.planes_host) + ", work " + mib(p.work_host) +
                (p.unified ? ", spectrum " + mib(p.spectrum_device) : std::string()) + "), more than the host's " + mib(p.host_ram) + limit_note;
  }
  return p;
}

void require_fits(const MemoryPlan& plan) {
  if (!plan.problem.empty()) fail(plan.problem_kind, "memory plan: " + plan.problem);
}

}  // namespace fwvr::detail

namespace fwvr {

namespace {
ImageGeometry default_image(const SpectrumGeometry& g) {
  double pixel = std::min({g.spacing[0], g.spacing[1], g.spacing[2]});
  double diag2 = 0;
  for (int a = 0; a < 3; ++a) diag2 += std::pow(double(g.dims[a]) * g.spacing[a], 2);
  double side = std::ceil(std::sqrt(diag2) / pixel - 1e-9);
  int s = side > 16384 ? 16384 : int(side);
  return {s, s, pixel};
}
}  // namespace

MemoryPlan plan_memory(const Volume& volume, const SpectrumOptions& options, const ImageGeometry& image, const DeviceInfo& device) {
  SpectrumGeometry g = detail::plan_spectrum(volume, options);
  ImageGeometry img = image.width > 0 ? image : default_image(g);
  MemoryPlan p = detail::plan_memory(g, volume.count(), img, device);
  if (p.problem.empty()) return p;
  // Name the first cheaper setting that would fit.
  struct Alt { const char* flags; SpectrumOptions o; };
  std::vector<Alt> alts;
  SpectrumOptions a = options;
  if (options.precision != Precision::int16) { a.precision = Precision::int16; alts.push_back({"--precision int16", a}); }
  a.precision = Precision::int16;
  if (options.pad > 0) { SpectrumOptions b = a; b.pad = 0; alts.push_back({"--precision int16 --pad 0", b}); }
  for (const auto& alt : alts) {
    SpectrumGeometry ga = detail::plan_spectrum_box(volume, g.box_offset, g.box, alt.o);
    MemoryPlan pa = detail::plan_memory(ga, volume.count(), img, device);
    if (pa.problem.empty()) {
      p.problem += "; " + std::string(alt.flags) + " would fit (spectrum " + detail::mib(pa.spectrum_device) + ", host peak " + detail::mib(pa.host_peak) + ")";
      return p;
    }
  }
  p.problem += std::string("; no --precision/--pad setting fits") + (options.crop ? "" : " (try --crop auto or a smaller volume)");
  return p;
}

}  // namespace fwvr

namespace fwvr::detail {

std::string DeviceSpectrum::build_options() const {
  std::string o = kernel.build_options();
  if (geometry.precision == Precision::int16)
    o += " -DPRECISION_INT16=1 -DQBX=" + std::to_string(geometry.quant_block[0]) + " -DQBY=" + std::to_string(geometry.quant_block[1]) +
         " -DQBZ=" + std::to_string(geometry.quant_block[2]);
  return o;
}

// Memory-lean assembly (peak: volume + the box's 2-D plane spectra + the stored spectrum):
//  1. per z-plane of the box: weight, zero-pad, 2-D real-to-complex FFT (x, y) → planes A;
//  2. per slab of stored rows y: for every stored column (x, y) — halo included — the
//     canonical column of A it comes from (periodicity, anti-periodicity, conjugate
//     symmetry), its zero-padded z FFT, the centring phases, written over all stored z;
//     int16: the slab holds whole scale blocks, so each block is quantised once.
// Every stored value comes straight from its own FFT column, so the halo is exact and
// no full padded 3-D array is ever held.
DeviceSpectrum build_device_spectrum(DeviceState& device, const Volume& volume, const SpectrumOptions& options) {
  auto t_start = Clock::now();
  DeviceSpectrum out;
  out.geometry = plan_spectrum(volume, options);
  const auto& g = out.geometry;
  out.plan = plan_memory(g, volume.count(), default_image(g), device.info);
  if (!out.plan.problem.empty()) {
    // Re-plan through the public entry point to name an option that fits.
    out.plan = fwvr::plan_memory(volume, options, default_image(g), device.info);
    require_fits(out.plan);
  }
  if (volume.voxels.size() != volume.count())
    fail(ErrorKind::Data, volume.source + ": " + std::to_string(volume.voxels.size()) + " voxels for dims of " + std::to_string(volume.count()));
  validation::check_volume_values(volume);
  double oversampling = 1e9;
  for (int a = 0; a < 3; ++a) oversampling = std::min(oversampling, double(g.padded[a]) / double(g.box[a]));
  out.kernel = make_interp_kernel(options.interp, oversampling);

  std::array<AxisLayout, 3> axes;
  for (int a = 0; a < 3; ++a) axes[a] = axis_layout(g.box[a], g.padded[a]);
  const long px = axes[0].p_size, py = axes[1].p_size, pz = axes[2].p_size;
  const long hx = px / 2 + 1;  // complex columns of the r2c output
  const long row = 2 * hx;     // floats per padded real row (in-place r2c)
  const long nx = axes[0].n_size, ny = axes[1].n_size, nz = axes[2].n_size;
  const long vx = long(g.dims[0]), vy = long(g.dims[1]);
  const long ox = long(g.box_offset[0]), oy = long(g.box_offset[1]), oz = long(g.box_offset[2]);

  // 1. Weighted, zero-padded planes and their 2-D FFTs.
  auto t0 = Clock::now();
  std::array<std::vector<double>, 3> weight;
  for (int a = 0; a < 3; ++a) {
    weight[a].resize(g.box[a]);
    for (long i = 0; i < axes[a].n_size; ++i)
      weight[a][i] = out.kernel.pre_weight(axes[a].position(i) / double(axes[a].p_size), options.deapodize, options.prefilter);
  }
  const int threads = omp_get_max_threads();
  const std::size_t plane_complex = std::size_t(hx) * std::size_t(py);
  auto planes = fftw_alloc<std::complex<float>>(plane_complex * std::size_t(nz));
  std::vector<FftwBuffer<float>> plane_work;
  for (int t = 0; t < threads; ++t) plane_work.push_back(fftw_alloc<float>(std::size_t(row) * py));
  const long sx = long(g.stored[0]), sy = long(g.stored[1]), sz = long(g.stored[2]);
  FftwPlan plan2d, plan_z;
  const int slab_rows = g.precision == Precision::int16 ? int(g.quant_block[1]) : 1;
  std::vector<FftwBuffer<std::complex<float>>> column_work, slab_work;
  for (int t = 0; t < threads; ++t) column_work.push_back(fftw_alloc<std::complex<float>>(std::size_t(sx) * pz));
  {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    fftwf_plan_with_nthreads(1);  // executed by many threads at once, each on its own arrays
    float* w = plane_work[0].get();
    plan2d.reset(fftwf_plan_dft_r2c_2d(int(py), int(px), w, reinterpret_cast<fftwf_complex*>(w), FFTW_ESTIMATE));
    int n = int(pz);
    auto* c = reinterpret_cast<fftwf_complex*>(column_work[0].get());
    plan_z.reset(fftwf_plan_many_dft(1, &n, int(sx), c, nullptr, 1, int(pz), c, nullptr, 1, int(pz), FFTW_FORWARD, FFTW_ESTIMATE));
    fftw_use_threads();
  }
  if (!plan2d || !plan_z) fail(ErrorKind::Other, "FFTW could not plan the preprocessing FFTs");
  bool finite = true;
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
    std::memcpy(static_cast<void*>(planes.get() + plane_complex * std::size_t(k)), plane, plane_complex * sizeof(std::complex<float>));
  }
  if (!finite) fail(ErrorKind::Data, volume.source + ": volume contains NaN or Inf values");
  plane_work.clear();
  out.times.weight_pad_ms = ms_since(t0);

  // 2. z FFTs of every stored column, phases, halo, storage.
  t0 = Clock::now();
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
  auto origin = out.origin();
  // Per stored z, for kz = z - origin and for -kz: the z-FFT index and sign·phase.
  std::vector<long> iz_tab[2];
  std::vector<std::complex<double>> pz_tab[2];
  for (int r = 0; r < 2; ++r) {
    iz_tab[r].resize(std::size_t(sz));
    pz_tab[r].resize(std::size_t(sz));
    for (long z = 0; z < sz; ++z) {
      long kz = r == 0 ? z - origin[2] : -(z - origin[2]);
      double sign = 1.0;
      long cz = canon(kz, 2, sign);
      iz_tab[r][std::size_t(z)] = cz < 0 ? cz + pz : cz;
      pz_tab[r][std::size_t(z)] = sign * phase[2][cz + pz / 2];
    }
  }
  std::vector<long> to_z(static_cast<std::size_t>(nz));
  for (long k = 0; k < nz; ++k) to_z[std::size_t(k)] = axes[2].to_array(k);

  const std::size_t stored_count = g.bins();
  const std::size_t stored_bytes = g.spectrum_bytes();
  out.buffer = create_buffer(device, CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, stored_bytes, "spectrum");
  cl_int err = CL_SUCCESS;
  void* mapped = clEnqueueMapBuffer(device.queue.get(), out.buffer.get(), CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, stored_bytes, 0, nullptr, nullptr, &err);
  cl::check(err, "clEnqueueMapBuffer(spectrum)");
  auto* out_f32 = static_cast<std::complex<float>*>(mapped);
  auto* out_i16 = static_cast<std::int16_t*>(mapped);
  const bool int16 = g.precision == Precision::int16;
  const long qx = long(g.quant_block[0]), qz = long(g.quant_block[2]);
  const long bx_n = long(g.scale_blocks[0]), by_n = long(g.scale_blocks[1]), bz_n = long(g.scale_blocks[2]);
  std::vector<float> scales(int16 ? g.scale_blocks[0] * g.scale_blocks[1] * g.scale_blocks[2] : 1, 0.0f);
  if (int16)
    for (int t = 0; t < threads; ++t) slab_work.push_back(fftw_alloc<std::complex<float>>(std::size_t(sx) * slab_rows * sz));
  const long slabs = (sy + slab_rows - 1) / slab_rows;
  (void)stored_count;

#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num();
    std::complex<float>* cols = column_work[std::size_t(tid)].get();
    std::complex<float>* slab = int16 ? slab_work[std::size_t(tid)].get() : nullptr;
    std::vector<long> col_x(static_cast<std::size_t>(sx)), col_y(static_cast<std::size_t>(sx));
    std::vector<int> col_conj(static_cast<std::size_t>(sx));
    std::vector<std::complex<double>> col_phase(static_cast<std::size_t>(sx));
    std::vector<double> block_max(int16 ? std::size_t(bx_n * bz_n) : 0);
#pragma omp for schedule(dynamic, 1)
    for (long s = 0; s < slabs; ++s) {
      const long y0 = s * slab_rows, y1 = std::min(sy, y0 + slab_rows);
      for (long y = y0; y < y1; ++y) {
        const long ky = y - origin[1];
        for (long x = 0; x < sx; ++x) {
          double sign = 1.0;
          long cx = canon(x - origin[0], 0, sign);
          bool conj = cx < 0;
          if (conj) cx = -cx;
          long cy = canon(conj ? -ky : ky, 1, sign);
          col_x[std::size_t(x)] = cx;
          col_y[std::size_t(x)] = cy < 0 ? cy + py : cy;
          col_conj[std::size_t(x)] = conj;
          col_phase[std::size_t(x)] = sign * phase[0][cx + px / 2] * phase[1][cy + py / 2];
        }
        std::memset(static_cast<void*>(cols), 0, sizeof(std::complex<float>) * std::size_t(sx) * pz);
        for (long k = 0; k < nz; ++k) {
          const std::complex<float>* plane = planes.get() + plane_complex * std::size_t(k);
          const long zk = to_z[std::size_t(k)];
          for (long x = 0; x < sx; ++x) cols[std::size_t(x) * pz + zk] = plane[col_y[std::size_t(x)] * hx + col_x[std::size_t(x)]];
        }
        fftwf_execute_dft(plan_z.get(), reinterpret_cast<fftwf_complex*>(cols), reinterpret_cast<fftwf_complex*>(cols));
        for (long z = 0; z < sz; ++z) {
          std::complex<float>* dst = int16 ? slab + std::size_t(sx) * (std::size_t(y - y0) + std::size_t(slab_rows) * std::size_t(z))
                                           : out_f32 + std::size_t(sx) * (std::size_t(y) + std::size_t(sy) * std::size_t(z));
          for (long x = 0; x < sx; ++x) {
            const int r = col_conj[std::size_t(x)];
            const std::complex<double> a = cols[std::size_t(x) * pz + iz_tab[r][std::size_t(z)]];
            const std::complex<double> p = col_phase[std::size_t(x)];
            const std::complex<double> q = pz_tab[r][std::size_t(z)];
            // Written out: std::complex's operator* checks for NaN/Inf (__muldc3) and is 5× slower.
            const double fr = p.real() * q.real() - p.imag() * q.imag(), fi = p.real() * q.imag() + p.imag() * q.real();
            const double vr = a.real() * fr - a.imag() * fi, vi = a.real() * fi + a.imag() * fr;
            dst[x] = {static_cast<float>(vr), static_cast<float>(r ? -vi : vi)};
          }
        }
      }
      if (!int16) continue;
      // Quantise the slab's blocks: scale = max(|re|, |im|) / 32767 per block.
      const long rows = y1 - y0, by = y0 / long(g.quant_block[1]);
      std::fill(block_max.begin(), block_max.end(), 0.0);
      for (long z = 0; z < sz; ++z)
        for (long yy = 0; yy < rows; ++yy) {
          const std::complex<float>* src = slab + std::size_t(sx) * (std::size_t(yy) + std::size_t(slab_rows) * std::size_t(z));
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
          scales[std::size_t(bx + bx_n * (by + by_n * bz))] = static_cast<float>(m / 32767.0);
        }
      for (long z = 0; z < sz; ++z)
        for (long yy = 0; yy < rows; ++yy) {
          const std::complex<float>* src = slab + std::size_t(sx) * (std::size_t(yy) + std::size_t(slab_rows) * std::size_t(z));
          std::int16_t* dst = out_i16 + 2 * std::size_t(sx) * (std::size_t(y0 + yy) + std::size_t(sy) * std::size_t(z));
          const double* bm = block_max.data() + (z / qz) * bx_n;
          for (long x = 0; x < sx; ++x) {
            double m = bm[x / qx];
            // Dequantised as q · float(m / 32767); quantise with the same float scale.
            float sc = static_cast<float>(m / 32767.0);
            double inv = sc > 0 ? 1.0 / double(sc) : 0.0;
            double qr = std::nearbyint(double(src[x].real()) * inv), qi = std::nearbyint(double(src[x].imag()) * inv);
            dst[2 * x] = static_cast<std::int16_t>(std::clamp(qr, -32767.0, 32767.0));
            dst[2 * x + 1] = static_cast<std::int16_t>(std::clamp(qi, -32767.0, 32767.0));
          }
        }
    }
  }
  planes.reset();
  column_work.clear();
  slab_work.clear();
  out.times.fft3d_ms = ms_since(t0);
  t0 = Clock::now();
  cl::Event unmap_done;
  cl::check(clEnqueueUnmapMemObject(device.queue.get(), out.buffer.get(), mapped, 0, nullptr, unmap_done.out()), "clEnqueueUnmapMemObject(spectrum)");
  cl_event unmap_event = unmap_done.get();
  cl::check(clWaitForEvents(1, &unmap_event), "clWaitForEvents(spectrum)");
  out.scales = create_buffer(device, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, scales.size() * sizeof(float), "spectrum scales", scales.data());
  out.times.upload_ms = ms_since(t0);
  out.times.total_ms = ms_since(t_start);
  return out;
}

}  // namespace fwvr::detail
