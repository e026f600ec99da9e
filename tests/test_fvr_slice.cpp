// Slice extraction against a brute-force double-precision DTFT of small volumes.
//
// Tolerances. With deapodisation, interpolating the padded DFT samples of G with a kernel
// φ reproduces G exactly except for the aliased terms of the Poisson sum
//   Σ_k G[k] φ(kc-k) = Σ_n a_n e^{-2πi kc x_n/P} Σ_l φ̂(x_n/P + l) / φ̂(x_n/P),
// so per axis the relative leak is at most ε = max_n Σ_{l≠0} |φ̂(x_n/P + l)| / φ̂(x_n/P),
// and in 3-D |error| ≤ ((1+εx)(1+εy)(1+εz) − 1)·Σ|V|. We add a float-rounding budget of
// 4e-6·Σ|V| (float spectrum, float FFT of a ≤ 32³ array, ≤ 512 float taps). ε is computed
// here from the kernel's own transform, so the bound follows from the math, not from
// today's output.
#include <catch2/catch.hpp>

#include <CL/cl.h>

#include <complex>
#include <random>
#include <vector>

#include "cl/cl_error.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"
#include "test_support.hpp"

using namespace fwvr;
using namespace fwvr::detail;
using cd = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

namespace {

Volume random_volume(std::array<std::size_t, 3> dims, std::array<double, 3> spacing, unsigned seed) {
  Volume v;
  v.dims = dims;
  v.spacing = spacing;
  v.source = "random";
  v.voxels.resize(v.count());
  std::mt19937 rng(seed);
  for (auto& x : v.voxels) x = static_cast<float>(rng() % 2001) / 1000.0f - 0.5f;  // mostly positive, some negative
  return v;
}

double sum_abs(const Volume& v) {
  double s = 0;
  for (float x : v.voxels) s += std::fabs(x);
  return s;
}

// G(ω) = Σ V e^{-2πi ω·p}, ω in cycles per world unit, p the DESIGN.md voxel positions.
cd dtft(const Volume& v, const std::array<double, 3>& w) {
  std::vector<cd> ex(v.dims[0]), ey(v.dims[1]), ez(v.dims[2]);
  for (std::size_t i = 0; i < v.dims[0]; ++i) ex[i] = std::polar(1.0, -2 * kPi * w[0] * v.world(0, double(i)));
  for (std::size_t j = 0; j < v.dims[1]; ++j) ey[j] = std::polar(1.0, -2 * kPi * w[1] * v.world(1, double(j)));
  for (std::size_t k = 0; k < v.dims[2]; ++k) ez[k] = std::polar(1.0, -2 * kPi * w[2] * v.world(2, double(k)));
  cd total = 0;
  for (std::size_t k = 0; k < v.dims[2]; ++k)
    for (std::size_t j = 0; j < v.dims[1]; ++j) {
      cd line = 0;
      for (std::size_t i = 0; i < v.dims[0]; ++i) line += double(v.at(i, j, k)) * ex[i];
      total += line * ey[j] * ez[k];
    }
  return total;
}

// The slice bin (m, n) as the kernel defines it, evaluated exactly.
cd reference_bin(const Volume& vol, const SpectrumGeometry& g, const View& view, const SliceGrid& grid, int m, int n) {
  const int M = grid.size;
  const double dw = grid.step();
  const double scale = dw * dw * g.spacing[0] * g.spacing[1] * g.spacing[2];
  const double cw = (grid.image.width - 1) / 2.0, ch = (grid.image.height - 1) / 2.0;
  Vec3 u = view.u(), v = view.v();
  int ns = n < M / 2 ? n : n - M;
  cd total = 0;
  for (int vm = 0; vm < (m == M / 2 ? 2 : 1); ++vm)
    for (int vn = 0; vn < (n == M / 2 ? 2 : 1); ++vn) {
      int mm = vm ? -m : m, nn = vn ? -ns : ns;
      std::array<double, 3> w;
      double band = 1;
      for (int a = 0; a < 3; ++a) {
        w[a] = dw * (mm * u[a] + nn * v[a]);
        double d = std::fabs(w[a] * g.padded[a] * g.spacing[a]) - double(g.padded[a] / 2);
        band *= d > 1e-4 ? 0.0 : (d > -1e-4 ? 0.5 : 1.0);
      }
      if (band == 0) continue;
      total += band * dtft(vol, w) * std::polar(scale, -2 * kPi * (mm * cw + nn * ch) / M);
    }
  return total;
}

// `lines`: allow the line path of a plane that holds the z axis (false: extract_slice only);
// `used_lines` (optional) receives whether the view took it.
std::vector<std::complex<float>> device_slice(const DeviceSpectrum& spec, const View& view, const SliceGrid& grid,
                                              bool lines = true, bool* used_lines = nullptr) {
  auto& state = fwvr::detail::state_of(test::device());
  std::size_t count = std::size_t(grid.size / 2 + 1) * grid.size;
  auto out = create_buffer(state, CL_MEM_READ_WRITE, count * sizeof(cl_float2), "test slice");
  SliceExtractor extractor(state, spec);
  extractor.allow_lines(lines);
  extractor.extract(view, grid, out.get());
  if (used_lines) *used_lines = extractor.last_used_lines();
  std::vector<std::complex<float>> host(count);
  cl::check(clEnqueueReadBuffer(state.queue.get(), out.get(), CL_TRUE, 0, count * sizeof(cl_float2), host.data(), 0,
                                nullptr, nullptr),
            "read");
  return host;
}

double alias_leak(const KernelFunction& k, std::size_t n, std::size_t p) {
  double worst = 0;
  double delta = n % 2 == 0 ? 0.5 : 0.0;
  for (long i = 0; i < long(n); ++i) {
    double x = (double(i - long(n) / 2) + delta) / double(p);
    double leak = 0;
    for (int l = -60; l <= 60; ++l)
      if (l != 0) leak += std::fabs(k.transform(x + l));
    worst = std::max(worst, leak / std::fabs(k.transform(x)));
  }
  return worst;
}

}  // namespace

TEST_CASE("slice values equal a brute-force DTFT within the kernel's aliasing bound", "[fvr][slice]") {
  // Odd and even sizes and anisotropic spacing exercise the (anti)periodic halo and the
  // half-sample centring; the oblique view crosses every axis's band edge.
  Volume vol = random_volume({12, 11, 10}, {1.0, 1.3, 0.8}, 7);
  const double l1 = sum_abs(vol);
  View view = View::degrees(63.0, 27.0);
  for (SpectrumKernel interp : {SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
                                SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    for (double pad : {0.2, 1.0}) {
      SpectrumOptions options;
      options.kernel = interp;
      options.pad = pad;
      DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
      const auto& g = spec.geometry;
      SliceGrid grid{40, ImageGeometry{30, 26, 0.6}};
      auto got = device_slice(spec, view, grid);
      double ex = alias_leak(spec.kernel, g.dims[0], g.padded[0]);
      double ey = alias_leak(spec.kernel, g.dims[1], g.padded[1]);
      double ez = alias_leak(spec.kernel, g.dims[2], g.padded[2]);
      const double scale = grid.step() * grid.step() * g.spacing[0] * g.spacing[1] * g.spacing[2];
      const double bound = (((1 + ex) * (1 + ey) * (1 + ez) - 1) + 4e-6) * l1 * scale;
      double worst = 0;  // error over the bound's per-point value; Nyquist bins sum 2 or 4 points
      for (int n = 0; n < grid.size; n += 3)
        for (int m = 0; m <= grid.size / 2; ++m) {
          cd ref = reference_bin(vol, g, view, grid, m, n);
          double points = (m == grid.size / 2 ? 2 : 1) * (n == grid.size / 2 ? 2 : 1);
          worst = std::max(worst, std::abs(cd(got[std::size_t(n) * (grid.size / 2 + 1) + m]) - ref) / points);
        }
      INFO(spectrum_kernel_name(interp) << " pad " << pad << ": worst |error| " << worst / (l1 * scale)
                                        << "·Σ|V|, bound " << bound / (l1 * scale));
      CHECK(worst <= bound);
    }
  }
}

TEST_CASE(
    "a plane holding the z or y axis takes the line path: the DTFT within the aliasing bound, the general "
    "path's values",
    "[fvr][slice]") {
  // θ = 90° (a CT orbit about z): columns move in x, y only and rows along z only; SI and IS:
  // columns along x, rows along y; φ = 0 or 180° (transposed): columns along y, rows in x-z. The
  // stencil separates (slice_line_sums, slice_line_weights, slice_from_lines), with lines along
  // z or y, per column or per row. Odd and even sizes, anisotropic
  // spacing, a grid finer than the voxels (band edges, the Nyquist row and column, folded
  // columns at negative kx), every kernel width. The two paths sum the same products in
  // another order, so they differ by float rounding only: each is within ~1e-7 of exact
  // (the planner's rounding_error at this size), hence ≤ 1e-6 relative L2 between them.
  Volume vol = random_volume({12, 11, 10}, {1.0, 1.3, 0.8}, 5);
  const double l1 = sum_abs(vol);
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    SpectrumOptions options;
    options.kernel = interp;
    options.pad = 0.3;
    DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
    const auto& g = spec.geometry;
    SliceGrid grid{40, ImageGeometry{30, 26, 0.6}};
    const double scale = grid.step() * grid.step() * g.spacing[0] * g.spacing[1] * g.spacing[2];
    for (const auto& [theta, phi] : std::vector<std::pair<double, double>>{{90, 0},
                                                                           {90, 37},
                                                                           {90, 90},
                                                                           {90, 151},
                                                                           {90, 270},
                                                                           {180, 270},
                                                                           {0, 90},
                                                                           {180, 90},
                                                                           {0, 0},
                                                                           {30, 0},
                                                                           {120, 180}}) {
      const View view = View::degrees(theta, phi);
      bool lines = false, general_lines = true;
      auto got = device_slice(spec, view, grid, true, &lines);
      auto general = device_slice(spec, view, grid, false, &general_lines);
      REQUIRE(lines);
      REQUIRE_FALSE(general_lines);
      double diff = 0, norm = 0;
      for (std::size_t i = 0; i < got.size(); ++i) {
        diff += std::norm(cd(got[i]) - cd(general[i]));
        norm += std::norm(cd(general[i]));
      }
      INFO(spectrum_kernel_name(interp) << " theta " << theta << " phi " << phi << ": rel L2 to the general path "
                                        << std::sqrt(diff / norm));
      CHECK(std::sqrt(diff / norm) <= 1e-6);
      if (interp == SpectrumKernel::nearest) continue;  // its aliasing bound is the general test's concern
      double ex = alias_leak(spec.kernel, g.dims[0], g.padded[0]);
      double ey = alias_leak(spec.kernel, g.dims[1], g.padded[1]);
      double ez = alias_leak(spec.kernel, g.dims[2], g.padded[2]);
      const double bound = (((1 + ex) * (1 + ey) * (1 + ez) - 1) + 4e-6) * l1 * scale;
      double worst = 0;
      for (int n = 0; n < grid.size; n += 3)
        for (int m = 0; m <= grid.size / 2; ++m) {
          cd ref = reference_bin(vol, g, view, grid, m, n);
          double points = (m == grid.size / 2 ? 2 : 1) * (n == grid.size / 2 ? 2 : 1);
          worst = std::max(worst, std::abs(cd(got[std::size_t(n) * (grid.size / 2 + 1) + m]) - ref) / points);
        }
      CHECK(worst <= bound);
    }
  }
  // A plane that holds no axis exactly, or whose columns move along x while its rows move in
  // y-z (θ = 30, φ = 90: lines along x are not built), stays on the general path.
  SpectrumOptions options;
  DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
  for (const View& view : {View::degrees(89.9, 10.0), View::degrees(30, 90), View::degrees(45, 45)}) {
    bool lines = true;
    device_slice(spec, view, SliceGrid{40, ImageGeometry{30, 26, 0.6}}, true, &lines);
    CHECK_FALSE(lines);
  }
}

TEST_CASE("interpolating kernels reproduce the DFT samples exactly on grid points", "[fvr][slice]") {
  // θ = 0, φ = 0 puts u on y and v on x; with M·Δ = Px·sx = Py·sy every slice point is an
  // integer bin, where nearest, trilinear, Keys and the prefiltered B-spline are exact
  // (no deapodisation: the spectrum is then the plain DFT). Only float rounding remains.
  Volume vol = random_volume({12, 16, 9}, {4.0 / 3.0, 1.0, 1.1}, 3);
  const double l1 = sum_abs(vol);
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3}) {
    SpectrumOptions options;
    options.kernel = interp;
    options.pad = 0.0;
    options.deapodize = false;
    options.prefilter = true;
    DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
    const auto& g = spec.geometry;
    REQUIRE(g.padded[0] * g.spacing[0] == Approx(g.padded[1] * g.spacing[1]));
    int M = int(g.padded[1]);
    SliceGrid grid{M, ImageGeometry{M, M, g.padded[1] * g.spacing[1] / M}};
    auto got = device_slice(spec, View::degrees(0, 0), grid);
    const double scale = grid.step() * grid.step() * g.spacing[0] * g.spacing[1] * g.spacing[2];
    double worst = 0;
    for (int n = 0; n < M; ++n)
      for (int m = 0; m <= M / 2; ++m)
        worst = std::max(worst, std::abs(cd(got[std::size_t(n) * (M / 2 + 1) + m]) -
                                         reference_bin(vol, g, View::degrees(0, 0), grid, m, n)));
    INFO(spectrum_kernel_name(interp) << ": worst |error| " << worst / (l1 * scale) << "·Σ|V|");
    CHECK(worst <= 4e-6 * l1 * scale);
  }
}

TEST_CASE("the C++ reference loop computes the same slice as the OpenCL kernel", "[fvr][slice]") {
  Volume vol = random_volume({16, 14, 12}, {1.0, 1.1, 1.5}, 11);
  // Every row width of the kernel's vector loads: 1, 2, 4, 6 (8 + 4 lanes) and 8 taps.
  for (SpectrumKernel interp : {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::bspline3,
                                SpectrumKernel::es6, SpectrumKernel::es8}) {
    SpectrumOptions options;
    options.kernel = interp;
    DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
    View view = View::degrees(71, 212);
    SliceGrid grid{slice_grid_size(spec.geometry, ImageGeometry{30, 30, 1.0}), ImageGeometry{30, 30, 1.0}};
    auto got = device_slice(spec, view, grid);
    auto& state = fwvr::detail::state_of(test::device());
    std::size_t bytes = spec.geometry.device_bytes();
    cl_int err = CL_SUCCESS;
    void* mapped = clEnqueueMapBuffer(state.queue.get(), spec.buffer.get(), CL_TRUE, CL_MAP_READ, 0, bytes, 0, nullptr,
                                      nullptr, &err);
    REQUIRE(err == CL_SUCCESS);
    std::vector<std::complex<float>> host(got.size());
    extract_slice_host(static_cast<const std::complex<float>*>(mapped), spec.geometry, spec.kernel,
                       make_slice_tables(spec.geometry, view, grid), grid.size, host.data());
    clEnqueueUnmapMemObject(state.queue.get(), spec.buffer.get(), mapped, 0, nullptr, nullptr);
    clFinish(state.queue.get());
    double worst = 0, peak = 0;
    for (std::size_t i = 0; i < host.size(); ++i) {
      worst = std::max(worst, double(std::abs(host[i] - got[i])));
      peak = std::max(peak, double(std::abs(got[i])));
    }
    // Same float operations in the same order (the strips and the one-point Nyquist path
    // alike); compilers may contract to FMA differently.
    CHECK(worst <= 1e-5 * peak);
  }
}
