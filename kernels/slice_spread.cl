// The transpose of slice extraction (the adjoint of kernels/slice_extract.cl), after
// slice_shared.cl in the program "slice_spread.cl": every slice point's adjoint value is spread
// back onto the KW³ spectrum bins it was interpolated from, with the same taps.
//
// It is written as a gather, so that it is deterministic and needs no float atomics: one
// work-item owns one stored column along the axis `axis` (the plane normal's largest
// component in bins, so the column crosses the plane once, within a few bins), finds the slice
// points whose stencil holds the column, adds their shares to a private run of the column's
// bins, and adds that run to the accumulator. No two work-items write one bin, and each sums
// its points in a fixed order.
//
// A point (mm, nn) of the plane sits at q = mm·bu + nn·bv bins. Its stencil holds bin k along
// an axis when floor(q) ∈ [k - KW/2, k + KW/2 - 1] (nearest: round(q) = k), i.e. when q lies
// in [k - L, k - L + KW) with L = KW/2 (nearest: 1/2). The points whose stencil holds a column
// (k1, k2) of the two other axes lie in a parallelogram of (mm, nn), found from the plane's
// linear model (float, with a margin); each candidate is then checked with the forward's
// own arithmetic (table sums, carry, Hermitian mirror, first tap), so the taps and weights are
// exactly those the forward used.
//
// The points the forward evaluates are mm ∈ [0, M/2] and -M/2 (the Nyquist column's copy),
// nn ∈ [-M/2, M/2] (+M/2 the Nyquist row's copy); point (mm, nn) feeds slice value
// (|mm|, nn == M/2 ? -M/2 : nn). A point whose kx < 0 reads the mirrored stencil of -q and
// takes the conjugate: at a plane position p, the candidates are the point p itself
// (unmirrored) and the point -p (mirrored).

// Bins of a column a work-item holds: the plane's crossing ± the stencils (within 1.5·KW + 1).
#define RUN (3 * KW + 6)
// The candidates' margin, in bins: the plane's linear model in float (pm·bu + pn·bv with |pm|,
// |pn| ≤ M/2 ≤ 8192 and |bu|, |bv| ≤ 1 + pad ≤ 3 bins per point) is within
// 2 · 8192 · 3 · 2^-24 ≈ 3e-3 bins of the tables' sums (double, split into bin and float
// fraction); the exact check of the first taps decides the rest.
#define kMargin 5e-3f

inline float cube_low(int k) { return KW == 1 ? (float)k - 0.5f : (float)(k - KW / 2); }
inline bool evaluated(int mm, int nn, int M) {
  return (mm >= 0 || mm == -M / 2) && mm <= M / 2 && nn >= -M / 2 && nn <= M / 2;
}

// Index of evaluated point (mm, nn) in the per-point records: rows mm (0 .. M/2, and M/2 + 1 for
// mm = -M/2), columns nn + M/2, so that the run of nn a column's work-item scans per mm is
// contiguous.
inline int point_index(int mm, int nn, int M) { return (mm >= 0 ? mm : M / 2 + 1) * (M + 1) + (nn + M / 2); }

// Pass 1, one work-item per evaluated point: what the forward computes for it (its first taps
// after the Hermitian mirror, its KW weights per axis, prepare_point's arithmetic), and its
// adjoint value u = band · conj(phase) · t (conjugated again when mirrored). first.w: bit 0
// set when the point has a share (band > 0), bit 1 when it is mirrored.
__kernel void spread_points(int M, int4 nyq, __global const int4* restrict col_bin,
                            __global const float4* restrict col_frac, __global const int4* restrict row_bin,
                            __global const float4* restrict row_frac, __global const float2* restrict col_phase,
                            __global const float2* restrict row_phase, __global const float2* restrict adj,
                            __global int4* restrict first, __global float2* restrict value,
                            __global float* restrict weights) {
  const int mi = get_global_id(0), ni = get_global_id(1);
  if (mi > M / 2 + 1 || ni > M) return;
  const int mm = mi <= M / 2 ? mi : -M / 2, nn = ni - M / 2;
  const int id = point_index(mm, nn, M);
  int ib[3];
  float fb[3];
  point_bins(col_bin[mm + M / 2], col_frac[mm + M / 2], row_bin[nn + M / 2], row_frac[nn + M / 2], &ib[0], &fb[0],
             &ib[1], &fb[1], &ib[2], &fb[2]);
  const bool mirrored = (float)ib[0] + fb[0] < 0.0f;
  const float band =
      band_weight(ib[0], fb[0], nyq.x) * band_weight(ib[1], fb[1], nyq.y) * band_weight(ib[2], fb[2], nyq.z);
  if (band == 0.0f) {
    first[id] = (int4)(0, 0, 0, 0);
    return;
  }
  if (mirrored)
    for (int a = 0; a < 3; ++a) mirror(&ib[a], &fb[a]);
  int ft[3];
  for (int a = 0; a < 3; ++a) {
    ft[a] = first_tap(ib[a], fb[a]);
    for (int t = 0; t < KW; ++t) weights[(id * 3 + a) * KW + t] = tap_weight((float)(ib[a] - ft[a] - t) + fb[a]);
  }
  first[id] = (int4)(ft[0], ft[1], ft[2], 1 | (mirrored ? 2 : 0));
  const int m = mm < 0 ? M / 2 : mm;  // mm < 0 only for -M/2 (and no abs: Oclgrind lacks llvm.abs)
  const int ns = nn == M / 2 ? -M / 2 : nn;
  const int row = ns < 0 ? ns + M : ns;
  const float2 t = adj[row * (M / 2 + 1) + m];
  // forward: value += (col_phase · row_phase) · band · [conj](Σ w G); its transpose takes the
  // conjugate phase, and the conjugate again for a mirrored point.
  const float2 ph = cmul(col_phase[mm + M / 2], row_phase[nn + M / 2]);
  float2 u = band * cmul(t, (float2)(ph.x, -ph.y));
  if (mirrored) u.y = -u.y;
  value[id] = u;
}

// Point (mm, nn)'s share, when its stencil holds column (k1, k2) of axes a1, a2 and it is of
// the kind asked for (mirrored or not), added to run[] (bin ka_lo + i at run[i]) along `axis`.
inline void add_point(int id, int axis, int a1, int a2, int k1, int k2, int ka_lo, int want,
                      __global const int4* restrict first, __global const float2* restrict value,
                      __global const float* restrict weights, float2* run, int* bad) {
  const int4 f = first[id];
  if (f.w != want) return;
  const int ft[3] = {f.x, f.y, f.z};
  const int o1 = k1 - ft[a1], o2 = k2 - ft[a2];
  if (o1 < 0 || o1 >= KW || o2 < 0 || o2 >= KW) return;
  const float2 u = (weights[(id * 3 + a1) * KW + o1] * weights[(id * 3 + a2) * KW + o2]) * value[id];
  const int i0 = ft[axis] - ka_lo;
  if (i0 < 0 || i0 + KW > RUN) {
    *bad = 1;  // outside the run: cannot happen for a plane of this normal (reported, never dropped silently)
    return;
  }
  __global const float* wa = weights + (id * 3 + axis) * KW;
  for (int t = 0; t < KW; ++t) run[i0 + t] += wa[t] * u;
}

// One work-item per stored (a1, a2) column of the axis `axis`. bu, bv: bins per unit mm and
// nn; inv: the inverse of [[bu_a1, bv_a1], [bu_a2, bv_a2]] row by row (mm = inv.x·q1 + inv.y·q2,
// nn = inv.z·q1 + inv.w·q2 for the plane point over (q1, q2)); normal: bu × bv. `bad` is set
// when a share fell outside a work-item's run (a bug, which the caller reports).
__kernel void spread_slice(__global float2* restrict acc, int4 ext, int4 origin, int M, float4 bu, float4 bv,
                           float4 inv, float4 normal, int axis, __global const int4* restrict first,
                           __global const float2* restrict value, __global const float* restrict weights,
                           __global int* restrict bad) {
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
  const int e[3] = {ext.x, ext.y, ext.z}, o[3] = {origin.x, origin.y, origin.z};
  const float nv[3] = {normal.x, normal.y, normal.z};
  const float bu_a[3] = {bu.x, bu.y, bu.z}, bv_a[3] = {bv.x, bv.y, bv.z};
  const int s1 = get_global_id(0), s2 = get_global_id(1);
  if (s1 >= e[a1] || s2 >= e[a2]) return;
  const int k1 = s1 - o[a1], k2 = s2 - o[a2];
  const float lo1 = cube_low(k1), lo2 = cube_low(k2), h = 0.5f * (float)KW;
  // The plane's crossing of the column's centre, and the run of bins around it.
  const float ka0 = -(nv[a1] * (lo1 + h) + nv[a2] * (lo2 + h)) / nv[axis];
  const int ka_lo = (int)floor(ka0) - (RUN / 2);
  // The plane positions over the square [lo1, lo1 + KW) × [lo2, lo2 + KW): a parallelogram.
  const float m_mid = inv.x * (lo1 + h) + inv.y * (lo2 + h);
  const float m_half = (h + kMargin) * (fabs(inv.x) + fabs(inv.y));
  const int m_lo = max((int)ceil(m_mid - m_half), -M / 2), m_hi = min((int)floor(m_mid + m_half), M / 2);
  float2 run[RUN];
  for (int i = 0; i < RUN; ++i) run[i] = (float2)(0.0f, 0.0f);
  int fault = 0;
  bool any = false;
  for (int pm = m_lo; pm <= m_hi; ++pm) {
    // nn from the two slabs lo_i ≤ pm·bu_i + nn·bv_i < lo_i + KW (i = a1, a2).
    float n_lo = -(float)(M / 2), n_hi = (float)(M / 2);
    bool empty = false;
    for (int j = 0; j < 2; ++j) {
      const int i = j == 0 ? a1 : a2;
      const float lo = j == 0 ? lo1 : lo2;
      const float base = (float)pm * bu_a[i];
      if (fabs(bv_a[i]) < 1e-6f) {  // constant along nn within 1e-6 · M/2 bins
        const float slack = kMargin + 1e-6f * (float)(M / 2);
        if (base < lo - slack || base > lo + (float)KW + slack) empty = true;
        continue;
      }
      const float x = (lo - kMargin - base) / bv_a[i], y = (lo + (float)KW + kMargin - base) / bv_a[i];
      n_lo = fmax(n_lo, fmin(x, y));
      n_hi = fmin(n_hi, fmax(x, y));
    }
    if (empty) continue;
    const int pn_lo = max((int)ceil(n_lo), -M / 2), pn_hi = min((int)floor(n_hi), M / 2);
    for (int pn = pn_lo; pn <= pn_hi; ++pn) {
      any = true;
      if (evaluated(pm, pn, M))
        add_point(point_index(pm, pn, M), axis, a1, a2, k1, k2, ka_lo, 1, first, value, weights, run, &fault);
      if (evaluated(-pm, -pn, M))
        add_point(point_index(-pm, -pn, M), axis, a1, a2, k1, k2, ka_lo, 3, first, value, weights, run, &fault);
    }
  }
  if (fault) *bad = 1;
  if (!any) return;
  const int stride[3] = {1, e[0], e[0] * e[1]};
  const int base = s1 * stride[a1] + s2 * stride[a2];
  for (int i = 0; i < RUN; ++i) {
    const int sa = ka_lo + i + o[axis];
    const bool share = run[i].x != 0.0f || run[i].y != 0.0f;
    if (sa < 0 || sa >= e[axis]) {
      if (share) *bad = 1;  // the forward reads no bin beyond the stored array
      continue;
    }
    if (share) acc[base + sa * stride[axis]] += run[i];
  }
}
