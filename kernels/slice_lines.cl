// Slice extraction, the line path: the third part of the program "slice_extract.cl" (after
// slice_shared.cl, whose header lists the build options, and slice_extract.cl, the general
// path). float32 spectra only (the host creates these kernels for float32 spectra alone).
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

__kernel void slice_line_sums(__global const float2* restrict spec, int4 ext, int4 origin, int4 nyq, int2 own_rows,
                              int M, __global const int4* restrict col_bin, __global const float4* restrict col_frac,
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
  // Rows owned (a partition's slab of stored rows y): with lines along z the column's points
  // are this part's when their first tap row is (prepare_point's test); along y, per row
  // (slice_line_weights).
  if (q == 1 && (bq + origin.y < own_rows.x || bq + origin.y >= own_rows.y)) band = 0.0f;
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
__kernel void slice_line_weights(int4 origin, int4 nyq, int2 own_rows, int M, __global const int4* restrict row_bin,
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
    // Lines along y: the point is this part's when its first tap row is (prepare_point's test).
    if (line_axis == 1 && (first[v] < own_rows.x || first[v] >= own_rows.y)) b = 0.0f;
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
