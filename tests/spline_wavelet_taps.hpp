#pragma once
// The semi-orthogonal spline wavelets' taps (Unser, Aldroubi & Eden 1993, "A family of
// polynomial spline wavelet transforms", Signal Processing 30), built in the spatial domain
// in long double, independently of host/pipeline/wavelet_filters.cpp (which works with
// frequency responses):
//   h[k]  = √2·C(n, k + s)/2^n at k = −s..n−s, s = ⌊n/2⌋   (the B-spline two-scale relation,
//           centred as DESIGN.md's Wavelets section fixes it: the cubic's taps are −2..2);
//   a[k]  = β^{2n−1}(k): the centred B-spline of degree 2n−1 at the integers, from the
//           truncated-power formula (the autocorrelation of the order-n B-spline);
//   g[k]  = −r[k − 1],  r = p ∗ q,  p[m] = (−1)^m h[−m],  q[k] = (−1)^k a[k]
//           (the B-spline wavelet ψ ⟂ φ(· − k); the sign makes order 1 haar's g = [1, −1]/√2);
//   1/a   from the poles of the Euler–Frobenius polynomial z^{n−1}·Σ a[k] z^k: the n−1 roots
//           λ in (−1, 0) (Unser, Aldroubi & Eden 1991, "Fast B-spline transforms"), each
//           a factor λ^{|k|}/(1 − λ²), and the constant a[n−1]·Π(−1/λ);
//   h̃    = h ∗ a ∗ (1/a)↑2,   g̃ = g ∗ (1/a)↑2 ∗ (−1)^k (1/a)   (the dual filters, biorthogonal
//           to h, g: H̃ = H·A(ν)/A(2ν), G̃ = G/(A(2ν)·A(ν+½)) in the frequency domain).
// The IIR taps decay like |λ_max|^|k| (0.54^|k| for the cubic): they are kept to |k| ≤ kReach,
// where they are below 1e-22.
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <map>
#include <stdexcept>
#include <vector>

namespace fwvr::test {

// Taps indexed by their (signed) position.
using Taps = std::map<int, long double>;

inline Taps convolve(const Taps& a, const Taps& b) {
  Taps out;
  for (const auto& [i, x] : a)
    for (const auto& [j, y] : b) out[i + j] += x * y;
  return out;
}

constexpr int kReach = 120;

// β^m(x) = (1/m!) Σ_{j=0}^{m+1} (−1)^j C(m+1, j) (x + (m+1)/2 − j)_+^m; x an integer, m odd,
// so every term is an integer and only the final division rounds.
inline long double centred_bspline(int m, int x) {
  long double sum = 0, binom = 1, fact = 1;
  for (int i = 2; i <= m; ++i) fact *= i;
  for (int j = 0; j <= m + 1; ++j) {
    const long double t = x + (m + 1) / 2 - j;  // (m + 1)/2 is an integer for odd m
    if (t > 0) sum += ((j % 2) ? -1 : 1) * binom * std::pow(t, m);
    binom = binom * (m + 1 - j) / (j + 1);
  }
  return sum / fact;
}

// The poles λ ∈ (−1, 0) of 1/A for order n = 2..4: with t = z + 1/z, A(z) is a polynomial
// P(t) of degree n − 1 (z^k + z^−k = 2·T_k(t/2)), whose roots lie below −2; bracketed on a
// fine grid and bisected, then λ = (t + √(t² − 4))/2.
inline std::vector<long double> spline_poles(int n) {
  std::vector<long double> a(n);
  for (int k = 0; k < n; ++k) a[std::size_t(k)] = centred_bspline(2 * n - 1, k);
  auto P = [&](long double t) {
    // Σ a_k (z^k + z^−k): c_0 = 2 (halved for a_0), c_1 = t, c_{k+1} = t·c_k − c_{k−1}.
    long double prev = 2, cur = t, sum = a[0];
    for (int k = 1; k < n; ++k) {
      sum += a[std::size_t(k)] * cur;
      const long double next = t * cur - prev;
      prev = cur, cur = next;
    }
    return sum;
  };
  std::vector<long double> poles;
  long double lo = -2.0L, plo = P(lo);
  for (int i = 1; i <= 200000; ++i) {
    const long double hi = -2.0L - i * 0.01L, phi = P(hi);  // t down to −2002 (λ ≈ −5e-4)
    if ((plo < 0) != (phi < 0)) {
      long double x0 = hi, x1 = lo;  // P changes sign in [x0, x1]
      for (int it = 0; it < 200; ++it) {
        const long double mid = (x0 + x1) / 2;
        if ((P(mid) < 0) == (P(x0) < 0))
          x0 = mid;
        else
          x1 = mid;
      }
      const long double t = (x0 + x1) / 2;
      poles.push_back((t + std::sqrt(t * t - 4)) / 2);
    }
    lo = hi, plo = phi;
  }
  if (int(poles.size()) != n - 1) throw std::runtime_error("spline_poles: poles not bracketed");
  return poles;
}

struct SplineWaveletTaps {
  Taps h, g, ht, gt;
  Taps a, inverse_a;
  std::vector<long double> poles;
};

inline SplineWaveletTaps semi_orthogonal_spline_taps(int n) {
  SplineWaveletTaps out;
  const int s = n / 2;
  long double binom = 1;
  for (int k = 0; k <= n; ++k) {
    out.h[k - s] = std::sqrt(2.0L) * binom / std::pow(2.0L, n);
    binom = binom * (n - k) / (k + 1);
  }
  for (int k = -(n - 1); k <= n - 1; ++k) out.a[k] = centred_bspline(2 * n - 1, std::abs(k));
  Taps p, q;
  for (const auto& [k, x] : out.h) p[-k] = (k % 2 ? -1 : 1) * x;
  for (const auto& [k, x] : out.a) q[k] = (k % 2 ? -1 : 1) * x;
  for (const auto& [k, x] : convolve(p, q)) out.g[k + 1] = -x;
  // 1/A.
  Taps inv{{0, 1.0L}};
  long double constant = out.a.at(n - 1);
  if (n > 1) {
    out.poles = spline_poles(n);
    for (long double lambda : out.poles) {
      Taps factor;
      for (int k = -kReach; k <= kReach; ++k) factor[k] = std::pow(lambda, std::abs(k)) / (1 - lambda * lambda);
      inv = convolve(inv, factor);
      constant *= -1 / lambda;
    }
  } else {
    constant = out.a.at(0);
  }
  for (auto it = inv.begin(); it != inv.end();) {  // the products' far tails: below 1e-22 anyway
    if (std::abs(it->first) > kReach)
      it = inv.erase(it);
    else
      (it++)->second /= constant;
  }
  out.inverse_a = inv;
  Taps up, alt;
  for (const auto& [k, x] : inv) up[2 * k] = x, alt[k] = (k % 2 ? -1 : 1) * x;
  out.ht = convolve(convolve(out.h, out.a), up);
  out.gt = convolve(convolve(out.g, up), alt);
  for (Taps* t : {&out.ht, &out.gt})
    for (auto it = t->begin(); it != t->end();) it = std::abs(it->first) > kReach ? t->erase(it) : std::next(it);
  return out;
}

}  // namespace fwvr::test
