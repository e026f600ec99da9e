#pragma once
// Wavelet families behind WaveletFilter (fourier_wavelet.hpp): the FIR tap tables copied
// from PyWavelets and the closed-form spline autocorrelations. Exposed separately so the
// tests can build independent spatial-domain references from the same data.
#include <string>
#include <vector>

namespace fwvr::detail {

// PyWavelets' four filters, in its storage order (dec_* are applied by convolution).
struct FirTaps {
  std::string name;
  std::vector<double> dec_lo, dec_hi, rec_lo, rec_hi;
};

// haar, db2..db10, bior2.2, bior4.4 (filter_taps.cpp).
const std::vector<FirTaps>& fir_tap_tables();
// The table of `name`, or nullptr when `name` is not a FIR wavelet.
const FirTaps* find_fir_taps(const std::string& name);

// Alignment with PyWavelets' mode='periodization'. pywt computes
//   cA[o] = Σ_j dec_lo[j] · x[(F/2 + 2o − j) mod N]     (F = filter length, zero taps included)
// (checked against pywt 1.1.1 for haar, db2, db5, bior2.2, bior4.4). With the dual taps
// h̃[m] = dec_lo[F−1−m] this is cA[o] = Σ_n h̃[n − 2o + p] x[n] with p = F/2 − 1, so every
// FIR response carries the phase e^{+2πi p ν}; applying the same p to the synthesis
// filters keeps perfect reconstruction (the phases cancel in H·conj(H̃)).
int fir_alignment_shift(const FirTaps& taps);

// A(ν) = Σ_k sinc^{2n}(ν + k) for spline order n = 1..4 (degree n − 1), in closed form:
// the DTFT of the centred B-spline of degree 2n − 1 sampled at the integers.
double spline_autocorrelation(int order, double nu);

}  // namespace fwvr::detail
