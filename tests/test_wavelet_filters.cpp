// Wavelet filter responses (host only): perfect reconstruction identities, normalisation,
// the closed-form spline autocorrelations, and name handling.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include "fwvr/error.hpp"
#include "pipeline/wavelet.hpp"
#include "pipeline/wavelet_filters.hpp"
#include "spline_wavelet_taps.hpp"

using fwvr::detail::WaveletFilter;
using cplx = std::complex<double>;

namespace {

// Frequencies spread over a period, including the special points 0, ¼, ½ (Nyquist) and
// irrational-looking ones, so identities are not checked only on a dyadic grid.
std::vector<double> test_frequencies() {
  std::vector<double> nu = {0.0, 0.25, 0.5, -0.5, 0.125, 1.0 / 3.0, 0.49999, 1e-7};
  for (int i = 0; i < 200; ++i) nu.push_back(-0.5 + (i + 0.3183098861837907) / 200.0);
  return nu;
}

double sinc(double x) { return x == 0 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x); }

}  // namespace

TEST_CASE("every wavelet satisfies the perfect-reconstruction identities", "[wavelet]") {
  // Exact responses in double: the identities hold to rounding (≈1e-15 per term; the
  // spline duals divide by A(2ν) ≥ 0.054, so 1e-12 leaves a wide margin).
  for (const auto& name : fwvr::detail::wavelet_names()) {
    CAPTURE(name);
    const auto f = WaveletFilter::make(name);
    REQUIRE(f.name() == name);
    // PyWavelets' bior4.4 (CDF 9/7) taps are themselves rounded at ~1e-12 (Σ dec_hi =
    // −1.4e-12, PR defect 2.5e-12 in pywt's own numbers); they are kept bit-exact so FWD
    // equals pywt, so that family gets 1e-11. Everything else is exact to rounding.
    const double tol = name == "bior4.4" ? 1e-11 : 1e-12;
    double worst_pr = 0, worst_alias = 0;
    for (double nu : test_frequencies()) {
      const auto a = f.at(nu), b = f.at(nu + 0.5);
      const cplx pr = std::conj(a.ht) * a.h + std::conj(a.gt) * a.g;
      const cplx alias = std::conj(b.ht) * a.h + std::conj(b.gt) * a.g;
      worst_pr = std::max(worst_pr, std::abs(pr - 2.0));
      worst_alias = std::max(worst_alias, std::abs(alias));
    }
    CHECK(worst_pr < tol);
    CHECK(worst_alias < tol);
    // Normalisation Σh = Σh̃ = √2, and lowpass/highpass are genuine: H(½) = G(0) = 0.
    const auto dc = f.at(0.0), nyq = f.at(0.5);
    CHECK(std::abs(dc.h - std::sqrt(2.0)) < tol);
    CHECK(std::abs(dc.ht - std::sqrt(2.0)) < tol);
    CHECK(std::abs(dc.g) < tol);
    CHECK(std::abs(dc.gt) < tol);
    CHECK(std::abs(nyq.h) < tol);
    CHECK(std::abs(nyq.ht) < tol);
    // Real taps: H(−ν) = conj(H(ν)), so Hermitian spectra stay Hermitian.
    for (double nu : {0.1, 0.37, 0.5}) {
      const auto p = f.at(nu), m = f.at(-nu);
      CHECK(std::abs(p.h - std::conj(m.h)) < 1e-13);
      CHECK(std::abs(p.g - std::conj(m.g)) < 1e-13);
      CHECK(std::abs(p.ht - std::conj(m.ht)) < 1e-13);
      CHECK(std::abs(p.gt - std::conj(m.gt)) < 1e-13);
    }
  }
}

TEST_CASE("orthonormal wavelets are their own duals and power-complementary", "[wavelet]") {
  for (const char* name :
       {"haar", "db2", "db4", "db10", "ortho-spline1", "ortho-spline2", "ortho-spline3", "ortho-spline4"}) {
    CAPTURE(name);
    const auto f = WaveletFilter::make(name);
    for (double nu : test_frequencies()) {
      const auto a = f.at(nu), b = f.at(nu + 0.5);
      CHECK(std::abs(a.h - a.ht) < 1e-12);
      CHECK(std::abs(a.g - a.gt) < 1e-12);
      CHECK(std::abs(std::norm(a.h) + std::norm(b.h) - 2.0) < 1e-12);
    }
  }
}

TEST_CASE("closed-form spline autocorrelation equals the sinc series", "[wavelet]") {
  // A(ν) = Σ_k sinc^{2n}(ν+k). The tail beyond |k| = K is below 2·Σ_{k>K} (πk)^{−2n}
  // ≈ 2/((2n−1)π^{2n}K^{2n−1}), < 1e-15 for n ≥ 2 at K = 20000 (n = 1 is A ≡ 1).
  for (int n = 2; n <= 4; ++n) {
    for (double nu : {0.0, 0.1, 0.25, 0.4, 0.5}) {
      double sum = 0;
      for (int k = -20000; k <= 20000; ++k) sum += std::pow(sinc(nu + k), 2 * n);
      CAPTURE(n, nu);
      CHECK(std::abs(fwvr::detail::spline_autocorrelation(n, nu) - sum) < 1e-11);
    }
  }
  CHECK(fwvr::detail::spline_autocorrelation(1, 0.3) == 1.0);
  // The notes' cubic value at Nyquist: (2416 − 2382 + 240 − 2)/5040.
  CHECK(std::abs(fwvr::detail::spline_autocorrelation(4, 0.5) - 272.0 / 5040.0) < 1e-15);
}

TEST_CASE("spline families of order 1 are haar", "[wavelet]") {
  const auto haar = WaveletFilter::make("haar");
  for (const char* name : {"bspline1", "ortho-spline1"}) {
    const auto f = WaveletFilter::make(name);
    for (double nu : {0.0, 0.1, 0.3, 0.5, 0.77}) {
      const auto a = f.at(nu), b = haar.at(nu);
      CHECK(std::abs(a.h - b.h) < 1e-14);
      CHECK(std::abs(a.g - b.g) < 1e-14);
      CHECK(std::abs(a.ht - b.ht) < 1e-14);
      CHECK(std::abs(a.gt - b.gt) < 1e-14);
    }
  }
}

TEST_CASE("the cubic B-spline lowpass is centred and equals the two-scale filter", "[wavelet]") {
  // h = √2/16 · [1 4 6 4 1] at n = −2..2: a real (zero-phase) response.
  const auto f = WaveletFilter::make("bspline4");
  for (double nu : {0.05, 0.2, 0.45}) {
    const double w = 2 * std::numbers::pi * nu;
    const double expect = std::sqrt(2.0) / 16.0 * (6 + 8 * std::cos(w) + 2 * std::cos(2 * w));
    CHECK(std::abs(f.at(nu).h - cplx(expect, 0)) < 1e-14);
  }
}

TEST_CASE("spline wavelet filters equal their taps built in the spatial domain, coefficient by coefficient",
          "[wavelet]") {
  // tests/spline_wavelet_taps.hpp builds h, g, h̃, g̃ of bspline2..4 from the B-spline
  // two-scale relation, the B-spline autocorrelation and the poles of its inverse, in long
  // double; WaveletFilter::at()'s taps are the length-N inverse DFT of its responses, whose
  // periodisation error is |λ_max|^{N/2} ≈ 0.54^512 (nothing). The double DFT sum of N terms
  // of responses ≤ 30 (the duals divide by A(2ν) ≥ 0.054) rounds to ≲ 30·√N·1e-16 ≈ 1e-13.
  // A swapped or rescaled dual moves taps by O(0.1).
  struct Literature {
    int order;
    std::vector<long double> poles;  // Unser, Aldroubi & Eden (1991); Thévenaz, Blu & Unser (2000), Table I
  };
  for (const Literature& lit :
       {Literature{2, {std::sqrt(3.0L) - 2.0L}},
        Literature{3, {-0.4305753470999737918514348L, -0.04309628820326465382271238L}},
        Literature{4,
                   {-0.5352804307964381655424038L, -0.1225546151923266905152723L, -0.009148694809608276928593022L}}}) {
    const std::string name = "bspline" + std::to_string(lit.order);
    CAPTURE(name);
    const auto ref = fwvr::test::semi_orthogonal_spline_taps(lit.order);
    REQUIRE(ref.poles.size() == lit.poles.size());
    for (std::size_t i = 0; i < lit.poles.size(); ++i)
      CHECK(std::abs(ref.poles[i] - lit.poles[i]) < 1e-16L);  // long double bisection: ~1e-18
    const auto f = WaveletFilter::make(name);
    constexpr int N = 1024;
    std::vector<fwvr::detail::WaveletResponse> r(N);
    for (int k = 0; k < N; ++k) r[std::size_t(k)] = f.at(double(k) / N);
    auto tap = [&](int m, cplx fwvr::detail::WaveletResponse::*which) {
      cplx sum = 0;
      for (int k = 0; k < N; ++k) sum += r[std::size_t(k)].*which * std::polar(1.0, 2 * std::numbers::pi * k * m / N);
      return sum / double(N);
    };
    auto value = [](const fwvr::test::Taps& t, int m) {
      const auto it = t.find(m);
      return it == t.end() ? 0.0L : it->second;
    };
    double worst = 0;
    for (int m = -60; m <= 60; ++m) {
      const std::pair<cplx fwvr::detail::WaveletResponse::*, const fwvr::test::Taps*> filters[] = {
          {&fwvr::detail::WaveletResponse::h, &ref.h},
          {&fwvr::detail::WaveletResponse::g, &ref.g},
          {&fwvr::detail::WaveletResponse::ht, &ref.ht},
          {&fwvr::detail::WaveletResponse::gt, &ref.gt}};
      for (const auto& [which, taps] : filters) {
        const cplx got = tap(m, which);
        const double err = std::abs(got - cplx(double(value(*taps, m)), 0));
        if (err > 1e-13) {
          INFO("tap " << m << ": library " << got << ", spatial construction " << double(value(*taps, m)));
          CHECK(err <= 1e-13);
        }
        worst = std::max(worst, err);
      }
    }
    CHECK(worst <= 1e-13);
    if (std::getenv("FWVR_WAVELET_REPORT"))
      std::printf("[wavelet] %s taps: worst |library - spatial| %.2e\n", name.c_str(), worst);
    // The construction is not vacuous: the duals are IIR and differ from the primals.
    CHECK(std::abs(value(ref.ht, 5)) > 1e-4L);
    CHECK(std::abs(value(ref.ht, 0) - value(ref.h, 0)) > 1e-2L);
  }
}

TEST_CASE("unknown wavelet names are usage errors that list the known names", "[wavelet]") {
  try {
    WaveletFilter::make("db11");
    FAIL("no error");
  } catch (const fwvr::Error& e) {
    CHECK(e.kind() == fwvr::ErrorKind::Usage);
    CHECK(std::string(e.what()).find("db11") != std::string::npos);
    CHECK(std::string(e.what()).find("ortho-spline4") != std::string::npos);
  }
  CHECK(fwvr::detail::wavelet_names().size() == 20);
  CHECK(fwvr::detail::find_fir_taps("bior4.4")->dec_lo.size() == 10);
  CHECK(fwvr::detail::find_fir_taps("bspline4") == nullptr);
}

TEST_CASE("approximations do not shift the image: H·conj(H̃) is real for every wavelet", "[wavelet]") {
  // The level-M approximation seen at full resolution is C⁰ filtered by
  // Π_i H(2^iν)·conj(H̃(2^iν)) (per axis); a real product means a zero-phase, unshifted
  // projection. The pywt alignment shift p multiplies H and H̃ by the same phase, so it
  // cancels here; the spline filters are centred. Same for the detail band G·conj(G̃).
  for (const auto& name : fwvr::detail::wavelet_names()) {
    CAPTURE(name);
    const auto f = WaveletFilter::make(name);
    for (double nu : test_frequencies()) {
      const auto a = f.at(nu);
      CHECK(std::abs((a.h * std::conj(a.ht)).imag()) < 1e-11);
      CHECK(std::abs((a.g * std::conj(a.gt)).imag()) < 1e-11);
    }
  }
}
