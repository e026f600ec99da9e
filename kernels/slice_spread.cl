// The transpose of slice extraction (the adjoint of kernels/slice_extract.cl), after
// slice_shared.cl in the program "slice_spread.cl": every slice point's adjoint value is spread
// back onto the KW³ spectrum bins it was interpolated from, with the same taps and weights.
//
// Deterministic and without float atomics, in two passes:
//  1. spread_points, one work-item per slice point: the forward's own arithmetic (table sums,
//     carry, Hermitian mirror, first taps, weights) and the point's adjoint value, recorded;
//  2. spread_scatter, one launch per colour class of plane positions: the classes are chosen so
//     that the stencils of one class share no bin, so a launch's work-items add their points'
//     shares with plain read-modify-writes of whole rows of KW bins, and the classes run one
//     after the other in a fixed order.
//
// The points the forward evaluates are mm ∈ [0, M/2] and -M/2 (the Nyquist column's copy),
// nn ∈ [-M/2, M/2] (+M/2 the Nyquist row's copy); point (mm, nn) feeds slice value
// (|mm|, nn == M/2 ? -M/2 : nn). A point whose kx < 0 reads the mirrored stencil of -q and
// takes the conjugate: at plane position p, the points with a stencil there are p itself
// (unmirrored) and -p (mirrored).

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
  bool mirrored;
  const float band = evaluated_point(mm, nn, M, nyq, col_bin, col_frac, row_bin, row_frac, ib, fb, &mirrored);
  if (band == 0.0f) {
    first[id] = (int4)(0, 0, 0, 0);
    return;
  }
  int ft[3];
  for (int a = 0; a < 3; ++a) {
    ft[a] = first_tap(ib[a], fb[a]);
    for (int t = 0; t < KW; ++t) weights[(id * 3 + a) * KW + t] = tap_weight((float)(ib[a] - ft[a] - t) + fb[a]);
  }
  first[id] = (int4)(ft[0], ft[1], ft[2], 1 | (mirrored ? 2 : 0));
  const float2 t = fed_entry(adj, mm, nn, M);
  // forward: value += (col_phase · row_phase) · band · [conj](Σ w G); its transpose takes the
  // conjugate phase, and the conjugate again for a mirrored point.
  const float2 ph = cmul(col_phase[mm + M / 2], row_phase[nn + M / 2]);
  float2 u = band * cmul(t, (float2)(ph.x, -ph.y));
  if (mirrored) u.y = -u.y;
  value[id] = u;
}

// The scatter form, one colour class of plane positions per launch: positions (pm, pn) with
// (pm + M/2, pn + M/2) ≡ (cm, cn) mod (CM, CN), chosen on the host (colour_classes) so that any
// two positions of one class are at least KW + 1 bins apart along some axis, so their stencils share no bin and a
// launch's work-items never write the same bin; the classes run one after the other, so the sums are deterministic. At
// position p a work-item adds the shares of point p (unmirrored) and of point -p (mirrored), one after the other, each
// as KW² vector read-modify-writes of a row of KW bins, the forward's own layout.
inline void scatter_point(__global float2* restrict acc, int4 ext, int4 origin, int id, int want,
                          __global const int4* restrict first, __global const float2* restrict value,
                          __global const float* restrict weights) {
  const int4 f = first[id];
  if (f.w != want) return;
  const float2 u = value[id];
  __global const float* w = weights + id * 3 * KW;
  float lanes[2 * KW];
  for (int a = 0; a < KW; ++a) {
    lanes[2 * a] = w[a] * u.x;
    lanes[2 * a + 1] = w[a] * u.y;
  }
  const row_t xrow = load_private_row(lanes);
  __global float* corner =
      (__global float*)(acc + ((f.x + origin.x) + ext.x * ((f.y + origin.y) + ext.y * (f.z + origin.z))));
  const int row_step = 2 * ext.x, plane_step = 2 * ext.x * ext.y;
  for (int c = 0; c < KW; ++c)
    for (int b = 0; b < KW; ++b) {
      __global float* row = corner + c * plane_step + b * row_step;
      store_global_row(add_weighted(load_row(row), w[2 * KW + c] * w[KW + b], xrow), row);
    }
}

__kernel void spread_scatter(__global float2* restrict acc, int4 ext, int4 origin, int M, int CM, int CN, int cm,
                             int cn, __global const int4* restrict first, __global const float2* restrict value,
                             __global const float* restrict weights) {
  const int pm = cm + CM * (int)get_global_id(0) - M / 2, pn = cn + CN * (int)get_global_id(1) - M / 2;
  if (pm > M / 2 || pn > M / 2) return;
  if (evaluated(pm, pn, M)) scatter_point(acc, ext, origin, point_index(pm, pn, M), 1, first, value, weights);
  if (evaluated(-pm, -pn, M)) scatter_point(acc, ext, origin, point_index(-pm, -pn, M), 3, first, value, weights);
}
