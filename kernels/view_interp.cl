// Algorithm 3, step 1: the level-M approximation coefficients of a view as a weighted
// sum of precomputed stack nodes C^M(θi, φj) (bilinear: 4 nodes, Catmull-Rom: 16).
//
// stack: nodes × n × n complex (float2), node-major, each row-major [k][l] in DFT order.
// node[q], weight[q], q < count: which nodes and their weights (the host finds the cell).
// flags[q]: bit 0 = mirror columns (l → −l), bit 1 = mirror rows (k → −k). A mirrored
//   node stands for the view whose u (bit 0) or v (bit 1) is reversed (docs/contract.md's
//   identity image(π−θ, φ+π)[r][c] = image(θ, φ)[r][W−1−c]): the image reflected about
//   its centre, i.e. the index flip plus the centring phase exp(−2πi·m·(W−1)/M0)
//   (m the signed frequency, M0 the level-0 slice size; col_shift = (W−1)/M0,
//   row_shift = (H−1)/M0).
// out: n × n complex.

__kernel void view_interp(__global const float2* restrict stack, int n, int count, int16 node, float16 weight,
                          int16 flags, float col_shift, float row_shift, __global float2* restrict out) {
  const int l = get_global_id(0), k = get_global_id(1);
  if (l >= n || k >= n) return;
  const size_t plane = (size_t)n * (size_t)n;
  // The vector arguments read as arrays in place: copying them into private tables per work
  // item cost more than the gather itself on PoCL.
  const int* nodes = (const int*)&node;
  const float* weights = (const float*)&weight;
  const int* fl = (const int*)&flags;
  int any = 0;
  for (int q = 0; q < count; ++q) any |= fl[q];
  float2 acc = (float2)(0.0f, 0.0f);
  if (!any) {  // the whole-sphere stack: a plain weighted sum
    const size_t at = (size_t)k * (size_t)n + (size_t)l;
    for (int q = 0; q < count; ++q) acc += weights[q] * stack[(size_t)nodes[q] * plane + at];
    out[at] = acc;
    return;
  }
  const int ks = k < n / 2 ? k : k - n, ls = l < n / 2 ? l : l - n;  // signed frequencies
  const int kf = k == 0 ? 0 : n - k, lf = l == 0 ? 0 : n - l;        // mirrored indices
  // Centring phases of the mirrors (angle in turns: −m·shift).
  float sc, cc, sr, cr;
  sc = sincos(-2.0f * M_PI_F * (float)ls * col_shift, &cc);
  sr = sincos(-2.0f * M_PI_F * (float)ks * row_shift, &cr);
  float2 pc = (float2)(cc, sc), pr = (float2)(cr, sr);
  // The Nyquist bin (m = −n/2) is its own mirror, and its phase exp(iπ·n·shift) is complex
  // unless n·shift is an integer: that would break the Hermitian symmetry of a real image's
  // spectrum. Its real part is the reflection of the bin's (real-valued) cosine.
  if (ls == -n / 2) pc = (float2)(cos(M_PI_F * (float)n * col_shift), 0.0f);
  if (ks == -n / 2) pr = (float2)(cos(M_PI_F * (float)n * row_shift), 0.0f);
  for (int q = 0; q < count; ++q) {
    const int f = fl[q];
    const int kk = (f & 2) ? kf : k, ll = (f & 1) ? lf : l;
    float2 c = stack[(size_t)nodes[q] * plane + (size_t)kk * (size_t)n + (size_t)ll];
    if (f & 1) c = cmul(c, pc);
    if (f & 2) c = cmul(c, pr);
    acc += weights[q] * c;
  }
  out[(size_t)k * (size_t)n + (size_t)l] = acc;
}

// The mirror view's level-0 slice (build() of a whole-sphere stack): out = in with the
// columns flipped (l → −l) times phase[l], the centring phase of view_interp's flag 1
// (Nyquist column included), tabulated on the host: on PoCL a sincos per work item and
// view_interp's 16-way node tables each cost more than the gather itself.
__kernel void mirror_columns(__global const float2* restrict in, int n, __global const float2* restrict phase,
                             __global float2* restrict out) {
  const int l = get_global_id(0), k = get_global_id(1);
  if (l >= n || k >= n) return;
  const int lf = l == 0 ? 0 : n - l;
  out[(size_t)k * (size_t)n + (size_t)l] = cmul(in[(size_t)k * (size_t)n + (size_t)lf], phase[l]);
}
