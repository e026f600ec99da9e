// The nodes and weights of a view: the paper's bilinear formula on each ring's own
// azimuth step, or Catmull-Rom through the poles (whole-sphere stacks) and linear
// extrapolation beyond the stored range (hemisphere stacks).
#include <algorithm>
#include <cmath>

#include "fwvr/error.hpp"
#include "stack/stack_impl.hpp"

namespace fwvr::detail {

View ViewStackImpl::stored(const View& view, bool& mirror) const {
  double theta = view.theta, phi = view.phi;
  if (!std::isfinite(theta) || !std::isfinite(phi) || theta < -1e-12 || theta > kPi + 1e-12)
    fail(ErrorKind::Usage, "view: θ = " + std::to_string(theta) + " rad outside [0, π]");
  theta = std::clamp(theta, 0.0, kPi);
  mirror = info.hemisphere && theta > kPi / 2;
  if (mirror) {  // image(θ, φ) = mirror of image(π−θ, φ+π)
    theta = kPi - theta;
    phi += kPi;
  }
  phi = std::fmod(phi, 2 * kPi);
  if (phi < 0) phi += 2 * kPi;
  return {theta, phi};
}

ViewStackImpl::Weights ViewStackImpl::weights(const View& view, ViewScheme scheme, bool mirror_coefficients) const {
  bool beyond = false;
  View h = stored(view, beyond);
  Weights w = stored_weights(h, scheme);
  if (beyond && mirror_coefficients)
    for (int q = 0; q < w.count; ++q) w.flags[q] ^= 1;
  return w;
}

ViewStackImpl::Weights ViewStackImpl::stored_weights(const View& view, ViewScheme scheme) const {
  const double theta = view.theta, phi = view.phi;
  const double t = theta / info.dtheta();
  int i = std::min(int(std::floor(t)), info.ntheta - 2);
  double a = std::clamp(t - i, 0.0, 1.0);
  Weights w;
  if (scheme != ViewScheme::cubic) {
    // The paper's formula (each ring with its own azimuth step).
    int j0, j1;
    double b0, b1;
    cell(i, phi, j0, b0);
    cell(i + 1, phi, j1, b1);
    w.add(ref(i, j0), (1 - a) * (1 - b0));
    w.add(ref(i, j0 + 1), (1 - a) * b0);
    w.add(ref(i + 1, j1), a * (1 - b1));
    w.add(ref(i + 1, j1 + 1), a * b1);
  } else {
    // Catmull-Rom. Beyond a pole of the whole-sphere stack the rings continue through
    // it: view (−θ, φ) is view (θ, φ+π) with u and v reversed, i.e. that node rotated by
    // 180° in plane (view_interp.cl flags 3: exact at level 0, at level M up to the grid
    // asymmetry). Hemisphere stacks extrapolate linearly beyond θ = 0 and π/2
    // (C₋₁ = 2C₀ − C₁), as before.
    auto wa = catmull_rom(a);
    const int last = info.ntheta - 1;
    // One ring's Catmull-Rom in φ, weighted by `wt`.
    auto ring_add = [&](int ring, double wt, int flags = 0, double phi_shift = 0.0) {
      int j;
      double b;
      double ph = std::fmod(phi + phi_shift, 2 * kPi);
      cell(ring, ph, j, b);
      auto wb = catmull_rom(b);
      for (int q = 0; q < 4; ++q) {
        Ref r = ref(ring, j - 1 + q);
        r.flags = flags;
        w.add(r, wt * wb[q]);
      }
    };
    for (int p = 0; p < 4; ++p) {
      const int ring = i - 1 + p;
      if (!info.hemisphere && (ring < 0 || ring > last)) {
        ring_add(ring < 0 ? -ring : 2 * last - ring, wa[p], 3, kPi);
      } else if (ring < 0) {
        ring_add(0, 2 * wa[p]);
        ring_add(1, -wa[p]);
      } else if (ring > last) {
        ring_add(last, 2 * wa[p]);
        ring_add(last - 1, -wa[p]);
      } else {
        ring_add(ring, wa[p]);
      }
    }
  }
  return w;
}

}  // namespace fwvr::detail
