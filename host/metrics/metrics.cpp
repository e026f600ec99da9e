// Image comparison metrics of docs/contract.md ("Metrics").
#include "fwvr/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "fwvr/error.hpp"

namespace fwvr {
namespace {

void check_same_shape(const Image& a, const Image& b, const char* what) {
  const auto expected =
      static_cast<std::size_t>(std::max(a.width, 0)) * static_cast<std::size_t>(std::max(a.height, 0));
  if (a.width != b.width || a.height != b.height || a.pixels.size() != b.pixels.size() || a.pixels.size() != expected)
    fail(ErrorKind::Usage, std::string(what) + ": image sizes differ (" + std::to_string(a.width) + "x" +
                               std::to_string(a.height) + " vs reference " + std::to_string(b.width) + "x" +
                               std::to_string(b.height) + ")");
}

}  // namespace

double rel_l2(const Image& a, const Image& b) {
  check_same_shape(a, b, "rel_l2");
  double diff2 = 0.0;
  double ref2 = 0.0;
  for (std::size_t n = 0; n < a.pixels.size(); ++n) {
    const double d = static_cast<double>(a.pixels[n]) - static_cast<double>(b.pixels[n]);
    diff2 += d * d;
    ref2 += static_cast<double>(b.pixels[n]) * static_cast<double>(b.pixels[n]);
  }
  if (ref2 == 0.0) return diff2 == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return std::sqrt(diff2 / ref2);
}

GreyStats grey_stats(const Image& a, const Image& b) {
  check_same_shape(a, b, "grey_stats");
  if (b.pixels.empty()) fail(ErrorKind::Usage, "grey_stats: images are empty");
  const auto [lo_it, hi_it] = std::minmax_element(b.pixels.begin(), b.pixels.end());
  const double lo = *lo_it;
  const double hi = *hi_it;
  // g(x) = (x - min b)·scale, scale = 255/(max b - min b), or 1 for a constant reference.
  // |g(a) - g(b)| = |a - b|·scale, so the offset never enters.
  const double scale = hi > lo ? 255.0 / (hi - lo) : 1.0;

  constexpr std::size_t kLevels = 256;
  std::vector<std::size_t> count(kLevels + 1, 0);  // count[g] = #pixels with ceil(|diff|) == g; [256] = beyond
  double sum2 = 0.0;
  double linf = 0.0;
  for (std::size_t n = 0; n < a.pixels.size(); ++n) {
    const double diff = std::abs(static_cast<double>(a.pixels[n]) - static_cast<double>(b.pixels[n])) * scale;
    sum2 += diff * diff;
    if (!(diff <= linf)) linf = diff;  // propagates NaN
    // |diff| ≤ g  ⇔  ceil(|diff|) ≤ g for integer g; NaN counts as beyond every level.
    const double up = std::ceil(diff);
    count[up <= static_cast<double>(kLevels - 1) ? static_cast<std::size_t>(up) : kLevels] += 1;
  }
  const auto total = static_cast<double>(a.pixels.size());
  GreyStats s;
  s.grey_linf = linf;
  s.grey_rms = std::sqrt(sum2 / total);
  s.cumulative.assign(kLevels, 0.0);
  std::size_t running = 0;
  for (std::size_t g = 0; g < kLevels; ++g) {
    running += count[g];
    s.cumulative[g] = static_cast<double>(running) / total;
  }
  s.within5 = s.cumulative[5];
  return s;
}

}  // namespace fwvr
