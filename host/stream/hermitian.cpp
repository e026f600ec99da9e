#include "stream/hermitian.hpp"

namespace fwvr::stream::detail {

void append_half_plane(const std::complex<float>* full, int n, std::vector<std::complex<float>>& out) {
  const int cols = n / 2 + 1;
  out.reserve(out.size() + std::size_t(n) * cols);
  for (int r = 0; r < n; ++r) out.insert(out.end(), full + std::size_t(r) * n, full + std::size_t(r) * n + cols);
}

std::vector<std::complex<float>> full_plane(const std::complex<float>* half, int n) {
  const int cols = n / 2 + 1;
  std::vector<std::complex<float>> full(std::size_t(n) * n);
  for (int r = 0; r < n; ++r) {
    const std::complex<float>* row = half + std::size_t(r) * cols;
    const std::complex<float>* mirror = half + std::size_t((n - r) % n) * cols;
    std::complex<float>* dst = full.data() + std::size_t(r) * n;
    for (int c = 0; c < cols; ++c) dst[c] = row[c];
    for (int c = cols; c < n; ++c) dst[c] = std::conj(mirror[n - c]);
  }
  return full;
}

}  // namespace fwvr::stream::detail
