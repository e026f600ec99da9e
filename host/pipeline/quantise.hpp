#pragma once
// int16 quantisation, one rule for the resident int16 spectrum (column_fft.cpp) and the
// stream's int16 payload: a block's scale is s = float(max(|re|, |im|) / 32767) and a
// value is q = clamp(round(x / s)), dequantised as q · s in float (so the quantiser
// divides by that same float s).
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

namespace fwvr::detail {
inline float int16_scale(double max_abs) { return static_cast<float>(max_abs / 32767.0); }
inline double int16_inverse(float scale) { return scale > 0 ? 1.0 / double(scale) : 0.0; }
inline std::int16_t int16_round(double x, double inverse_scale) {
  return static_cast<std::int16_t>(std::clamp(std::nearbyint(x * inverse_scale), -32767.0, 32767.0));
}
}  // namespace fwvr::detail

namespace fwvr::stream::detail {

// Blocks per array for an n-row × c-column half-plane with block side `block`
// (0: one block per row, i.e. 1 × c).
std::size_t scale_blocks(int rows, int cols, int block);

// Quantises `arrays` planes of rows × cols values into q (2 int16 per value) and the
// per-block scales (arrays × scale_blocks each).
void quantise_int16(const std::complex<float>* values, int arrays, int rows, int cols, int block,
                    std::vector<std::int16_t>& q, std::vector<float>& scales);
// Σ over every value of s², s being the scale of the value's block (a value's quantisation
// error is bounded by a multiple of its scale).
double sum_of_squared_scales(const float* scales, int arrays, int rows, int cols, int block);
// The inverse: x̂ = q · s.
void dequantise_int16(const std::int16_t* q, const float* scales, int arrays, int rows, int cols, int block,
                      std::complex<float>* values);

}  // namespace fwvr::stream::detail
