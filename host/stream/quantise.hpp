#pragma once
// int16 quantisation of coefficient half-planes in square blocks, one float scale per
// block (the wire format's int16 payload; the same rule as the int16 spectrum of
// host/render/spectrum.cpp: s = float(max(|re|, |im|) / 32767), q = round(x / s)).
#include <complex>
#include <cstdint>
#include <vector>

namespace fwvr::stream::detail {

// Blocks per array for an n-row × c-column half-plane with block side `block`
// (0: one block per row, i.e. 1 × c).
std::size_t scale_blocks(int rows, int cols, int block);

// Quantises `arrays` planes of rows × cols values into q (2 int16 per value) and the
// per-block scales (arrays × scale_blocks each).
void quantise_int16(const std::complex<float>* values, int arrays, int rows, int cols, int block, std::vector<std::int16_t>& q,
                    std::vector<float>& scales);
// Σ over every value of s², s being the scale of the value's block (a value's quantisation
// error is bounded by a multiple of its scale).
double sum_of_squared_scales(const float* scales, int arrays, int rows, int cols, int block);
// The inverse: x̂ = q · s.
void dequantise_int16(const std::int16_t* q, const float* scales, int arrays, int rows, int cols, int block,
                      std::complex<float>* values);

}  // namespace fwvr::stream::detail
