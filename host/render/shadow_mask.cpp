#include "render/shadow_mask.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace fwvr::detail {
namespace {

struct Point {
  double x, y;
};
double cross(const Point& o, const Point& a, const Point& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}
// Andrew's monotone chain: the hull counter-clockwise, collinear points dropped.
std::vector<Point> convex_hull(std::vector<Point> p) {
  std::sort(p.begin(), p.end(), [](const Point& a, const Point& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  std::vector<Point> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k > 1 ? k - 1 : k);
  return h;
}

std::vector<Point> shadow_hull(const View& view, const std::array<double, 3>& box, double& extent) {
  // `view` in the box's centred frame (an index-frame view: its isocentre is the image centre).
  const Vec3 u = view.u(), v = view.v(), e = view.centre();
  std::vector<Point> corners;
  extent = 0;
  for (int i = 0; i < 8; ++i) {
    Vec3 c{};
    for (int a = 0; a < 3; ++a) {
      c[a] = ((i >> a) & 1 ? 0.5 : -0.5) * box[a];
      extent = std::max(extent, std::fabs(c[a] - e[a]));
      c[a] -= e[a];
    }
    corners.push_back({c[0] * u[0] + c[1] * u[1] + c[2] * u[2], c[0] * v[0] + c[1] * v[1] + c[2] * v[2]});
  }
  return convex_hull(corners);
}

}  // namespace

ShadowPolygon box_shadow(const View& view, const std::array<double, 3>& extent) {
  double e = 0;
  const std::vector<Point> hull = shadow_hull(view, extent, e);
  ShadowPolygon p;
  p.vertices = int(std::min<std::size_t>(hull.size(), 6));  // a box's shadow has at most 6
  for (int i = 0; i < p.vertices; ++i) {
    p.xy[std::size_t(2 * i)] = hull[std::size_t(i)].x;
    p.xy[std::size_t(2 * i + 1)] = hull[std::size_t(i)].y;
  }
  return p;
}

void zero_outside_shadow(Image& image, const ImageGeometry& geometry, const View& view,
                         const std::array<std::size_t, 3>& dims, const std::array<double, 3>& spacing) {
  zero_outside_shadow(image.pixels.data(), geometry, view, dims, spacing);
}

void zero_outside_shadow(float* pixels, const ImageGeometry& geometry, const View& view,
                         const std::array<std::size_t, 3>& dims, const std::array<double, 3>& spacing) {
  zero_outside_box(pixels, geometry, view,
                   {double(dims[0]) * spacing[0], double(dims[1]) * spacing[1], double(dims[2]) * spacing[2]});
}

namespace {

// The one inside test, per pixel centre (x, y): left of (or on) every edge within the slack.
bool inside_shadow(const ShadowPolygon& p, double slack, double x, double y) {
  for (int i = 0; i < p.vertices; ++i) {
    const int j = i + 1 == p.vertices ? 0 : i + 1;
    const double ax = p.xy[std::size_t(2 * i)], ay = p.xy[std::size_t(2 * i + 1)];
    const double ex = p.xy[std::size_t(2 * j)] - ax, ey = p.xy[std::size_t(2 * j + 1)] - ay;
    if (ex * (y - ay) - ey * (x - ax) < -slack * std::sqrt(ex * ex + ey * ey)) return false;
  }
  return true;
}

}  // namespace

void zero_outside_box(Image& image, const ImageGeometry& geometry, const View& view, const std::array<double, 3>& box) {
  zero_outside_box(image.pixels.data(), geometry, view, box);
}

void zero_outside_box(float* pixels, const ImageGeometry& geometry, const View& view,
                      const std::array<double, 3>& box) {
  const ShadowPolygon p = box_shadow(view, box);
  const double slack = shadow_slack(box);
  const int w = geometry.width;
  // A convex polygon meets each row in one interval. Its ends, solved per edge, are exact up to
  // rounding, so only the two or three columns at each end take the per-pixel test, which the
  // device kernel applies to every pixel: both clear the same pixels, and a frame pays for
  // O(H) tests instead of O(W H).
  for (int r = 0; r < geometry.height; ++r) {
    const double y = geometry.row_offset(r);
    double lo = -1e300, hi = 1e300;
    for (int i = 0; i < p.vertices; ++i) {
      const int j = i + 1 == p.vertices ? 0 : i + 1;
      const double ax = p.xy[std::size_t(2 * i)], ay = p.xy[std::size_t(2 * i + 1)];
      const double ex = p.xy[std::size_t(2 * j)] - ax, ey = p.xy[std::size_t(2 * j + 1)] - ay;
      const double rhs = ex * (y - ay) + slack * std::sqrt(ex * ex + ey * ey);  // ey (x - ax) <= rhs
      if (ey > 0) hi = std::min(hi, ax + rhs / ey);
      if (ey < 0) lo = std::max(lo, ax + rhs / ey);
      if (ey == 0 && rhs < 0) lo = 1e300;
    }
    // Columns whose centres may lie in [lo, hi]; every other one is cleared.
    const double c_of = (w - 1) / 2.0;
    const double first = lo > -1e299 ? std::floor(lo / geometry.pixel + c_of) - 1 : 0.0;
    const double last = hi < 1e299 ? std::ceil(hi / geometry.pixel + c_of) + 1 : w - 1.0;
    const int c0 = int(std::clamp(first, 0.0, double(w))), c1 = int(std::clamp(last, -1.0, double(w - 1)));
    float* row = pixels + std::size_t(r) * std::size_t(w);
    if (c0 > c1) {
      std::fill(row, row + w, 0.0f);
      continue;
    }
    std::fill(row, row + c0, 0.0f);
    std::fill(row + c1 + 1, row + w, 0.0f);
    for (int c = c0; c <= c1; ++c) {
      if (c == c0 + 3 && c1 - 3 > c) c = c1 - 3;  // the interior is inside
      if (!inside_shadow(p, slack, geometry.column_offset(c), y)) row[c] = 0.0f;
    }
  }
}

double shadow_slack(const std::array<double, 3>& box) {
  // A ray grazing a face is kept: 1e-5 of the box absorbs the rounding of the projected
  // corners, in float on the device as in double here.
  return 1e-5 * std::max({box[0], box[1], box[2]});
}

}  // namespace fwvr::detail
