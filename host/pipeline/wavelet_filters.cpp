// WaveletFilter: exact frequency responses of every named wavelet (docs/contract.md, Wavelets).
//
// Conventions (see fourier_wavelet.hpp): ν in cycles per sample, H(ν) = Σ_n h_n e^{−2πinν},
// H(0) = √2, analysis by correlation with the dual taps, so perfect reconstruction reads
//   conj(H̃(ν))H(ν) + conj(G̃(ν))G(ν) = 2,   conj(H̃(ν+½))H(ν) + conj(G̃(ν+½))G(ν) = 0.
// Every response is 1-periodic (all alignment shifts are whole samples), so the Nyquist
// bin k = N/2 is unambiguous and real taps keep Hermitian spectra Hermitian.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "fwvr/error.hpp"
#include "pipeline/wavelet.hpp"
#include "pipeline/wavelet_filters.hpp"

namespace fwvr::detail {
namespace {

using cplx = std::complex<double>;
constexpr double kPi = std::numbers::pi;

cplx phase(double cycles) { return std::polar(1.0, 2.0 * kPi * cycles); }  // e^{2πi·cycles}

// Σ_n taps[n] e^{−2πi(n − p)ν}: the DTFT of taps placed at n − p.
cplx dtft(const std::vector<double>& taps, int p, double nu) {
  cplx sum = 0;
  for (std::size_t n = 0; n < taps.size(); ++n) sum += taps[n] * phase(-(double(n) - p) * nu);
  return sum;
}

// --- FIR families (PyWavelets taps) ---

struct FirData {
  FirTaps taps;
  std::vector<double> dual_lo, dual_hi;  // h̃[m] = dec_lo[F−1−m], g̃[m] = dec_hi[F−1−m]
  int shift = 0;
};

WaveletResponse eval_fir(const void* data, double nu) {
  const auto& d = *static_cast<const FirData*>(data);
  return {dtft(d.taps.rec_lo, d.shift, nu), dtft(d.taps.rec_hi, d.shift, nu), dtft(d.dual_lo, d.shift, nu),
          dtft(d.dual_hi, d.shift, nu)};
}

// --- polynomial splines of order n (degree n − 1) ---

struct SplineData {
  int order = 4;
  bool orthonormal = false;
};

// B-spline two-scale filter √2((1 + e^{−2πiν})/2)^n, advanced by s = ⌊n/2⌋ samples so it
// is centred on 0 for even n and on ½ for odd n (order 1 is then exactly haar's taps 0, 1):
// the cubic's taps are −2..2 and its response is real, so approximations do not shift.
cplx bspline_lowpass(int order, double nu) {
  cplx half = (1.0 + phase(-nu)) / 2.0;
  return std::sqrt(2.0) * std::pow(half, order) * phase(double(order / 2) * nu);
}

// Wavelet from a lowpass (semi-orthogonal or orthonormal): G(ν) = −e^{−2πiν} conj(L(ν+½)) w,
// with w = A(ν+½) for the semi-orthogonal B-spline wavelet (ψ ⟂ all φ(· − k)) and w = 1
// for the orthonormal one. The sign makes order 1 equal PyWavelets' haar (g = [1, −1]/√2).
cplx wavelet_from_lowpass(cplx lowpass_half, double nu, double weight) {
  return -phase(-nu) * std::conj(lowpass_half) * weight;
}

WaveletResponse eval_spline(const void* data, double nu) {
  const auto& d = *static_cast<const SplineData*>(data);
  const int n = d.order;
  const double a = spline_autocorrelation(n, nu);
  const double a_half = spline_autocorrelation(n, nu + 0.5);
  const double a2 = spline_autocorrelation(n, 2.0 * nu);
  if (d.orthonormal) {
    // Battle–Lemarié: H_o = H·√(A(ν)/A(2ν)), so |H_o(ν)|² + |H_o(ν+½)|² = 2 because
    // A(2ν) = ½(|H(ν)|²A(ν) + |H(ν+½)|²A(ν+½)). Orthonormal: duals equal primals.
    cplx h = bspline_lowpass(n, nu) * std::sqrt(a / a2);
    cplx h_half = bspline_lowpass(n, nu + 0.5) * std::sqrt(a_half / a2);
    cplx g = wavelet_from_lowpass(h_half, nu, 1.0);
    return {h, g, h, g};
  }
  // Unser–Aldroubi–Eden semi-orthogonal spline wavelets; exact IIR duals
  //   H̃ = H·A(ν)/A(2ν) (dual scaling function Φ/A),  G̃ = G/(A(2ν)·A(ν+½)),
  // which satisfy the two perfect-reconstruction identities above (tested to 1e-12).
  cplx h = bspline_lowpass(n, nu);
  cplx g = wavelet_from_lowpass(bspline_lowpass(n, nu + 0.5), nu, a_half);
  return {h, g, h * (a / a2), g / (a2 * a_half)};
}

struct Entry {
  std::string name;
  int spline_order;  // 0: FIR table
  bool orthonormal;
};

const std::vector<Entry>& registry() {
  static const std::vector<Entry> entries = [] {
    std::vector<Entry> e;
    e.push_back({"haar", 0, true});
    for (int n = 1; n <= 4; ++n) e.push_back({"bspline" + std::to_string(n), n, false});
    for (int n = 1; n <= 4; ++n) e.push_back({"ortho-spline" + std::to_string(n), n, true});
    e.push_back({"bior2.2", 0, false});
    e.push_back({"bior4.4", 0, false});
    for (int n = 2; n <= 10; ++n) e.push_back({"db" + std::to_string(n), 0, true});
    return e;
  }();
  return entries;
}

}  // namespace

const FirTaps* find_fir_taps(const std::string& name) {
  for (const auto& t : fir_tap_tables())
    if (t.name == name) return &t;
  return nullptr;
}

int fir_alignment_shift(const FirTaps& taps) { return int(taps.dec_lo.size() / 2) - 1; }

double spline_autocorrelation(int order, double nu) {
  // Samples of the centred B-spline of degree 2n − 1 at 0, ±1, ±2, ±3 (common denominator).
  const double w = 2.0 * kPi * nu;
  switch (order) {
    case 1:
      return 1.0;
    case 2:
      return (2.0 + std::cos(w)) / 3.0;
    case 3:
      return (33.0 + 26.0 * std::cos(w) + std::cos(2.0 * w)) / 60.0;
    case 4:
      return (2416.0 + 2382.0 * std::cos(w) + 240.0 * std::cos(2.0 * w) + 2.0 * std::cos(3.0 * w)) / 5040.0;
    default:
      fail(ErrorKind::Other, "internal: spline order " + std::to_string(order) + " not in 1..4");
  }
}

std::vector<std::string> wavelet_names() {
  std::vector<std::string> names;
  for (const auto& e : registry()) names.push_back(e.name);
  return names;
}

WaveletFilter WaveletFilter::make(const std::string& name) {
  const auto& reg = registry();
  auto it = std::find_if(reg.begin(), reg.end(), [&](const Entry& e) { return e.name == name; });
  if (it == reg.end()) {
    std::string known;
    for (const auto& e : reg) known += (known.empty() ? "" : ", ") + e.name;
    fail(ErrorKind::Usage, "unknown wavelet '" + name + "' (known: " + known + ")");
  }
  WaveletFilter f;
  f.name_ = name;
  if (it->spline_order > 0) {
    f.impl_ = std::make_shared<const SplineData>(SplineData{it->spline_order, it->orthonormal});
    f.eval_ = &eval_spline;
  } else {
    const FirTaps* taps = find_fir_taps(name);
    if (!taps) fail(ErrorKind::Other, "internal: no tap table for wavelet " + name);
    auto data = std::make_shared<FirData>();
    data->taps = *taps;
    data->dual_lo.assign(taps->dec_lo.rbegin(), taps->dec_lo.rend());
    data->dual_hi.assign(taps->dec_hi.rbegin(), taps->dec_hi.rend());
    data->shift = fir_alignment_shift(*taps);
    f.impl_ = std::move(data);
    f.eval_ = &eval_fir;
  }
  return f;
}

WaveletResponse WaveletFilter::at(double nu) const {
  if (!eval_) fail(ErrorKind::Other, "internal: WaveletFilter used before make()");
  return eval_(impl_.get(), nu);
}

}  // namespace fwvr::detail
