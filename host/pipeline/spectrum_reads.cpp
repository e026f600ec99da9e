// known_views_footprint: the stored bins that known views' slices read (see the header).
#include "pipeline/spectrum_reads.hpp"

#include <algorithm>
#include <cmath>

namespace fwvr::detail {
namespace {

// The kernel's decisions in float (slice_extract.cl) are widened by these: a point within
// kEdgeSlack bins of the band edge counts as inside, and within kFoldSlack of kx = 0 as on
// both sides of the Hermitian fold.
constexpr float kEdgeSlack = 1e-3f;
constexpr float kFoldSlack = 1e-3f;

inline void carry(int& bin, float& frac) {
  if (frac >= 1.0f) {
    frac -= 1.0f;
    bin += 1;
  }
}

inline bool maybe_in_band(int i, float f, int nyq) {
  return std::fabs(float(i) + f) - float(nyq) <= 1e-4f + kEdgeSlack;
}

// The bins a stencil reads from its (widened) first tap on, per axis: the kernel's width,
// widened by one bin per side (and nearest neighbour's either-side choice).
int stencil_reach(int width) { return width + 2 + (width == 1 ? 1 : 0); }

struct Marker {
  const SpectrumGeometry& g;
  std::array<int, 3> origin;
  int width;
  // The z interval read by the stencils whose first (widened) tap column is (x, y).
  std::vector<std::int32_t>& lo;
  std::vector<std::int32_t>& hi;

  // The widened first tap: one bin before the kernel's first_tap.
  int first(int i) const { return (width == 1 ? i : i - width / 2 + 1) - 1; }
  void mark(int ix, int iy, int iz) {
    const long sx = long(g.stored[0]), sy = long(g.stored[1]), sz = long(g.stored[2]);
    const int x0 = int(std::clamp<long>(first(ix) + origin[0], 0, sx - 1));
    const int y0 = int(std::clamp<long>(first(iy) + origin[1], 0, sy - 1));
    const int z0 = int(std::clamp<long>(first(iz) + origin[2], 0, sz));
    const int z1 = int(std::clamp<long>(first(iz) + origin[2] + stencil_reach(width), 0, sz));
    const std::size_t c = std::size_t(y0) * std::size_t(sx) + std::size_t(x0);
    lo[c] = std::min(lo[c], z0);
    hi[c] = std::max(hi[c], z1);
  }
  // A point of the slice (integer bins and fractions after the table sums' carry).
  void point(int ix, float fx, int iy, float fy, int iz, float fz, const std::array<int, 3>& nyq) {
    if (!maybe_in_band(ix, fx, nyq[0]) || !maybe_in_band(iy, fy, nyq[1]) || !maybe_in_band(iz, fz, nyq[2])) return;
    const float kx = float(ix) + fx;
    if (kx >= -kFoldSlack) mark(ix, iy, iz);
    if (kx < kFoldSlack) {
      // The kernel's fold: G(-k) = conj(G(k)).
      int jx = -ix - 1, jy = -iy - 1, jz = -iz - 1;
      float gx = 1.0f - fx, gy = 1.0f - fy, gz = 1.0f - fz;
      carry(jx, gx);
      carry(jy, gy);
      carry(jz, gz);
      mark(jx, jy, jz);
    }
  }
};

// hull[i] ∪= hull[i - k] for k = 1 .. reach-1 along one axis (stride apart), lo/hi in place.
// The lines along the axis are independent: the threads take them in turn.
void dilate(std::vector<std::int32_t>& lo, std::vector<std::int32_t>& hi, long n, long stride, long count,
            long outer_stride, long outer, int reach) {
#pragma omp parallel
  {
    std::vector<std::int32_t> l(static_cast<std::size_t>(n)), h(static_cast<std::size_t>(n));
#pragma omp for collapse(2) schedule(static)
    for (long o = 0; o < outer; ++o)
      for (long c = 0; c < count; ++c) {
        const std::size_t base = std::size_t(o * outer_stride + c);
        for (long i = 0; i < n; ++i) {
          l[std::size_t(i)] = lo[base + std::size_t(i * stride)];
          h[std::size_t(i)] = hi[base + std::size_t(i * stride)];
        }
        for (long i = 0; i < n; ++i) {
          std::int32_t a = l[std::size_t(i)], b = h[std::size_t(i)];
          for (long k = 1; k < reach && k <= i; ++k) {
            a = std::min(a, l[std::size_t(i - k)]);
            b = std::max(b, h[std::size_t(i - k)]);
          }
          lo[base + std::size_t(i * stride)] = a;
          hi[base + std::size_t(i * stride)] = b;
        }
      }
  }
}

}  // namespace

BinFootprint known_views_footprint(const SpectrumGeometry& g, int width, const std::vector<SliceTables>& tables,
                                   int M) {
  const std::array<int, 3> origin = stored_origin(g);
  BinFootprint r;
  r.stored = {long(g.stored[0]), long(g.stored[1]), long(g.stored[2])};
  r.own_begin = 0, r.own_end = r.stored[1];
  const long sx = r.stored[0], sy = r.stored[1], sz = r.stored[2];
  const std::size_t columns = std::size_t(sx) * std::size_t(sy);
  r.z_lo.assign(columns, std::int32_t(sz));
  r.z_hi.assign(columns, 0);
  const std::array<int, 3> nyq{int(g.padded[0] / 2), int(g.padded[1] / 2), int(g.padded[2] / 2)};
  // Columns m = 0 .. M/2 of the half-plane, and -M/2 (the Nyquist column's mirrored sum);
  // rows n of every signed frequency -M/2 .. M/2 (M/2: the Nyquist row's mirrored sum).
  std::vector<int> cols;
  for (int m = 0; m <= M / 2; ++m) cols.push_back(m);
  cols.push_back(-M / 2);
  const long tasks = long(tables.size() * cols.size());
  // Each thread marks its share of the (view, column) pairs in its own intervals; they are
  // joined after (a union of intervals: min of lo, max of hi, in any order).
#pragma omp parallel
  {
    std::vector<std::int32_t> lo(columns, std::int32_t(sz)), hi(columns, 0);
    Marker mark{g, origin, width, lo, hi};
#pragma omp for schedule(dynamic, 16)
    for (long task = 0; task < tasks; ++task) {
      const SliceTables& t = tables[std::size_t(task) / cols.size()];
      const int sc = cols[std::size_t(task) % cols.size()];
      const cl_int4 cb = t.col_bin[std::size_t(sc + M / 2)];
      const cl_float4 cf = t.col_frac[std::size_t(sc + M / 2)];
      for (int sr = -M / 2; sr <= M / 2; ++sr) {
        const cl_int4 rb = t.row_bin[std::size_t(sr + M / 2)];
        const cl_float4 rf = t.row_frac[std::size_t(sr + M / 2)];
        int ix = cb.s[0] + rb.s[0], iy = cb.s[1] + rb.s[1], iz = cb.s[2] + rb.s[2];
        float fx = cf.s[0] + rf.s[0], fy = cf.s[1] + rf.s[1], fz = cf.s[2] + rf.s[2];
        carry(ix, fx);
        carry(iy, fy);
        carry(iz, fz);
        mark.point(ix, fx, iy, fy, iz, fz, nyq);
      }
    }
#pragma omp critical
    for (std::size_t c = 0; c < columns; ++c) {
      r.z_lo[c] = std::min(r.z_lo[c], lo[c]);
      r.z_hi[c] = std::max(r.z_hi[c], hi[c]);
    }
  }
  const int reach = stencil_reach(width);
  // A stencil marked at its first column reads `reach` columns from there along x and y.
  dilate(r.z_lo, r.z_hi, sx, 1, 1, sx, sy, reach);  // along x, per row
  dilate(r.z_lo, r.z_hi, sy, sx, sx, 0, 1, reach);  // along y, per column
  r.box_begin = {sx, sy, sz};
  r.box_end = {0, 0, 0};
  for (long y = 0; y < sy; ++y)
    for (long x = 0; x < sx; ++x)
      if (r.read(x, y)) {
        const std::size_t c = std::size_t(y * sx + x);
        r.box_begin = {std::min(r.box_begin[0], x), std::min(r.box_begin[1], y),
                       std::min<long>(r.box_begin[2], r.z_lo[c])};
        r.box_end = {std::max(r.box_end[0], x + 1), std::max(r.box_end[1], y + 1),
                     std::max<long>(r.box_end[2], r.z_hi[c])};
      }
  if (r.box_end[0] == 0) r.box_begin = r.box_end = {0, 0, 0};  // nothing read (no point in band)
  // The strip's out-of-band points load the rows at the box's corner with weight 0: its first
  // width + 1 bins per axis (the box is at least that wide, clamped to the array).
  const long extent[3] = {sx, sy, sz};
  for (std::size_t a = 0; a < 3; ++a)
    r.box_end[a] = std::min(extent[a], std::max(r.box_end[a], r.box_begin[a] + width + 1));
  const long corner_x = std::min(r.box_end[0], r.box_begin[0] + width + 1);
  const long corner_y = std::min(r.box_end[1], r.box_begin[1] + width + 1);
  const long corner_z = std::min(r.box_end[2], r.box_begin[2] + width + 1);
  for (long y = r.box_begin[1]; y < corner_y; ++y)
    for (long x = r.box_begin[0]; x < corner_x; ++x) {
      const std::size_t c = std::size_t(y * sx + x);
      r.z_lo[c] = std::min(r.z_lo[c], std::int32_t(r.box_begin[2]));
      r.z_hi[c] = std::max(r.z_hi[c], std::int32_t(corner_z));
    }
  for (std::size_t c = 0; c < columns; ++c)
    if (r.z_hi[c] > r.z_lo[c]) r.bins += std::size_t(r.z_hi[c] - r.z_lo[c]);
  return r;
}

std::string slice_bins_key(const SliceTables& t) {
  std::string key;
  auto add = [&key](const auto& v) { key.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0])); };
  add(t.col_bin);
  add(t.col_frac);
  add(t.row_bin);
  add(t.row_frac);
  return key;
}

}  // namespace fwvr::detail
