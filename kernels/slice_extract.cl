// Slice extraction (Algorithm 1, step 1): samples the Hermitian half-spectrum of the
// padded volume on the central plane of a view, by separable interpolation.
//
// Build options select the interpolation kernel at compile time, so the tap loops
// have constant trip counts the compiler can unroll:
//   KW     taps per axis (1, 2, 4, 6, 8)
//   KTYPE  0 nearest, 1 linear, 2 Keys cubic (a = -0.5), 3 cubic B-spline, 4 exponential of semicircle
//   ES_BETA, ES_NORM  shape and DC normalisation of the exponential of semicircle
//   PRECISION_INT16   the spectrum is short2 per bin, dequantised by one float scale per
//                     block of QBX × QBY × QBZ stored bins (scales[bz][by][bx], nblk blocks
//                     per axis); without it the spectrum is float2 and `scales` is unused
//   POINTS_PER_ITEM   slice rows one work-item computes (host: kSlicePointsPerItem)
//   OWN_ROWS          the spectrum is one part's slab of stored rows (fwvr/partition.hpp):
//                     points whose first tap row is outside [origin.w, nyq.w) give 0
//
// The spectrum is stored with a halo (ghost planes filled by periodicity and conjugate
// symmetry), so no tap needs wrap-around arithmetic or a branch.
// Point coordinates come from per-column and per-row tables computed in double on the
// host and stored as (integer bin, fractional part): a float coordinate near bin 200
// would carry 1e-5 bins of rounding error, which is 3e-5 relative at the volume's edge.

#ifndef KW
#error "KW must be defined"
#endif
#ifndef POINTS_PER_ITEM
#error "POINTS_PER_ITEM must be defined"
#endif

inline float tap_weight(float t) {
  float a = fabs(t);
#if KTYPE == 0
  return 1.0f;
#elif KTYPE == 1
  return 1.0f - a;
#elif KTYPE == 2
  // Keys (1981) cubic convolution, a = -0.5.
  if (a < 1.0f) return (1.5f * a - 2.5f) * a * a + 1.0f;
  if (a < 2.0f) return ((-0.5f * a + 2.5f) * a - 4.0f) * a + 2.0f;
  return 0.0f;
#elif KTYPE == 3
  // Cubic B-spline.
  if (a < 1.0f) return (0.5f * a - 1.0f) * a * a + 2.0f / 3.0f;
  if (a < 2.0f) {
    float b = 2.0f - a;
    return b * b * b / 6.0f;
  }
  return 0.0f;
#elif KTYPE == 4
  // Exponential of semicircle (Barnett et al., FINUFFT), support |t| < KW/2.
  float z = 2.0f * a / (float)KW;
  if (z >= 1.0f) return 0.0f;
  return ES_NORM * exp(ES_BETA * (sqrt(1.0f - z * z) - 1.0f));
#else
#error "unknown KTYPE"
#endif
}

// First tap index for a coordinate of integer part `i` and fraction `f` in [0, 1).
// A fraction that reached 1 moves on to the next bin (sums of table entries, mirrored points).
inline void carry(int* bin, float* frac) {
  if (*frac >= 1.0f) {
    *frac -= 1.0f;
    *bin += 1;
  }
}

// The Hermitian fold of one axis: bin and fraction of -(i + f), carried.
inline void mirror(int* bin, float* frac) {
  *bin = -*bin - 1;
  *frac = 1.0f - *frac;
  carry(bin, frac);
}

inline int first_tap(int i, float f) {
#if KW == 1
  return f < 0.5f ? i : i + 1;
#else
  return i - KW / 2 + 1;
#endif
}

// Band weight of one axis: 1 inside the padded DFT's band, 1/2 on its edge (the edge
// bin stands for both +B and -B), 0 beyond (the volume is band-limited).
inline float band_weight(int i, float f, int nyq) {
  float k = fabs((float)i + f);
  float d = k - (float)nyq;
  if (d > 1e-4f) return 0.0f;
  if (d > -1e-4f) return 0.5f;
  return 1.0f;
}

#ifdef PRECISION_INT16
typedef short2 spec_t;
#else
typedef float2 spec_t;
#endif

#ifndef PRECISION_INT16
// One row of KW float32 bins as (re, im, re, im, ...) vectors: KW = 6 is an 8-wide head
// and a 4-wide tail (no vector type has 12 lanes, and a 16-wide load would read past the row).
#if KW == 1
typedef float2 row_t;
#define load_row(p) vload2(0, p)
#define store_row(v, out) vstore2(v, 0, out)
#elif KW == 2
typedef float4 row_t;
#define load_row(p) vload4(0, p)
#define store_row(v, out) vstore4(v, 0, out)
#elif KW == 4 || KW == 6
typedef float8 row_t;
#define load_row(p) vload8(0, p)
#define store_row(v, out) vstore8(v, 0, out)
#elif KW == 8
typedef float16 row_t;
#define load_row(p) vload16(0, p)
#define store_row(v, out) vstore16(v, 0, out)
#else
#error "KW must be 1, 2, 4, 6 or 8"
#endif
#if KW == 6
#define ROW_TAIL
typedef float4 tail_t;
#define load_tail(p) vload4(0, (p) + 8)
#define store_tail(v, out) vstore4(v, 0, (out) + 8)
#endif
#endif

// A point's first tap (stored-array coordinates) and its weights; (ix, fx) ... are integer bin
// and fraction per axis. Returns the band weight: 0 beyond the volume's band, where the first
// tap is (0, 0, 0) (valid bins, so a caller may load from them unconditionally) and the
// weights are not set.
inline float prepare_point(int4 origin, int4 nyq, int ix, float fx, int iy, float fy, int iz, float fz, int4* tap0,
                           float* wx, float* wy, float* wz, float* conj_sign) {
  *tap0 = (int4)(0, 0, 0, 0);
  float band = band_weight(ix, fx, nyq.x) * band_weight(iy, fy, nyq.y) * band_weight(iz, fz, nyq.z);
  if (band == 0.0f) return 0.0f;
  // Hermitian symmetry: only kx >= 0 is stored; G(-k) = conj(G(k)).
  *conj_sign = 1.0f;
  if ((float)ix + fx < 0.0f) {
    *conj_sign = -1.0f;
    mirror(&ix, &fx);
    mirror(&iy, &fy);
    mirror(&iz, &fz);
  }
  int bx = first_tap(ix, fx), by = first_tap(iy, fy), bz = first_tap(iz, fz);
  for (int t = 0; t < KW; ++t) {
    wx[t] = tap_weight((float)(ix - bx - t) + fx);
    wy[t] = tap_weight((float)(iy - by - t) + fy);
    wz[t] = tap_weight((float)(iz - bz - t) + fz);
  }
  *tap0 = (int4)(bx + origin.x, by + origin.y, bz + origin.z, 0);
#ifdef OWN_ROWS
  // A partitioned spectrum: this part computes only the points whose first tap row it owns,
  // [origin.w, nyq.w); the others are the other parts' and come out 0 here.
  if (tap0->y < origin.w || tap0->y >= nyq.w) {
    *tap0 = (int4)(0, 0, 0, 0);
    return 0.0f;
  }
#endif
  return band;
}

inline int tap_index(int4 tap0, int4 ext) { return tap0.x + ext.x * (tap0.y + ext.y * tap0.z); }

#ifndef PRECISION_INT16
// The x weights applied to the (re, im) lanes of a point's weighted row sum.
inline float2 apply_x_weights(float* lanes, const float* wx) {
  float2 acc = (float2)(0.0f, 0.0f);
  for (int a = 0; a < KW; ++a) acc += wx[a] * (float2)(lanes[2 * a], lanes[2 * a + 1]);
  return acc;
}
#endif

#ifndef PRECISION_INT16
// Σ_b w[b] · (row b of KW x-taps, `step` floats apart from the one before), the taps as the
// lanes of one vector (and KW = 6's tail).
typedef struct {
  row_t head;
#ifdef ROW_TAIL
  tail_t tail;
#endif
} rows_t;
inline rows_t zero_rows(void) {
  rows_t r;
  r.head = (row_t)(0.0f);
#ifdef ROW_TAIL
  r.tail = (tail_t)(0.0f);
#endif
  return r;
}
inline rows_t weighted_rows(__global const float* first, int step, const float* w) {
  rows_t r = zero_rows();
  for (int b = 0; b < KW; ++b) {
    __global const float* row = first + b * step;
    r.head += w[b] * load_row(row);
#ifdef ROW_TAIL
    r.tail += w[b] * load_tail(row);
#endif
  }
  return r;
}
// The x weights applied to a weighted row sum.
inline float2 x_weighted(rows_t r, const float* wx) {
  float lanes[2 * KW];
  store_row(r.head, lanes);
#ifdef ROW_TAIL
  store_tail(r.tail, lanes);
#endif
  return apply_x_weights(lanes, wx);
}
#endif

// Interpolated spectrum at one point.
inline float2 sample_point(__global const spec_t* restrict spec, __global const float* restrict scales, int4 nblk,
                           int4 ext, int4 origin, int4 nyq, int ix, float fx, int iy, float fy, int iz, float fz) {
  int4 tap0;
  float wx[KW], wy[KW], wz[KW], conj_sign;
  float band = prepare_point(origin, nyq, ix, fx, iy, fy, iz, fz, &tap0, wx, wy, wz, &conj_sign);
  if (band == 0.0f) return (float2)(0.0f, 0.0f);
  int base = tap_index(tap0, ext);
#ifdef PRECISION_INT16
  int gx = tap0.x, gy = tap0.y, gz = tap0.z;
  float2 acc = (float2)(0.0f, 0.0f);
#if QBX >= KW && QBY >= KW && QBZ >= KW
  // Blocks at least as wide as the kernel: a point's taps touch at most 2 blocks per axis,
  // so its 8 candidate scales are loaded once and each row picks its two (x split).
  int x0 = gx / QBX, y0 = gy / QBY, z0 = gz / QBZ;
  int x1 = min(x0 + 1, nblk.x - 1), y1 = min(y0 + 1, nblk.y - 1), z1 = min(z0 + 1, nblk.z - 1);
  int xsplit = (x0 + 1) * QBX - gx, ysplit = (y0 + 1) * QBY - gy, zsplit = (z0 + 1) * QBZ - gz;
  float sc[8];
  sc[0] = scales[x0 + nblk.x * (y0 + nblk.y * z0)];
  sc[1] = scales[x1 + nblk.x * (y0 + nblk.y * z0)];
  sc[2] = scales[x0 + nblk.x * (y1 + nblk.y * z0)];
  sc[3] = scales[x1 + nblk.x * (y1 + nblk.y * z0)];
  sc[4] = scales[x0 + nblk.x * (y0 + nblk.y * z1)];
  sc[5] = scales[x1 + nblk.x * (y0 + nblk.y * z1)];
  sc[6] = scales[x0 + nblk.x * (y1 + nblk.y * z1)];
  sc[7] = scales[x1 + nblk.x * (y1 + nblk.y * z1)];
  for (int c = 0; c < KW; ++c) {
    float2 plane = (float2)(0.0f, 0.0f);
    for (int b = 0; b < KW; ++b) {
      __global const spec_t* row = spec + base + ext.x * (b + ext.y * c);
      int si = (c < zsplit ? 0 : 4) + (b < ysplit ? 0 : 2);
      float s0 = sc[si], s1 = sc[si + 1];
      float2 line = (float2)(0.0f, 0.0f);
      for (int a = 0; a < KW; ++a) line += (wx[a] * (a < xsplit ? s0 : s1)) * convert_float2(row[a]);
      plane += wy[b] * line;
    }
    acc += wz[c] * plane;
  }
#else
  int xb[KW], yb[KW], zb[KW];
  for (int t = 0; t < KW; ++t) {
    xb[t] = (gx + t) / QBX;
    yb[t] = (gy + t) / QBY;
    zb[t] = (gz + t) / QBZ;
  }
  for (int c = 0; c < KW; ++c) {
    float2 plane = (float2)(0.0f, 0.0f);
    for (int b = 0; b < KW; ++b) {
      __global const spec_t* row = spec + base + ext.x * (b + ext.y * c);
      float2 line = (float2)(0.0f, 0.0f);
      __global const float* srow = scales + nblk.x * (yb[b] + nblk.y * zb[c]);
      for (int a = 0; a < KW; ++a) line += (wx[a] * srow[xb[a]]) * convert_float2(row[a]);
      plane += wy[b] * line;
    }
    acc += wz[c] * plane;
  }
#endif
#else
  // float32: the separable sum in the order z, y, then x. A row of KW bins (re, im
  // interleaved) is one vector load and one multiply-add per (y, z) tap; the x weights are
  // applied once, to the KW (re, im) pairs of the weighted row sum.
  __global const float* corner = (__global const float*)(spec + base);
  const int row_step = 2 * ext.x, plane_step = 2 * ext.x * ext.y;
  rows_t acc_rows = zero_rows();
  for (int c = 0; c < KW; ++c) {
    rows_t plane = weighted_rows(corner + c * plane_step, row_step, wy);
    acc_rows.head += wz[c] * plane.head;
#ifdef ROW_TAIL
    acc_rows.tail += wz[c] * plane.tail;
#endif
  }
  float2 acc = x_weighted(acc_rows, wx);
#endif
  acc.y *= conj_sign;
  return band * acc;
}

// Row n of the half-plane grid as a signed frequency (-M/2 .. M/2 - 1).
inline int signed_row(int n, int M) { return n < M / 2 ? n : n - M; }
// On the image grid's Nyquist row/column one bin stands for both +M/2 and -M/2: the points
// that grid index k (a column m, or a signed row) sums.
inline int grid_copies(int k, int M) { return k == M / 2 || k == -M / 2 ? 2 : 1; }

// Slice point (m, n) with the Nyquist sums, one point at a time.
inline float2 slice_value(__global const spec_t* restrict spec, int4 ext, int4 origin, int4 nyq, int M,
                          __global const int4* restrict col_bin, __global const float4* restrict col_frac,
                          __global const int4* restrict row_bin, __global const float4* restrict row_frac,
                          __global const float2* restrict col_phase, __global const float2* restrict row_phase,
                          __global const float* restrict scales, int4 nblk, int m, int n) {
  int ns = signed_row(n, M);
  int m_count = grid_copies(m, M), n_count = grid_copies(ns, M);
  float2 total = (float2)(0.0f, 0.0f);
  for (int vm = 0; vm < m_count; ++vm) {
    int mm = vm == 0 ? m : -m;
    for (int vn = 0; vn < n_count; ++vn) {
      int nn = vn == 0 ? ns : -ns;
      int4 cb = col_bin[mm + M / 2], rb = row_bin[nn + M / 2];
      float4 cf = col_frac[mm + M / 2], rf = row_frac[nn + M / 2];
      int ix = cb.x + rb.x, iy = cb.y + rb.y, iz = cb.z + rb.z;
      float fx = cf.x + rf.x, fy = cf.y + rf.y, fz = cf.z + rf.z;
      carry(&ix, &fx);
      carry(&iy, &fy);
      carry(&iz, &fz);
      float2 g = sample_point(spec, scales, nblk, ext, origin, nyq, ix, fx, iy, fy, iz, fz);
      total += cmul(g, cmul(col_phase[mm + M / 2], row_phase[nn + M / 2]));
    }
  }
  return total;
}

// One work-item per POINTS_PER_ITEM consecutive rows n of one column m of the (M/2+1) × M
// half-plane that a complex-to-real inverse FFT consumes. Tables are indexed by signed
// frequency + M/2 (length M+1):
//   col_bin/col_frac, row_bin/row_frac: continuous spectrum bin of m·u-step, n·v-step
//   col_phase, row_phase: centring phase (and the overall scale, folded into col_phase)
// The gather is latency-bound (about one new cache line per point, fetched from memory):
// a work-item interleaves the loads of its points, so their misses overlap instead of
// queueing one behind the other. The Nyquist row and column (sums of 2 or 4 points) and the
// int16 storage take the one-point path; both paths sum in the same order.
__kernel void extract_slice(__global const spec_t* restrict spec, int4 ext, int4 origin, int4 nyq, int M,
                            __global const int4* restrict col_bin, __global const float4* restrict col_frac,
                            __global const int4* restrict row_bin, __global const float4* restrict row_frac,
                            __global const float2* restrict col_phase, __global const float2* restrict row_phase,
                            __global float2* restrict out, __global const float* restrict scales, int4 nblk) {
  int m = get_global_id(0);
  int n0 = get_global_id(1) * POINTS_PER_ITEM;
  int mh = M / 2 + 1;
  if (m >= mh || n0 >= M) return;
#ifndef PRECISION_INT16
  bool nyquist = m == M / 2 || (n0 <= M / 2 && M / 2 < n0 + POINTS_PER_ITEM);
  if (!nyquist && n0 + POINTS_PER_ITEM <= M) {
    int4 cb = col_bin[m + M / 2];
    float4 cf = col_frac[m + M / 2];
    float2 cph = col_phase[m + M / 2];
    int base[POINTS_PER_ITEM];
    int4 tap0;
    float wx[POINTS_PER_ITEM][KW], wy[POINTS_PER_ITEM][KW], wz[POINTS_PER_ITEM][KW];
    float band[POINTS_PER_ITEM], conj_sign[POINTS_PER_ITEM];
    for (int p = 0; p < POINTS_PER_ITEM; ++p) {
      int n = n0 + p, ns = signed_row(n, M);
      int4 rb = row_bin[ns + M / 2];
      float4 rf = row_frac[ns + M / 2];
      int ix = cb.x + rb.x, iy = cb.y + rb.y, iz = cb.z + rb.z;
      float fx = cf.x + rf.x, fy = cf.y + rf.y, fz = cf.z + rf.z;
      carry(&ix, &fx);
      carry(&iy, &fy);
      carry(&iz, &fz);
      band[p] = prepare_point(origin, nyq, ix, fx, iy, fy, iz, fz, &tap0, wx[p], wy[p], wz[p], &conj_sign[p]);
      base[p] = tap_index(tap0, ext);
      if (band[p] == 0.0f)
        for (int t = 0; t < KW; ++t) wy[p][t] = wz[p][t] = 0.0f;
    }
    // No point of the strip is in the band (the grid's corners beyond the volume's band) or,
    // in a partitioned spectrum, this part's: its values are exactly 0 and its KW² row
    // loads of (cached) bin 0 would cost as much arithmetic as real points.
    bool any = false;
    for (int p = 0; p < POINTS_PER_ITEM; ++p) any = any || band[p] != 0.0f;
    if (!any) {
      for (int p = 0; p < POINTS_PER_ITEM; ++p) out[(n0 + p) * mh + m] = (float2)(0.0f, 0.0f);
      return;
    }
    const int row_step = 2 * ext.x, plane_step = 2 * ext.x * ext.y;
    row_t acc_row[POINTS_PER_ITEM];
#ifdef ROW_TAIL
    tail_t acc_tail[POINTS_PER_ITEM];
#endif
    for (int p = 0; p < POINTS_PER_ITEM; ++p) {
      acc_row[p] = (row_t)(0.0f);
#ifdef ROW_TAIL
      acc_tail[p] = (tail_t)(0.0f);
#endif
    }
    for (int c = 0; c < KW; ++c) {
      row_t plane[POINTS_PER_ITEM];
#ifdef ROW_TAIL
      tail_t plane_tail[POINTS_PER_ITEM];
#endif
      for (int p = 0; p < POINTS_PER_ITEM; ++p) {
        plane[p] = (row_t)(0.0f);
#ifdef ROW_TAIL
        plane_tail[p] = (tail_t)(0.0f);
#endif
      }
      for (int b = 0; b < KW; ++b)
        for (int p = 0; p < POINTS_PER_ITEM; ++p) {
          __global const float* row = (__global const float*)(spec + base[p]) + (b * row_step + c * plane_step);
          plane[p] += wy[p][b] * load_row(row);
#ifdef ROW_TAIL
          plane_tail[p] += wy[p][b] * load_tail(row);
#endif
        }
      for (int p = 0; p < POINTS_PER_ITEM; ++p) {
        acc_row[p] += wz[p][c] * plane[p];
#ifdef ROW_TAIL
        acc_tail[p] += wz[p][c] * plane_tail[p];
#endif
      }
    }
    for (int p = 0; p < POINTS_PER_ITEM; ++p) {
      int n = n0 + p, ns = signed_row(n, M);
      float2 g = (float2)(0.0f, 0.0f);
      if (band[p] != 0.0f) {
        float lanes[2 * KW];
        store_row(acc_row[p], lanes);
#ifdef ROW_TAIL
        store_tail(acc_tail[p], lanes);
#endif
        g = apply_x_weights(lanes, wx[p]);
        g.y *= conj_sign[p];
        g = band[p] * g;
      }
      float2 total = (float2)(0.0f, 0.0f);
      total += cmul(g, cmul(cph, row_phase[ns + M / 2]));
      out[n * mh + m] = total;
    }
    return;
  }
#endif
  for (int p = 0; p < POINTS_PER_ITEM && n0 + p < M; ++p)
    out[(n0 + p) * mh + m] = slice_value(spec, ext, origin, nyq, M, col_bin, col_frac, row_bin, row_frac, col_phase,
                                         row_phase, scales, nblk, m, n0 + p);
}

#ifndef PRECISION_INT16
// A plane that holds the z or the y axis, its rows moving along that axis only and its columns
// not at all: every view with θ = 90° (the CT gantry's orbit about the patient's axis, the
// lateral and frontal views: rows along z, columns in x-y) and the axial views SI, IS (rows
// along y, columns along x). The stencil then separates: a point's taps on the line axis L
// (z or y) depend on its row n alone, its taps on x and the other axis Q on its column m alone.
// Three kernels replace extract_slice:
//   slice_line_sums    each column's KW × KW (x, Q) stencil summed at every stored L: a line
//                      per column, and the column's band weight and fold sign;
//   slice_line_weights each row's L taps: first tap, band and weights, unfolded and folded;
//   slice_from_lines   each point: KW taps of its column's line.
// That is KW² row loads per (column, stored L) plus KW per point, instead of KW² row loads
// and all three axes' weights per point (the slice grid has about twice the stored L per
// column). The host (slice.cpp) takes this path only when the tables hold exact zeros where
// the plane has none, so every decision (band, fold, first tap) is the one extract_slice
// makes on the same floats; only the order of the sums differs (L last).
//
// Transposed (`transposed` = 1): the roles of columns and rows swap, for a plane whose columns
// move along y only and whose rows move in x-z (θ any at φ = 0 or 180°, e.g. a lateral view
// tilted cranio-caudally): lines per row along y, the stencil in (x, z) from the row, the y taps
// from the column. The host then passes the row tables where the column tables go and back.
//
// line_axis: 1 (y) or 2 (z). Lines: (M/2 + 1) columns m = 0 .. M/2 and one more for m = -M/2
// (the Nyquist column's mirror), or transposed M + 1 rows n = -M/2 .. M/2 (line n + M/2); each
// `len` = the stored extent along L; LINE_CHUNK per work-item.
#define LINE_CHUNK 16
inline int axis_of(int4 v, int a) { return a == 1 ? v.y : v.z; }
inline float axis_off(float4 v, int a) { return a == 1 ? v.y : v.z; }

__kernel void slice_line_sums(__global const float2* restrict spec, int4 ext, int4 origin, int4 nyq, int M,
                              __global const int4* restrict col_bin, __global const float4* restrict col_frac,
                              __global float2* restrict lines, __global float2* restrict line_info, int line_axis,
                              int transposed) {
  const int q = 3 - line_axis;  // the stencil's axis besides x
  const int len = axis_of(ext, line_axis);
  int j = (int)get_global_id(0);
  int s0 = (int)get_global_id(1) * LINE_CHUNK;
  int mh = M / 2 + 1;
  if (j >= (transposed ? M + 1 : mh + 1) || s0 >= len) return;
  const int t = transposed ? j : (j < mh ? j : -M / 2) + M / 2;  // its table entry
  int s1 = min(s0 + LINE_CHUNK, len);
  __global float2* line = lines + j * len;
  int4 cb = col_bin[t];
  float4 cf = col_frac[t];
  int ix = cb.x, iq = axis_of(cb, q);
  float fx = cf.x, fq = axis_off(cf, q);
  float band = band_weight(ix, fx, nyq.x) * band_weight(iq, fq, axis_of(nyq, q));
  bool fold = (float)ix + fx < 0.0f;
  if (fold) {  // the Hermitian fold, as prepare_point (L mirrors per row: slice_line_weights)
    mirror(&ix, &fx);
    mirror(&iq, &fq);
  }
  int bx = first_tap(ix, fx), bq = first_tap(iq, fq);
#ifdef OWN_ROWS
  // A partitioned spectrum (by stored rows y): with lines along z the column's points are
  // this part's when their first tap row is (prepare_point's test); along y, per row
  // (slice_line_weights).
  if (q == 1 && (bq + origin.y < origin.w || bq + origin.y >= nyq.w)) band = 0.0f;
#endif
  if (s0 == 0) line_info[j] = (float2)(band, fold ? -1.0f : 1.0f);
  // Out of the band in x or Q (or another part's): slice_from_lines reads nothing of the line.
  if (band == 0.0f) return;
  float wx[KW], wq[KW];
  for (int t = 0; t < KW; ++t) {
    wx[t] = tap_weight((float)(ix - bx - t) + fx);
    wq[t] = tap_weight((float)(iq - bq - t) + fq);
  }
  const int row_step = 2 * ext.x, plane_step = 2 * ext.x * ext.y;
  const int q_step = q == 1 ? row_step : plane_step, s_step = line_axis == 1 ? row_step : plane_step;
  __global const float* corner = (__global const float*)spec + 2 * (bx + origin.x) + q_step * (bq + axis_of(origin, q));
  for (int s = s0; s < s1; ++s) line[s] = x_weighted(weighted_rows(corner + s * s_step, q_step, wq), wx);
}

// Row i = n + M/2 (n = -M/2 .. M/2; transposed: column m), unfolded (v = 0) and folded (v = 1): its band weight on L
// (line_band[v·(M+1) + i]), its first tap in the line (stored L; line_first[i].x / .y) and its
// KW weights (line_weights[(v·(M+1) + i)·KW + c]).
__kernel void slice_line_weights(int4 origin, int4 nyq, int M, __global const int4* restrict row_bin,
                                 __global const float4* restrict row_frac, __global int2* restrict line_first,
                                 __global float* restrict line_band, __global float* restrict line_weights,
                                 int line_axis) {
  int i = (int)get_global_id(0);
  if (i > M) return;
  // The point's coordinate on L is the column's (exactly 0 here) plus the row's, as in extract_slice
  // (transposed: the row's 0 plus the column's, the host passing the column tables here).
  int il = 0 + axis_of(row_bin[i], line_axis);
  float fl = 0.0f + axis_off(row_frac[i], line_axis);
  carry(&il, &fl);
  const float band = band_weight(il, fl, axis_of(nyq, line_axis));
  const int org = axis_of(origin, line_axis);
  int first[2];
  for (int v = 0; v < 2; ++v) {
    int jl = il;
    float gl = fl;
    if (v == 1) mirror(&jl, &gl);
    int bl = first_tap(jl, gl);
    first[v] = bl + org;
    float b = band;
#ifdef OWN_ROWS
    // Lines along y: the point is this part's when its first tap row is (prepare_point's test).
    if (line_axis == 1 && (first[v] < origin.w || first[v] >= nyq.w)) b = 0.0f;
#endif
    line_band[v * (M + 1) + i] = b;
    for (int c = 0; c < KW; ++c) line_weights[(v * (M + 1) + i) * KW + c] = tap_weight((float)(jl - bl - c) + gl);
  }
  line_first[i] = (int2)(first[0], first[1]);
}

// Slice point (m, n) from the lines (each `len` long), with the Nyquist sums of slice_value.
__kernel void slice_from_lines(__global const float2* restrict lines, int len, int M,
                               __global const float2* restrict line_info, __global const int2* restrict line_first,
                               __global const float* restrict line_band, __global const float* restrict line_weights,
                               __global const float2* restrict col_phase, __global const float2* restrict row_phase,
                               __global float2* restrict out, int transposed) {
  int m = (int)get_global_id(0), n = (int)get_global_id(1);
  int mh = M / 2 + 1;
  if (m >= mh || n >= M) return;
  int ns = signed_row(n, M);
  int m_count = grid_copies(m, M), n_count = grid_copies(ns, M);
  float2 total = (float2)(0.0f, 0.0f);
  for (int vm = 0; vm < m_count; ++vm) {
    int mm = vm == 0 ? m : -m;
    for (int vn = 0; vn < n_count; ++vn) {
      int nn = vn == 0 ? ns : -ns;
      // The line (of the column; transposed, of the row) and the other index's taps.
      int j = transposed ? nn + M / 2 : (mm >= 0 ? mm : mh);  // -M/2: the extra line
      int i = transposed ? mm + M / 2 : nn + M / 2;
      float2 info = line_info[j];
      __global const float2* line = lines + j * len;
      int v = info.y < 0.0f ? 1 : 0;
      float band = info.x * line_band[v * (M + 1) + i];
      float2 g = (float2)(0.0f, 0.0f);
      if (band != 0.0f) {
        int2 first = line_first[i];
        __global const float2* taps = line + (v ? first.y : first.x);
        __global const float* w = line_weights + (v * (M + 1) + i) * KW;
        float2 acc = (float2)(0.0f, 0.0f);
        for (int c = 0; c < KW; ++c) acc += w[c] * taps[c];
        acc.y *= info.y;
        g = band * acc;
      }
      total += cmul(g, cmul(col_phase[mm + M / 2], row_phase[nn + M / 2]));
    }
  }
  out[n * mh + m] = total;
}
#endif
