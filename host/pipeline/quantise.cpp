#include "pipeline/quantise.hpp"

#include <algorithm>
#include <cmath>

namespace fwvr::stream::detail {
namespace {

struct Blocking {
  int bh, bw, nby, nbx;  // block height and width, blocks per column and row
};
Blocking blocking(int rows, int cols, int block) {
  Blocking b{};
  b.bh = block == 0 ? 1 : block;
  b.bw = block == 0 ? cols : block;
  b.nby = (rows + b.bh - 1) / b.bh;
  b.nbx = (cols + b.bw - 1) / b.bw;
  return b;
}

}  // namespace

std::size_t scale_blocks(int rows, int cols, int block) {
  Blocking b = blocking(rows, cols, block);
  return std::size_t(b.nby) * std::size_t(b.nbx);
}

void quantise_int16(const std::complex<float>* values, int arrays, int rows, int cols, int block,
                    std::vector<std::int16_t>& q, std::vector<float>& scales) {
  const Blocking b = blocking(rows, cols, block);
  const std::size_t plane = std::size_t(rows) * cols, per_array = std::size_t(b.nby) * b.nbx;
  q.assign(2 * plane * std::size_t(arrays), 0);
  scales.assign(per_array * std::size_t(arrays), 0.0f);
  for (int a = 0; a < arrays; ++a) {
    const std::complex<float>* src = values + plane * std::size_t(a);
    std::int16_t* dst = q.data() + 2 * plane * std::size_t(a);
    float* sc = scales.data() + per_array * std::size_t(a);
    for (int by = 0; by < b.nby; ++by)
      for (int bx = 0; bx < b.nbx; ++bx) {
        const int r0 = by * b.bh, r1 = std::min(rows, r0 + b.bh), c0 = bx * b.bw, c1 = std::min(cols, c0 + b.bw);
        double m = 0;
        for (int r = r0; r < r1; ++r)
          for (int c = c0; c < c1; ++c) {
            const auto v = src[std::size_t(r) * cols + c];
            m = std::max({m, std::fabs(double(v.real())), std::fabs(double(v.imag()))});
          }
        const float s = fwvr::detail::int16_scale(m);
        sc[std::size_t(by) * b.nbx + bx] = s;
        const double inv = fwvr::detail::int16_inverse(s);
        for (int r = r0; r < r1; ++r)
          for (int c = c0; c < c1; ++c) {
            const std::size_t i = std::size_t(r) * cols + c;
            dst[2 * i] = fwvr::detail::int16_round(src[i].real(), inv);
            dst[2 * i + 1] = fwvr::detail::int16_round(src[i].imag(), inv);
          }
      }
  }
}

double sum_of_squared_scales(const float* scales, int arrays, int rows, int cols, int block) {
  const Blocking b = blocking(rows, cols, block);
  double sum = 0;
  for (int a = 0; a < arrays; ++a)
    for (int by = 0; by < b.nby; ++by)
      for (int bx = 0; bx < b.nbx; ++bx) {
        const double s = scales[(std::size_t(a) * b.nby + by) * b.nbx + bx];
        const int h = std::min(rows, (by + 1) * b.bh) - by * b.bh, w = std::min(cols, (bx + 1) * b.bw) - bx * b.bw;
        sum += double(h) * w * s * s;
      }
  return sum;
}

void dequantise_int16(const std::int16_t* q, const float* scales, int arrays, int rows, int cols, int block,
                      std::complex<float>* values) {
  const Blocking b = blocking(rows, cols, block);
  const std::size_t plane = std::size_t(rows) * cols, per_array = std::size_t(b.nby) * b.nbx;
  for (int a = 0; a < arrays; ++a) {
    const std::int16_t* src = q + 2 * plane * std::size_t(a);
    const float* sc = scales + per_array * std::size_t(a);
    std::complex<float>* dst = values + plane * std::size_t(a);
    for (int r = 0; r < rows; ++r) {
      const float* row_scales = sc + std::size_t(r / b.bh) * b.nbx;
      for (int c = 0; c < cols; ++c) {
        const float s = row_scales[c / b.bw];
        const std::size_t i = std::size_t(r) * cols + c;
        dst[i] = {float(src[2 * i]) * s, float(src[2 * i + 1]) * s};
      }
    }
  }
}

}  // namespace fwvr::stream::detail
