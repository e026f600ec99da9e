// Slice extraction against brute-force double-precision references on small volumes.
//
// What the kernel computes. The spectrum holds the padded DFT of the pre-weighted voxels,
//   S[k] = Σ_p w(p) V(p) e^{-2πi Σ_a k_a p_a / P_a},  w(p) = Π_a 1/φ̂(p_a / P_a)
// (p_a the centred index position, P_a the padded size, φ̂ the kernel's continuous
// transform: deapodisation), and a slice point at fractional bins κ takes the separable
// sum of S over the kernel's taps k: Σ_k Π_a φ(κ_a − k_a) S[k]. Both sums are linear, so the
// point's exact value is a sum over the voxels,
//   Σ_p w(p) V(p) Π_a A_a(p_a),  A_a(p_a) = Σ_{k_a ∈ taps(κ_a)} φ(κ_a − k_a) e^{-2πi k_a p_a / P_a},
// evaluated here in double with the tap functions and their transforms written out from
// the literature (sinc powers for the box, hat and cubic B-spline; Keys 1981, a = −1/2;
// the exponential of semicircle of Barnett et al., its transform by Simpson's rule after
// t = (w/2)·sin θ), none of it from host/pipeline. Every kernel is held to that value.
//
// Tolerance. Only float32 rounding separates the device from the exact value. With
// u = 2^-24 and B = Σ_p |w V| · Π_a Σ_k |φ(κ_a − k_a)| (the sums' size: no partial sum of
// either stage exceeds it), the rounding is at most c·u·B, where c counts the roundings a
// term goes through: the weighted voxel cast to float (1), the float FFT's log2(Px·Py·Pz)
// radix stages at ≤ 2u each, three nested float tap sums of w terms (3w), the tap weights
// and fractions in float (κ carries ≤ 3u bins: 3u·Σ|φ'| ≤ 3u·L per axis, L = 4 bounds the
// kernels' Σ|φ'|), the phase tables (2): c = 1 + 4·log2(Px·Py·Pz) + 3w + 9L + 2, where a
// radix-2 stage of a complex FFT rounds each term by ≤ 4u (twiddle, product, sum): c ≈ 100
// here, c·u ≈ 6e-6. A weight off by 1e-3 moves a value by ~1e-3 of it, and B is within ~40×
// of a typical value on these volumes, so such a weight fails by ~5×.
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

// The slice bin (m, n) as the kernel defines it: the spectrum `at` the plane's point(s)
// (both signs on the slice grid's Nyquist row and column), band-weighted per axis (1 inside
// the padded DFT's band, 1/2 on its edge, 0 beyond), times the centring phase and scale.
// `at` receives the point in spectrum bins per axis (κ_a = ω_a·P_a·s_a) and ω.
template <typename At>
cd slice_bin(const SpectrumGeometry& g, const View& view, const SliceGrid& grid, int m, int n, At&& at) {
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
      std::array<double, 3> w, kappa;
      double band = 1;
      for (int a = 0; a < 3; ++a) {
        w[a] = dw * (mm * u[a] + nn * v[a]);
        kappa[a] = w[a] * double(g.padded[a]) * g.spacing[a];
        double d = std::fabs(kappa[a]) - double(g.padded[a] / 2);
        band *= d > 1e-4 ? 0.0 : (d > -1e-4 ? 0.5 : 1.0);
      }
      if (band == 0) continue;
      total += band * at(kappa, w) * std::polar(scale, -2 * kPi * (mm * cw + nn * ch) / M);
    }
  return total;
}

// The slice bin (m, n) of the exact band-limited spectrum (the volume's DTFT).
cd reference_bin(const Volume& vol, const SpectrumGeometry& g, const View& view, const SliceGrid& grid, int m, int n) {
  return slice_bin(g, view, grid, m, n,
                   [&](const std::array<double, 3>&, const std::array<double, 3>& w) { return dtft(vol, w); });
}

// The interpolation kernels' tap functions φ(t) and transforms φ̂(ξ) = ∫ φ(t) e^{-2πi t ξ} dt,
// written out independently of host/pipeline/kernel_function.cpp.
double sinc(double x) { return x == 0 ? 1.0 : std::sin(kPi * x) / (kPi * x); }

struct TapFunction {
  SpectrumKernel kernel;
  int width = 1;
  double beta = 0, norm = 1;  // exponential of semicircle: e^{β(√(1−(2t/w)²) − 1)}, scaled to unit DC gain

  explicit TapFunction(SpectrumKernel k) : kernel(k), width(spectrum_kernel_width(k)) {
    if (is_es()) {
      beta = 2.3 * width;  // DESIGN.md / SpectrumOptions::es_beta's default
      norm = 1.0 / es_transform(0.0);
    }
  }
  bool is_es() const {
    return kernel == SpectrumKernel::es4 || kernel == SpectrumKernel::es6 || kernel == SpectrumKernel::es8;
  }
  double operator()(double t) const {
    const double a = std::fabs(t);
    switch (kernel) {
      case SpectrumKernel::nearest:
        return 1.0;  // the one tap is the nearest bin
      case SpectrumKernel::trilinear:
        return a < 1 ? 1 - a : 0;
      case SpectrumKernel::keys:  // Keys (1981), a = −1/2
        if (a < 1) return 1.5 * a * a * a - 2.5 * a * a + 1;
        if (a < 2) return -0.5 * a * a * a + 2.5 * a * a - 4 * a + 2;
        return 0;
      case SpectrumKernel::bspline3:  // the cubic B-spline: four boxes convolved
        if (a < 1) return 2.0 / 3.0 - a * a + a * a * a / 2;
        if (a < 2) return (2 - a) * (2 - a) * (2 - a) / 6;
        return 0;
      default: {
        const double z = 2 * a / width;
        return z < 1 ? norm * std::exp(beta * (std::sqrt(1 - z * z) - 1)) : 0.0;
      }
    }
  }
  // ∫ e^{β(√(1−z²)−1)} cos(2π t ξ) dt over |t| < w/2, with t = (w/2)·sin θ (smooth in θ):
  // composite Simpson, 4096 intervals (error ~1e-10 of the value).
  double es_transform(double xi) const {
    const int n = 4096;
    const double h = kPi / n, half = width / 2.0;
    double sum = 0;
    for (int i = 0; i <= n; ++i) {
      const double th = -kPi / 2 + i * h;
      const double f =
          std::exp(beta * (std::cos(th) - 1)) * std::cos(2 * kPi * half * std::sin(th) * xi) * half * std::cos(th);
      sum += f * (i == 0 || i == n ? 1 : (i % 2 ? 4 : 2));
    }
    return sum * h / 3;
  }
  // Keys' kernel: composite Simpson on [0, 2], breakpoints on nodes (error ~1e-12).
  double keys_transform(double xi) const {
    const int n = 1024;
    const double h = 2.0 / n;
    double sum = 0;
    for (int i = 0; i <= n; ++i) {
      const double t = i * h;
      sum += (*this)(t)*std::cos(2 * kPi * t * xi) * (i == 0 || i == n ? 1 : (i % 2 ? 4 : 2));
    }
    return 2 * sum * h / 3;
  }
  double transform(double xi) const {
    switch (kernel) {
      case SpectrumKernel::nearest:
        return sinc(xi);
      case SpectrumKernel::trilinear:
        return std::pow(sinc(xi), 2);
      case SpectrumKernel::keys:
        return keys_transform(xi);
      case SpectrumKernel::bspline3:
        return std::pow(sinc(xi), 4);
      default:
        return norm * es_transform(xi);
    }
  }
  // The taps of a point at κ bins: the nearest bin (ties up), or the w bins around it.
  int first_tap(double kappa) const {
    return width == 1 ? int(std::floor(kappa + 0.5)) : int(std::floor(kappa)) - width / 2 + 1;
  }
  // Distance of κ from the nearest point where the tap set changes (a half-integer for the
  // box, an integer else). There the box jumps, and so does the exponential of semicircle
  // (by e^{-β} at its edge); the hat, Keys and the B-spline are continuous across it.
  double to_tap_change(double kappa) const {
    const double x = width == 1 ? kappa + 0.5 : kappa;
    return std::fabs(x - std::round(x));
  }
  bool continuous() const { return !(width == 1 || is_es()); }
};

// The pre-weighted voxels w(p)·V(p) of a spectrum built with `options` (deapodised, or the
// B-spline prefilter, or 1), and their positions p_a / P_a.
struct WeightedGrid {
  std::array<std::size_t, 3> dims;
  std::array<std::vector<double>, 3> xi;  // p_a / P_a per index
  std::vector<double> values;             // w·V, x fastest
  double l1 = 0;                          // Σ |w V|
};

WeightedGrid weighted_grid(const Volume& vol, const SpectrumGeometry& g, const TapFunction& phi,
                           const SpectrumOptions& options) {
  WeightedGrid out;
  out.dims = vol.dims;
  std::array<std::vector<double>, 3> weight;
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < vol.dims[a]; ++i) {
      const double xi = vol.world(a, double(i)) / vol.spacing[a] / double(g.padded[a]);
      out.xi[a].push_back(xi);
      double w = 1;
      if (options.deapodize)
        w = 1 / phi.transform(xi);
      else if (options.prefilter && phi.kernel == SpectrumKernel::bspline3)
        w = 1 / (2.0 / 3.0 + std::cos(2 * kPi * xi) / 3.0);  // 1 / Σ_k β3(k) e^{-2πi k ξ}: the prefilter
      weight[a].push_back(w);
    }
  }
  out.values.resize(vol.count());
  for (std::size_t k = 0; k < vol.dims[2]; ++k)
    for (std::size_t j = 0; j < vol.dims[1]; ++j)
      for (std::size_t i = 0; i < vol.dims[0]; ++i) {
        const double x = double(vol.at(i, j, k)) * weight[0][i] * weight[1][j] * weight[2][k];
        out.values[i + vol.dims[0] * (j + vol.dims[1] * k)] = x;
        out.l1 += std::fabs(x);
      }
  return out;
}

// One slice point's exact value Σ_p w V Π_a A_a(p_a) and its rounding scale B (see the top).
struct PointValue {
  cd value;
  double size = 0;
};

PointValue kernel_weighted_point(const WeightedGrid& grid, const TapFunction& phi, const std::array<double, 3>& kappa) {
  std::array<std::vector<cd>, 3> A;
  double taps_l1 = 1;
  for (int a = 0; a < 3; ++a) {
    A[a].assign(grid.dims[a], cd(0));
    const int first = phi.first_tap(kappa[a]);
    double l1 = 0;
    for (int t = 0; t < phi.width; ++t) {
      const int k = first + t;
      const double weight = phi(kappa[a] - k);
      l1 += std::fabs(weight);
      for (std::size_t i = 0; i < grid.dims[a]; ++i) A[a][i] += weight * std::polar(1.0, -2 * kPi * k * grid.xi[a][i]);
    }
    taps_l1 *= l1;
  }
  cd total = 0;
  const std::size_t nx = grid.dims[0], ny = grid.dims[1];
  for (std::size_t k = 0; k < grid.dims[2]; ++k) {
    cd plane = 0;
    for (std::size_t j = 0; j < ny; ++j) {
      const double* row = grid.values.data() + nx * (j + ny * k);
      double re = 0, im = 0;
      for (std::size_t i = 0; i < nx; ++i) re += row[i] * A[0][i].real(), im += row[i] * A[0][i].imag();
      plane += cd(re, im) * A[1][j];
    }
    total += plane * A[2][k];
  }
  return {total, grid.l1 * taps_l1};
}

// The slice bin (m, n) as the kernel computes it (the spectrum of the pre-weighted grid,
// interpolated by φ), exactly; `size` receives B over the bin's points, `ambiguous` whether
// a point sits within the tables' float rounding of a jump of φ's taps or of the band edge
// (there the kernel may fairly take either side).
cd kernel_bin(const WeightedGrid& wg, const TapFunction& phi, const SpectrumGeometry& g, const View& view,
              const SliceGrid& grid, int m, int n, double& size, bool& ambiguous) {
  size = 0;
  ambiguous = false;
  const double dw = grid.step();
  const double scale = dw * dw * g.spacing[0] * g.spacing[1] * g.spacing[2];
  return slice_bin(g, view, grid, m, n, [&](std::array<double, 3> kappa, const std::array<double, 3>&) {
    for (int a = 0; a < 3; ++a) {
      // Within 1e-9 of a whole bin is the view's own rounding (cos 90° = 6e-17, 3·cos 60°
      // = 1.4999999999999998): make_slice_tables zeroes the unit vectors' tiny components
      // and carries a fraction that rounds to 1.0f into the next bin, so the bin it is.
      if (std::fabs(kappa[a] - std::round(kappa[a])) < 1e-9) kappa[a] = std::round(kappa[a]);
      const double to_band = std::fabs(std::fabs(kappa[a]) - double(g.padded[a] / 2));
      if (std::fabs(to_band - 1e-4) < 1e-6) ambiguous = true;
      const double d = phi.to_tap_change(kappa[a]);
      if (!phi.continuous() && d > 0 && d < 1e-5) ambiguous = true;
    }
    PointValue p = kernel_weighted_point(wg, phi, kappa);
    size += scale * p.size;
    return p.value;
  });
}

// c of the rounding bound c·u·B (see the top).
double rounding_count(const SpectrumGeometry& g, int width) {
  const double stages = std::log2(double(g.padded[0]) * double(g.padded[1]) * double(g.padded[2]));
  return 1 + 4 * stages + 3 * width + 9 * 4 + 2;
}
constexpr double kFloatUnit = 1.0 / 16777216.0;  // u = 2^-24

struct SliceCheck {
  double worst = 0;  // max |device − exact| / (c·u·B): ≤ 1 passes
  int points = 0, ambiguous = 0;
};

// The device's slice against kernel_bin on every bin of the half-plane grid.
SliceCheck check_against_kernel_sum(const std::vector<std::complex<float>>& got, const Volume& vol,
                                    const DeviceSpectrum& spec, const SpectrumOptions& options, const View& view,
                                    const SliceGrid& grid) {
  const TapFunction phi(options.kernel);
  REQUIRE(spec.kernel.width == phi.width);
  if (phi.is_es()) REQUIRE(spec.kernel.beta == Approx(phi.beta).epsilon(1e-12));
  const WeightedGrid wg = weighted_grid(vol, spec.geometry, phi, options);
  const double c = rounding_count(spec.geometry, phi.width);
  SliceCheck out;
  for (int n = 0; n < grid.size; ++n)
    for (int m = 0; m <= grid.size / 2; ++m) {
      double size = 0;
      bool ambiguous = false;
      const cd ref = kernel_bin(wg, phi, spec.geometry, view, grid, m, n, size, ambiguous);
      if (ambiguous) {
        ++out.ambiguous;
        continue;
      }
      ++out.points;
      if (size == 0) {  // beyond the band: exactly 0
        out.worst = std::max(out.worst, std::abs(cd(got[std::size_t(n) * (grid.size / 2 + 1) + m])) > 0 ? 1e9 : 0.0);
        continue;
      }
      const double err = std::abs(cd(got[std::size_t(n) * (grid.size / 2 + 1) + m]) - ref);
      out.worst = std::max(out.worst, err / (c * kFloatUnit * size));
    }
  return out;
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

}  // namespace

TEST_CASE("slice values equal the kernel-weighted spectrum summed exactly, for every kernel", "[fvr][slice]") {
  // Odd and even sizes and anisotropic spacing exercise the (anti)periodic halo and the
  // half-sample centring; the oblique view crosses every axis's band edge and folds columns
  // at negative kx. Deapodised at two paddings, and undeapodised (the B-spline prefilter).
  Volume vol = random_volume({12, 11, 10}, {1.0, 1.3, 0.8}, 7);
  View view = View::degrees(63.0, 27.0);
  std::vector<SpectrumOptions> settings;
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8})
    for (double pad : {0.2, 1.0}) {
      SpectrumOptions options;
      options.kernel = interp;
      options.pad = pad;
      settings.push_back(options);
    }
  for (SpectrumKernel interp : {SpectrumKernel::trilinear, SpectrumKernel::bspline3}) {
    SpectrumOptions options;
    options.kernel = interp;
    options.pad = 0.3;
    options.deapodize = false;
    settings.push_back(options);
  }
  for (const SpectrumOptions& options : settings) {
    DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
    SliceGrid grid{40, ImageGeometry{30, 26, 0.6}};
    auto got = device_slice(spec, view, grid);
    const SliceCheck check = check_against_kernel_sum(got, vol, spec, options, view, grid);
    INFO(spectrum_kernel_name(options.kernel)
         << " pad " << options.pad << (options.deapodize ? "" : " (no deapodisation)") << ": worst |error| / (c·u·B) "
         << check.worst << " over " << check.points << " bins, " << check.ambiguous << " left out at a tap jump");
    CHECK(check.worst <= 1.0);
    CHECK(check.ambiguous <= check.points / 100);
  }
}

TEST_CASE(
    "a plane holding the z or y axis takes the line path: the kernel-weighted spectrum's exact values, the "
    "general path's values",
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
  for (SpectrumKernel interp :
       {SpectrumKernel::nearest, SpectrumKernel::trilinear, SpectrumKernel::keys, SpectrumKernel::bspline3,
        SpectrumKernel::es4, SpectrumKernel::es6, SpectrumKernel::es8}) {
    SpectrumOptions options;
    options.kernel = interp;
    options.pad = 0.3;
    DeviceSpectrum spec = build_device_spectrum(fwvr::detail::state_of(test::device()), vol, options);
    SliceGrid grid{40, ImageGeometry{30, 26, 0.6}};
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
      const SliceCheck check = check_against_kernel_sum(got, vol, spec, options, view, grid);
      INFO("worst |error| / (c·u·B) " << check.worst << " over " << check.points << " bins");
      CHECK(check.worst <= 1.0);
      CHECK(check.ambiguous <= check.points / 100);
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
