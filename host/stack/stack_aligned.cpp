// The aligned scheme: each bilinear node reconstructed on its own, rotated in plane onto
// the target view's frame (on the CPU, bilinear), then blended. Slow, but exact at the pole.
#include <cmath>

#include "stack/stack_impl.hpp"

namespace fwvr::detail {

double ViewStackImpl::inplane_angle(const View& n, const View& t) {
  Vec3 dn = n.direction(), dt = t.direction(), un = n.u(), ut = t.u(), vt = t.v();
  auto dot = [](const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  auto cross = [](const Vec3& a, const Vec3& b) {
    return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  Vec3 k = cross(dn, dt);
  double c = dot(dn, dt), s2 = dot(k, k);
  Vec3 u = un;
  if (s2 > 1e-24) {
    Vec3 kxu = cross(k, un);
    double f = dot(k, un) * (1 - c) / s2;
    for (int a = 0; a < 3; ++a) u[a] = un[a] * c + kxu[a] + k[a] * f;
  }
  return std::atan2(dot(u, vt), dot(u, ut));
}

void ViewStackImpl::add_rotated(const Image& in, double psi, double cx, double cy, double w, Image& acc) {
  const double c = std::cos(psi), s = std::sin(psi);
  for (int r = 0; r < in.height; ++r)
    for (int col = 0; col < in.width; ++col) {
      const double x = col - cx, y = r - cy;
      const double a = cx + x * c + y * s, b = cy - x * s + y * c;
      const double fa = std::floor(a), fb = std::floor(b);
      const int ia = int(fa), ib = int(fb);
      const double ta = a - fa, tb = b - fb;
      double v = 0;
      auto px = [&](int rr, int cc) {
        return (rr < 0 || cc < 0 || rr >= in.height || cc >= in.width) ? 0.0 : double(in.at(rr, cc));
      };
      v = (1 - tb) * ((1 - ta) * px(ib, ia) + ta * px(ib, ia + 1)) +
          tb * ((1 - ta) * px(ib + 1, ia) + ta * px(ib + 1, ia + 1));
      acc.at(r, col) += float(w * v);
    }
}

View ViewStackImpl::node_view(int node) const {
  int i = 0;
  while (i + 1 < info.ntheta && info.ring_offset[std::size_t(i + 1)] <= node) ++i;
  const int j = node - info.ring_offset[std::size_t(i)];
  return View{i * info.dtheta(), j * 2 * kPi / info.ring_nphi[std::size_t(i)]};
}

Image ViewStackImpl::aligned(const View& view, bool native, InterpTimes& t) {
  bool beyond = false;
  View h = stored(view, beyond);
  Weights w = stored_weights(h, ViewScheme::bilinear);
  const auto& g = info.geometry;
  const double scale = native ? double(1 << info.levels) : 1.0;
  const double cx = (g.width - 1) / 2.0 / scale, cy = (g.height - 1) / 2.0 / scale;
  Image acc;
  for (int q = 0; q < w.count; ++q) {
    Weights one;
    one.count = 1;
    one.node[0] = w.node[q];
    one.weight[0] = 1.0f;
    one.flags[0] = (beyond && native) ? 1 : 0;
    t.interp_ms += run(one);
    WaveletTimes wt;
    Image im = fwvr->image_from_approximation(out.get(), g, native, &wt);
    t.fwr_ms += wt.fwr_ms;
    t.ifft_ms += wt.ifft_ms;
    if (acc.pixels.empty()) acc = Image(im.width, im.height);
    double psi = inplane_angle(node_view(w.node[q]), h);
    add_rotated(im, (beyond && native) ? -psi : psi, cx, cy, w.weight[q], acc);
  }
  return acc;
}

}  // namespace fwvr::detail
