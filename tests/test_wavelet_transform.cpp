// Device Fourier-wavelet transform (FourierWavelet) against independent references:
//   1. perfect reconstruction FWR(FWD(C⁰)) = C⁰ for every wavelet, levels 1–5;
//   2. a spatial-domain periodic DWT in double precision (plain loops), DFT'd; the spline
//      families' dual taps built in the spatial domain (spline_wavelet_taps.hpp), not from
//      WaveletFilter::at();
//   3. PyWavelets wavedec2(mode='periodization') for the FIR families;
//   4. non-pyramidal reconstruction = pyramidal reconstruction;
//   5. a double-precision Fourier-side FWD (eqs. 7, 11) for the float device result.
// Inputs are Hermitian (the DFT of a real random image), as FWVR feeds in.
//
// Tolerances: the device computes in float (ε = 6e-8). Each bin of each level is a sum
// of 4 aliased bins times filters with gain ≤ ~30 (the cubic spline duals divide by
// A(2ν) ≥ 0.054), so one level costs a few ε·gain relative to the bins it reads, and five
// levels of FWD + FWR stay near 1e-6. 1e-5 (relative L2 per array) is the stated float
// budget; the double references themselves are accurate to ~1e-13.
#include <catch2/catch.hpp>

#include <CL/cl.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "cl/cl_error.hpp"
#include "cl/device_state.hpp"
#include "fwvr/error.hpp"
#include "pipeline/wavelet.hpp"
#include "pipeline/wavelet_filters.hpp"
#include "spline_wavelet_taps.hpp"
#include "test_support.hpp"

using fwvr::detail::FourierWavelet;
using fwvr::detail::WaveletFilter;
using cplx = std::complex<double>;

namespace {

// ---------------------------------------------------------------- small array helpers

struct Array2 {
  int rows = 0, cols = 0;
  std::vector<cplx> v;
  Array2() = default;
  Array2(int r, int c) : rows(r), cols(c), v(std::size_t(r) * c) {}
  cplx& operator()(int r, int c) { return v[std::size_t(r) * cols + c]; }
  const cplx& operator()(int r, int c) const { return v[std::size_t(r) * cols + c]; }
};

bool report() { return std::getenv("FWVR_WAVELET_REPORT") != nullptr; }

double rel_l2(const Array2& a, const Array2& ref) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < ref.v.size(); ++i) {
    num += std::norm(a.v[i] - ref.v[i]);
    den += std::norm(ref.v[i]);
  }
  return std::sqrt(num / den);
}

// Real random image with a smooth part, so its spectrum is neither flat nor all DC.
Array2 random_image(int rows, int cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Array2 x(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double dr = (r - 0.4 * rows) / (0.2 * rows), dc = (c - 0.6 * cols) / (0.25 * cols);
      x(r, c) = u(rng) + 3.0 * std::exp(-dr * dr - dc * dc) + 0.5;
    }
  return x;
}

// Unnormalised 2-D DFT (sign −1) or its inverse (sign +1, divided by rows·cols), by plain
// separable sums in double: the sizes here are small, and it needs no FFT library.
Array2 dft2(const Array2& x, int sign) {
  auto pass = [sign](const std::vector<cplx>& in, int n) {
    std::vector<cplx> tw(n), out(n);
    for (int m = 0; m < n; ++m) tw[m] = std::polar(1.0, sign * 2.0 * std::numbers::pi * m / n);
    for (int k = 0; k < n; ++k) {
      cplx s = 0;
      for (int i = 0; i < n; ++i) s += in[i] * tw[(std::size_t(i) * k) % n];
      out[k] = s;
    }
    return out;
  };
  Array2 y = x;
  std::vector<cplx> line;
  for (int r = 0; r < y.rows; ++r) {
    line.assign(y.v.begin() + std::size_t(r) * y.cols, y.v.begin() + std::size_t(r + 1) * y.cols);
    auto o = pass(line, y.cols);
    std::copy(o.begin(), o.end(), y.v.begin() + std::size_t(r) * y.cols);
  }
  line.resize(y.rows);
  for (int c = 0; c < y.cols; ++c) {
    for (int r = 0; r < y.rows; ++r) line[r] = y(r, c);
    auto o = pass(line, y.rows);
    for (int r = 0; r < y.rows; ++r) y(r, c) = o[r];
  }
  if (sign > 0)
    for (auto& z : y.v) z /= double(y.rows) * y.cols;
  return y;
}

// ---------------------------------------------------------------- device helpers

fwvr::detail::DeviceState& state() { return fwvr::detail::state_of(fwvr::test::device()); }

fwvr::cl::Mem upload(const Array2& a) {
  std::vector<cl_float2> f(a.v.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = cl_float2{{float(a.v[i].real()), float(a.v[i].imag())}};
  return fwvr::detail::create_buffer(state(), CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, f.size() * sizeof(cl_float2),
                                     "test array", f.data());
}

fwvr::cl::Mem device_array(int rows, int cols) {
  return fwvr::detail::create_buffer(state(), CL_MEM_READ_WRITE, std::size_t(rows) * cols * sizeof(cl_float2),
                                     "test array");
}

Array2 download(cl_mem m, int rows, int cols) {
  std::vector<cl_float2> f(std::size_t(rows) * cols);
  fwvr::cl::check(clEnqueueReadBuffer(state().queue.get(), m, CL_TRUE, 0, f.size() * sizeof(cl_float2), f.data(), 0,
                                      nullptr, nullptr),
                  "clEnqueueReadBuffer");
  Array2 a(rows, cols);
  for (std::size_t i = 0; i < f.size(); ++i) a.v[i] = cplx(f[i].s[0], f[i].s[1]);
  return a;
}

std::array<cl_mem, 3> raw(const std::array<fwvr::cl::Mem, 3>& d) { return {d[0].get(), d[1].get(), d[2].get()}; }

// Pyramidal FWR on the device from level `from` down to 0; details of level j are used
// when use_detail(j), else passed as nullptr (all zero).
template <typename Use>
Array2 device_reconstruct(FourierWavelet& fw, FourierWavelet::Pyramid& p, Use use_detail) {
  const int m = fw.levels();
  std::vector<fwvr::cl::Mem> c(m + 1);
  for (int j = m - 1; j >= 0; --j) {
    c[j] = device_array(fw.rows(j), fw.cols(j));
    cl_mem next = j + 1 == m ? p.approx[m].get() : c[j + 1].get();
    const auto d = raw(p.detail[j + 1]);
    fw.synthesize(j, next, use_detail(j + 1) ? &d : nullptr, c[j].get());
  }
  return download(c[0].get(), fw.rows(0), fw.cols(0));
}

// ---------------------------------------------------------------- references

struct Level {
  Array2 approx;
  std::array<Array2, 3> detail;
};

// Fourier-side FWD in double (eqs. 7 and 11), directly from the definitions.
Level fourier_fwd(const WaveletFilter& f, const Array2& x) {
  const int hr = x.rows / 2, hc = x.cols / 2;
  Level out{Array2(hr, hc), {Array2(hr, hc), Array2(hr, hc), Array2(hr, hc)}};
  for (int k = 0; k < hr; ++k)
    for (int l = 0; l < hc; ++l)
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          const int kk = k + a * hr, ll = l + b * hc;
          const auto r = f.at(double(kk) / x.rows), c = f.at(double(ll) / x.cols);
          const cplx v = 0.25 * x(kk, ll);
          out.approx(k, l) += std::conj(r.ht) * std::conj(c.ht) * v;
          out.detail[0](k, l) += std::conj(r.ht) * std::conj(c.gt) * v;
          out.detail[1](k, l) += std::conj(r.gt) * std::conj(c.ht) * v;
          out.detail[2](k, l) += std::conj(r.gt) * std::conj(c.gt) * v;
        }
  return out;
}

// Spatial periodic DWT of one real line, in double. FIR families: PyWavelets' own
// periodization formula, out[o] = Σ_j dec[j] x[(F/2 + 2o − j) mod N] (convolution with
// the decomposition taps). Spline families (IIR): correlation with the dual filter's
// taps periodised to the line's period N, t[m] = Σ_r h̃[m + rN], with h̃ built in the
// spatial domain (tests/spline_wavelet_taps.hpp: B-spline two-scale relation,
// autocorrelation and the poles of its inverse), not from WaveletFilter::at():
// out[o] = Σ_n t[(n − 2o) mod N] x[n]. Both are plain spatial loops, independent of the
// kernels' fold/tile/filter arithmetic and of the library's responses. The orthonormal
// splines (Battle–Lemarié, H·√(A(ν)/A(2ν))) have no such construction here: their taps
// come from the responses, checked by the identities in test_wavelet_filters.cpp.
struct LineFilter {
  std::vector<double> taps;  // FIR: dec taps; spline: periodised dual taps (length N)
  bool fir = false;
};

LineFilter line_filter(const WaveletFilter& f, int n, bool high) {
  LineFilter lf;
  if (const auto* t = fwvr::detail::find_fir_taps(f.name())) {
    lf.fir = true;
    lf.taps = high ? t->dec_hi : t->dec_lo;
    return lf;
  }
  lf.taps.assign(n, 0.0);
  const std::string semi = "bspline";
  if (f.name().rfind(semi, 0) == 0) {
    const auto ref = fwvr::test::semi_orthogonal_spline_taps(std::stoi(f.name().substr(semi.size())));
    for (const auto& [k, x] : high ? ref.gt : ref.ht) lf.taps[std::size_t(((k % n) + n) % n)] += double(x);
    return lf;
  }
  for (int m = 0; m < n; ++m) {
    cplx s = 0;
    for (int k = 0; k < n; ++k) {
      const auto w = f.at(double(k) / n);
      s += (high ? w.gt : w.ht) * std::polar(1.0, 2.0 * std::numbers::pi * double(k) * m / n);
    }
    lf.taps[m] = s.real() / n;  // imaginary part is rounding (real taps)
  }
  return lf;
}

std::vector<double> dwt_line(const LineFilter& lf, const std::vector<double>& x) {
  const int n = int(x.size());
  std::vector<double> out(n / 2, 0.0);
  const int f = int(lf.taps.size());
  for (int o = 0; o < n / 2; ++o) {
    double s = 0;
    if (lf.fir) {
      for (int j = 0; j < f; ++j) s += lf.taps[j] * x[(((f / 2 + 2 * o - j) % n) + n) % n];
    } else {
      for (int i = 0; i < n; ++i) s += lf.taps[((i - 2 * o) % n + n) % n] * x[i];
    }
    out[o] = s;
  }
  return out;
}

// One level of the separable 2-D spatial DWT: first along each row (second index), then
// along each column (first index). τ = 1: first index low, second high (pywt cV); τ = 2:
// first high, second low (cH); τ = 3: both high (cD).
Level spatial_dwt2(const WaveletFilter& f, const Array2& x) {
  const int r = x.rows, c = x.cols;
  const auto clo = line_filter(f, c, false), chi = line_filter(f, c, true);
  const auto rlo = line_filter(f, r, false), rhi = line_filter(f, r, true);
  Array2 lo(r, c / 2), hi(r, c / 2);
  for (int i = 0; i < r; ++i) {
    std::vector<double> line(c);
    for (int k = 0; k < c; ++k) line[k] = x(i, k).real();
    auto a = dwt_line(clo, line), b = dwt_line(chi, line);
    for (int k = 0; k < c / 2; ++k) lo(i, k) = a[k], hi(i, k) = b[k];
  }
  Level out{Array2(r / 2, c / 2), {Array2(r / 2, c / 2), Array2(r / 2, c / 2), Array2(r / 2, c / 2)}};
  auto columns = [&](const Array2& in, Array2& low, Array2& high) {
    for (int k = 0; k < c / 2; ++k) {
      std::vector<double> line(r);
      for (int i = 0; i < r; ++i) line[i] = in(i, k).real();
      auto a = dwt_line(rlo, line), b = dwt_line(rhi, line);
      for (int i = 0; i < r / 2; ++i) low(i, k) = a[i], high(i, k) = b[i];
    }
  };
  columns(lo, out.approx, out.detail[1]);
  columns(hi, out.detail[0], out.detail[2]);
  return out;
}

struct Config {
  int rows, cols, levels;
};

// Level 1..5 on odd multiples of 2^L (3·2^L × 5·2^L: 6×10 … 96×160) and on 64×96.
std::vector<Config> pr_configs() {
  std::vector<Config> cfg;
  for (int l = 1; l <= 5; ++l) {
    cfg.push_back({3 << l, 5 << l, l});
    cfg.push_back({64, 96, l});
  }
  return cfg;
}

}  // namespace

TEST_CASE("FWR(FWD(C0)) reconstructs C0 for every wavelet, levels 1-5", "[wavelet]") {
  double worst_all = 0;
  for (const auto& name : fwvr::detail::wavelet_names()) {
    const auto filter = WaveletFilter::make(name);
    double worst = 0;
    for (const auto& cfg : pr_configs()) {
      CAPTURE(name, cfg.rows, cfg.cols, cfg.levels);
      const Array2 c0 = dft2(random_image(cfg.rows, cfg.cols, unsigned(cfg.rows * 131 + cfg.levels)), -1);
      FourierWavelet fw(state(), filter, cfg.rows, cfg.cols, cfg.levels);
      auto in = upload(c0);
      auto pyr = fw.allocate_pyramid();
      fw.analyze(in.get(), pyr);
      const Array2 back = device_reconstruct(fw, pyr, [](int) { return true; });
      const double err = rel_l2(back, c0);
      CHECK(err < 1e-5);
      worst = std::max(worst, err);
    }
    worst_all = std::max(worst_all, worst);
    if (report()) std::printf("[wavelet] PR %-14s worst rel L2 %.2e\n", name.c_str(), worst);
  }
  if (report()) std::printf("[wavelet] PR all wavelets worst rel L2 %.2e\n", worst_all);
}

TEST_CASE("device FWD equals a double-precision Fourier-side FWD and a spatial periodic DWT", "[wavelet]") {
  // 48×80 at 4 levels ends on 3×5 (odd); every level is compared, all four bands.
  const Config cfg{48, 80, 4};
  double worst_dev = 0, worst_spatial = 0;
  for (const auto& name : fwvr::detail::wavelet_names()) {
    CAPTURE(name);
    const auto filter = WaveletFilter::make(name);
    const Array2 img = random_image(cfg.rows, cfg.cols, 7);
    const Array2 c0 = dft2(img, -1);
    FourierWavelet fw(state(), filter, cfg.rows, cfg.cols, cfg.levels);
    auto in = upload(c0);
    auto pyr = fw.allocate_pyramid();
    fw.analyze(in.get(), pyr);
    Array2 fourier = c0, spatial = img;
    double dev_err = 0, sp_err = 0;
    for (int j = 1; j <= cfg.levels; ++j) {
      CAPTURE(j);
      const Level ref = fourier_fwd(filter, fourier);
      const Level sp = spatial_dwt2(filter, spatial);
      const int r = fw.rows(j), c = fw.cols(j);
      const Array2 dev_a = download(pyr.approx[j].get(), r, c);
      // Device (float) vs Fourier-side double reference.
      dev_err = std::max(dev_err, rel_l2(dev_a, ref.approx));
      for (int t = 0; t < 3; ++t)
        dev_err = std::max(dev_err, rel_l2(download(pyr.detail[j][t].get(), r, c), ref.detail[t]));
      // Fourier-side definition (double) vs the spatial DWT (double) after a DFT: checks
      // the conventions (correlation, alignment, band order τ) independently of floats.
      sp_err = std::max(sp_err, rel_l2(ref.approx, dft2(sp.approx, -1)));
      for (int t = 0; t < 3; ++t) sp_err = std::max(sp_err, rel_l2(ref.detail[t], dft2(sp.detail[t], -1)));
      // And the device result directly against the spatial DWT (the acceptance criterion).
      CHECK(rel_l2(dev_a, dft2(sp.approx, -1)) < 1e-5);
      fourier = ref.approx;
      spatial = sp.approx;
    }
    CHECK(dev_err < 1e-5);
    CHECK(sp_err < 1e-10);  // two double computations of the same DWT
    worst_dev = std::max(worst_dev, dev_err);
    worst_spatial = std::max(worst_spatial, sp_err);
    if (report())
      std::printf("[wavelet] FWD %-14s device vs double %.2e, Fourier vs spatial %.2e\n", name.c_str(), dev_err,
                  sp_err);
  }
  if (report()) std::printf("[wavelet] FWD worst: device %.2e, spatial %.2e\n", worst_dev, worst_spatial);
}

TEST_CASE("non-pyramidal reconstruction equals the pyramidal one", "[wavelet]") {
  for (const char* name : {"bspline4", "ortho-spline3", "haar", "db4", "bior4.4", "bspline2"}) {
    for (const Config cfg : {Config{48, 80, 3}, Config{64, 96, 4}}) {
      CAPTURE(name, cfg.levels);
      const auto filter = WaveletFilter::make(name);
      const Array2 c0 = dft2(random_image(cfg.rows, cfg.cols, 11), -1);
      FourierWavelet fw(state(), filter, cfg.rows, cfg.cols, cfg.levels);
      auto in = upload(c0);
      auto pyr = fw.allocate_pyramid();
      fw.analyze(in.get(), pyr);
      auto acc = device_array(cfg.rows, cfg.cols);
      // Approximation only (Algorithm 2, step 3).
      fw.add_approximation(pyr.approx[cfg.levels].get(), acc.get());
      const Array2 pyr_a = device_reconstruct(fw, pyr, [](int) { return false; });
      CHECK(rel_l2(download(acc.get(), cfg.rows, cfg.cols), pyr_a) < 1e-5);
      // Plus the details of the coarsest level and of level 2 (progressive refinement).
      auto pick = [&](int j) { return j == cfg.levels || j == 2; };
      fw.add_details(cfg.levels, raw(pyr.detail[cfg.levels]), acc.get());
      fw.add_details(2, raw(pyr.detail[2]), acc.get());
      const Array2 pyr_d = device_reconstruct(fw, pyr, pick);
      const double err = rel_l2(download(acc.get(), cfg.rows, cfg.cols), pyr_d);
      CHECK(err < 1e-5);
      // And all details: back to C0.
      for (int j = 1; j <= cfg.levels; ++j)
        if (!pick(j)) fw.add_details(j, raw(pyr.detail[j]), acc.get());
      CHECK(rel_l2(download(acc.get(), cfg.rows, cfg.cols), c0) < 1e-5);
      if (report()) std::printf("[wavelet] non-pyramidal %-14s M=%d vs pyramidal %.2e\n", name, cfg.levels, err);
    }
  }
}

TEST_CASE("FWD of a Hermitian input stays Hermitian and the transform rejects bad sizes", "[wavelet]") {
  const auto filter = WaveletFilter::make("bspline4");
  const Array2 c0 = dft2(random_image(32, 48, 3), -1);
  FourierWavelet fw(state(), filter, 32, 48, 2);
  auto in = upload(c0);
  auto pyr = fw.allocate_pyramid();
  fw.analyze(in.get(), pyr);
  // A Hermitian C^j is the DFT of a real c^j: the inverse DFT has no imaginary part.
  const Array2 c2 = dft2(download(pyr.approx[2].get(), 8, 12), +1);
  double re = 0, im = 0;
  for (auto z : c2.v) re = std::max(re, std::abs(z.real())), im = std::max(im, std::abs(z.imag()));
  CHECK(im < 1e-6 * re);
  CHECK_THROWS_AS(FourierWavelet(state(), filter, 30, 48, 2), fwvr::Error);
  CHECK_THROWS_AS(FourierWavelet(state(), filter, 32, 48, 0), fwvr::Error);
}

// ---------------------------------------------------------------- PyWavelets

namespace {

// Runs PyWavelets on `img` for every FIR wavelet; returns false (with a WARN) when
// /usr/bin/python3 or pywt is unavailable. Output order per wavelet: cA_M, then for
// j = M..1: cH_j, cV_j, cD_j, each row-major.
bool run_pywt(const Array2& img, int levels, const std::vector<std::string>& names, std::vector<double>& out) {
  namespace fs = std::filesystem;
  const auto dir = fs::temp_directory_path() / ("fwvr_wavelet_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto in_path = dir / "image.txt", out_path = dir / "coeffs.txt", py_path = dir / "run.py";
  {
    std::ofstream f(in_path);
    f.precision(17);
    for (int r = 0; r < img.rows; ++r) {
      for (int c = 0; c < img.cols; ++c) f << img(r, c).real() << ' ';
      f << '\n';
    }
  }
  {
    std::ofstream f(py_path);
    f << "import sys\nimport numpy as np\nimport pywt\n"
         "x = np.loadtxt(sys.argv[1])\nout = []\n"
         "for name in sys.argv[4:]:\n"
         "    c = pywt.wavedec2(x, name, mode='periodization', level=int(sys.argv[3]))\n"
         "    out.append(c[0].ravel())\n"
         "    for d in c[1:]:\n"
         "        out.extend(a.ravel() for a in d)\n"
         "np.savetxt(sys.argv[2], np.concatenate(out), fmt='%.17g')\n";
  }
  if (std::system("/usr/bin/python3 -c 'import pywt' > /dev/null 2>&1") != 0) {
    fs::remove_all(dir);
    return false;
  }
  std::string cmd = "/usr/bin/python3 -W ignore " + py_path.string() + " " + in_path.string() + " " +
                    out_path.string() + " " + std::to_string(levels);
  for (const auto& n : names) cmd += " " + n;
  const int rc = std::system(cmd.c_str());
  std::ifstream f(out_path);
  out.clear();
  for (double v; f >> v;) out.push_back(v);
  fs::remove_all(dir);
  if (rc != 0) FAIL("PyWavelets script failed: " << cmd);
  return true;
}

}  // namespace

TEST_CASE("FWD equals PyWavelets wavedec2 mode='periodization' exactly (no shift)", "[wavelet]") {
  std::vector<std::string> names = {"haar", "bior2.2", "bior4.4"};
  for (int n = 2; n <= 10; ++n) names.push_back("db" + std::to_string(n));
  // 32×48 at 3 levels ends on 4×6, shorter than db10's 20 taps: periodisation wraps.
  const Config cfg{32, 48, 3};
  const Array2 img = random_image(cfg.rows, cfg.cols, 5);
  std::vector<double> ref;
  if (!run_pywt(img, cfg.levels, names, ref))
    FWVR_SKIP("/usr/bin/python3 with pywt is not installed (apt-get install python3-pywt)");
  std::size_t expected = 0;
  for (int j = cfg.levels; j >= 1; --j)
    expected += std::size_t(cfg.rows >> j) * (cfg.cols >> j) * (j == cfg.levels ? 4 : 3);
  REQUIRE(ref.size() == expected * names.size());
  const Array2 c0 = dft2(img, -1);
  auto in = upload(c0);
  std::size_t pos = 0;
  auto take = [&](int r, int c) {
    Array2 a(r, c);
    for (auto& z : a.v) z = ref[pos++];
    return a;
  };
  double worst = 0;
  for (const auto& name : names) {
    CAPTURE(name);
    FourierWavelet fw(state(), WaveletFilter::make(name), cfg.rows, cfg.cols, cfg.levels);
    auto pyr = fw.allocate_pyramid();
    fw.analyze(in.get(), pyr);
    // Spatial device coefficients: inverse DFT (double) of the downloaded spectra.
    auto spatial = [&](cl_mem m, int j) { return dft2(download(m, fw.rows(j), fw.cols(j)), +1); };
    const int m = cfg.levels;
    double err = rel_l2(spatial(pyr.approx[m].get(), m), take(fw.rows(m), fw.cols(m)));
    for (int j = m; j >= 1; --j) {
      const Array2 ch = take(fw.rows(j), fw.cols(j)), cv = take(fw.rows(j), fw.cols(j)),
                   cd = take(fw.rows(j), fw.cols(j));
      err = std::max(err, rel_l2(spatial(pyr.detail[j][0].get(), j), cv));  // τ = 1 ↔ cV
      err = std::max(err, rel_l2(spatial(pyr.detail[j][1].get(), j), ch));  // τ = 2 ↔ cH
      err = std::max(err, rel_l2(spatial(pyr.detail[j][2].get(), j), cd));  // τ = 3 ↔ cD
    }
    CHECK(err < 1e-5);
    worst = std::max(worst, err);
    if (report()) std::printf("[wavelet] pywt %-8s rel L2 %.2e\n", name.c_str(), err);
  }
  if (report()) std::printf("[wavelet] pywt worst rel L2 %.2e\n", worst);
}
