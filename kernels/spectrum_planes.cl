// Helpers between the slice's Hermitian half-plane and the full complex planes the
// Fourier-wavelet transform works on.

// full[n][m] for m in [0, M): the stored half for m <= M/2, and conjugate symmetry
// X(-m, -n) = conj X(m, n) (the projection is real) for the rest.
__kernel void expand_hermitian(__global const float2* restrict half_plane, int M, __global float2* restrict full) {
  int m = get_global_id(0);
  int n = get_global_id(1);
  if (m >= M || n >= M) return;
  int mh = M / 2 + 1;
  float2 v;
  if (m < mh) {
    v = half_plane[n * mh + m];
  } else {
    int nn = n == 0 ? 0 : M - n;
    float2 w = half_plane[nn * mh + (M - m)];
    v = (float2)(w.x, -w.y);
  }
  full[n * M + m] = v;
}
