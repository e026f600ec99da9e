// Fourier-domain 2-D wavelet transform (paper eqs. 7–12), complex float2 arrays,
// row-major [row][col], unnormalised DFT order. See host/pipeline/wavelet.hpp.
//
// Filter tables are computed in double on the host (exact responses, no truncation) and
// uploaded as float: one float4 per bin holding two complex responses. Separable 2-D
// filters are products of a row-table and a column-table entry, formed here, so the
// tables stay O(rows + cols).
// Work items: dimension 0 = column, dimension 1 = row, one output bin each.

// FWD, one level (eq. 11 with the fold of eq. 7): level j (rows × cols) → level j+1.
// row_f[k], col_f[l] = (conj H̃(k/N), conj G̃(k/N)) of the level-j grid.
__kernel void fwd_level(__global const float2* in, const int rows, const int cols, __global const float4* row_f,
                        __global const float4* col_f, __global float2* approx, __global float2* d1, __global float2* d2,
                        __global float2* d3) {
  const int l = (int)get_global_id(0);
  const int k = (int)get_global_id(1);
  const int hr = rows / 2, hc = cols / 2;
  if (l >= hc || k >= hr) return;
  const float4 c0 = col_f[l], c1 = col_f[l + hc];
  float2 a = (float2)(0.0f), s1 = (float2)(0.0f), s2 = (float2)(0.0f), s3 = (float2)(0.0f);
  for (int b = 0; b < 2; ++b) {
    const int kk = k + b * hr;
    const float4 r = row_f[kk];
    const float2 x0 = in[kk * cols + l], x1 = in[kk * cols + l + hc];
    // Column filtering of this row's two column aliases, then the row filter.
    const float2 xh = cmul(c0.xy, x0) + cmul(c1.xy, x1);
    const float2 xg = cmul(c0.zw, x0) + cmul(c1.zw, x1);
    a += cmul(r.xy, xh);   // (H̃, H̃)
    s1 += cmul(r.xy, xg);  // τ = 1: row H̃, column G̃
    s2 += cmul(r.zw, xh);  // τ = 2: row G̃, column H̃
    s3 += cmul(r.zw, xg);  // τ = 3: row G̃, column G̃
  }
  const int o = k * hc + l;
  approx[o] = 0.25f * a;
  d1[o] = 0.25f * s1;
  d2[o] = 0.25f * s2;
  d3[o] = 0.25f * s3;
}

// FWR, one level (eq. 12 with the tiling of eq. 9): level j+1 → level j (rows × cols).
// row_f[k], col_f[l] = (H(k/N), G(k/N)) of the level-j grid.
__kernel void fwr_level(__global const float2* c_next, __global const float2* d1, __global const float2* d2,
                        __global const float2* d3, const int rows, const int cols, __global const float4* row_f,
                        __global const float4* col_f, __global float2* out) {
  const int l = (int)get_global_id(0);
  const int k = (int)get_global_id(1);
  if (l >= cols || k >= rows) return;
  const int hr = rows / 2, hc = cols / 2;
  const int i = (k < hr ? k : k - hr) * hc + (l < hc ? l : l - hc);
  const float4 r = row_f[k], c = col_f[l];
  const float2 vh = cmul(c.xy, c_next[i]) + cmul(c.zw, d1[i]);  // row H: column H·C + column G·D¹
  const float2 vg = cmul(c.xy, d2[i]) + cmul(c.zw, d3[i]);      // row G: column H·D² + column G·D³
  out[k * cols + l] = cmul(r.xy, vh) + cmul(r.zw, vg);
}

// FWR with all-zero details (Algorithm 2, step 3), without reading any detail buffer.
__kernel void fwr_level_approx(__global const float2* c_next, const int rows, const int cols,
                               __global const float4* row_f, __global const float4* col_f, __global float2* out) {
  const int l = (int)get_global_id(0);
  const int k = (int)get_global_id(1);
  if (l >= cols || k >= rows) return;
  const int hr = rows / 2, hc = cols / 2;
  const int i = (k < hr ? k : k - hr) * hc + (l < hc ? l : l - hc);
  out[k * cols + l] = cmul(row_f[k].xy, cmul(col_f[l].xy, c_next[i]));
}

// Non-pyramidal reconstruction, approximation: out = L_M(ν_r) L_M(ν_c) · tile(C^M), with
// L_M(ν) = Π_{i<M} H(2^i ν) tabulated on the level-0 grid (row_f, col_f). Overwrites out.
__kernel void np_approx(__global const float2* c_top, const int top_rows, const int top_cols, const int rows,
                        const int cols, __global const float2* row_f, __global const float2* col_f,
                        __global float2* out) {
  const int l = (int)get_global_id(0);
  const int k = (int)get_global_id(1);
  if (l >= cols || k >= rows) return;
  const float2 x = c_top[(k % top_rows) * top_cols + l % top_cols];
  out[k * cols + l] = cmul(row_f[k], cmul(col_f[l], x));
}

// Non-pyramidal reconstruction, details of level j: out += Σ_τ F_τ · tile(D^{j,τ}), with
// per-axis tables (L_j(ν), B_j(ν)), B_j(ν) = L_{j−1}(ν) G(2^{j−1} ν), on the level-0 grid:
// τ = 1: L_j ⊗ B_j, τ = 2: B_j ⊗ L_j, τ = 3: B_j ⊗ B_j.
__kernel void np_details(__global const float2* d1, __global const float2* d2, __global const float2* d3,
                         const int lev_rows, const int lev_cols, const int rows, const int cols,
                         __global const float4* row_f, __global const float4* col_f, __global float2* out) {
  const int l = (int)get_global_id(0);
  const int k = (int)get_global_id(1);
  if (l >= cols || k >= rows) return;
  const int i = (k % lev_rows) * lev_cols + l % lev_cols;
  const float4 r = row_f[k], c = col_f[l];
  const float2 v = cmul(r.xy, cmul(c.zw, d1[i])) + cmul(r.zw, cmul(c.xy, d2[i]) + cmul(c.zw, d3[i]));
  out[k * cols + l] += v;
}
