// The pose derivative of slice extraction, after slice_shared.cl in the program
// "slice_pose.cl": per slice point, the interpolated spectrum F and its gradient ∇F with respect
// to the point's position k (in bins), taken with the kernel's derivative taps, contracted with
// the slice's adjoint value t into the sums a view's pose vector-Jacobian product needs.
//
// The forward's value of point p is A_p F(k_p) with A_p = band · col_phase · row_phase. With
// z = conj(t_p) A_p, the point contributes (one row of 8 floats, in this order)
//   α·mm, α·nn            α = Re(z F (−2πi δω)): the phases' dependence on the isocentre terms
//   β_a·mm, β_a·nn (a = x, y, z)   β_a = Re(z ∂F/∂k_a): the position's dependence on the basis
// which the host contracts with the view's derivatives (host/pipeline/slice_pose.cpp).

// d/dt of tap_weight(t).
inline float tap_slope(float t) {
  const float a = fabs(t), s = t < 0.0f ? -1.0f : 1.0f;
#if KTYPE == 0
  return 0.0f;
#elif KTYPE == 1
  return a < 1.0f ? -s : 0.0f;
#elif KTYPE == 2
  if (a < 1.0f) return s * (4.5f * a - 5.0f) * a;
  if (a < 2.0f) return s * ((-1.5f * a + 5.0f) * a - 4.0f);
  return 0.0f;
#elif KTYPE == 3
  if (a < 1.0f) return s * (1.5f * a - 2.0f) * a;
  if (a < 2.0f) {
    const float b = 2.0f - a;
    return -s * 0.5f * b * b;
  }
  return 0.0f;
#elif KTYPE == 4
  const float z = 2.0f * a / (float)KW;
  if (z >= 1.0f) return 0.0f;
  // The slope grows as 1/√(1 − z²) at the support's edge, where the weight is e^{−β} small.
  const float r = fmax(sqrt(1.0f - z * z), 1e-6f);
  return -s * ES_NORM * exp(ES_BETA * (r - 1.0f)) * ES_BETA * (z / r) * (2.0f / (float)KW);
#else
#error "unknown KTYPE"
#endif
}

// One work-item per evaluated point (mm ∈ [0, M/2] and -M/2, nn ∈ [-M/2, M/2]); `sums` gets
// 8 floats per point (any order: the host sums them all).
__kernel void pose_sums(__global const float2* restrict spec, int4 ext, int4 origin, int4 nyq, int M, float dw,
                        __global const int4* restrict col_bin, __global const float4* restrict col_frac,
                        __global const int4* restrict row_bin, __global const float4* restrict row_frac,
                        __global const float2* restrict col_phase, __global const float2* restrict row_phase,
                        __global const float2* restrict adj, __global float* restrict sums) {
  const int mi = get_global_id(0), ni = get_global_id(1);
  if (mi > M / 2 + 1 || ni > M) return;
  const int mm = mi <= M / 2 ? mi : -M / 2, nn = ni - M / 2;
  __global float* out = sums + 8 * (ni * (M / 2 + 2) + mi);
  for (int i = 0; i < 8; ++i) out[i] = 0.0f;
  int ib[3];
  float fb[3];
  bool mirrored;
  const float band = evaluated_point(mm, nn, M, nyq, col_bin, col_frac, row_bin, row_frac, ib, fb, &mirrored);
  if (band == 0.0f) return;
  float w[3][KW], d[3][KW];
  int ft[3];
  for (int a = 0; a < 3; ++a) {
    ft[a] = first_tap(ib[a], fb[a]);
    for (int t = 0; t < KW; ++t) {
      const float off = (float)(ib[a] - ft[a] - t) + fb[a];
      w[a][t] = tap_weight(off);
      d[a][t] = tap_slope(off);
    }
  }
  const int base = (ft[0] + origin.x) + ext.x * ((ft[1] + origin.y) + ext.y * (ft[2] + origin.z));
  float2 f = (float2)(0.0f), gx = (float2)(0.0f), gy = (float2)(0.0f), gz = (float2)(0.0f);
  for (int c = 0; c < KW; ++c)
    for (int b = 0; b < KW; ++b) {
      __global const float2* row = spec + base + ext.x * (b + ext.y * c);
      float2 s = (float2)(0.0f), sd = (float2)(0.0f);
      for (int a = 0; a < KW; ++a) {
        const float2 g = row[a];
        s += w[0][a] * g;
        sd += d[0][a] * g;
      }
      f += (w[1][b] * w[2][c]) * s;
      gx += (w[1][b] * w[2][c]) * sd;
      gy += (d[1][b] * w[2][c]) * s;
      gz += (w[1][b] * d[2][c]) * s;
    }
  // A mirrored point reads H(−k) and takes the conjugate: F = conj H(−k), ∇F = −conj ∇H(−k).
  if (mirrored) {
    f.y = -f.y;
    gx = (float2)(-gx.x, gx.y);
    gy = (float2)(-gy.x, gy.y);
    gz = (float2)(-gz.x, gz.y);
  }
  const float2 t = fed_entry(adj, mm, nn, M);
  const float2 z = band * cmul((float2)(t.x, -t.y), cmul(col_phase[mm + M / 2], row_phase[nn + M / 2]));
  const float alpha = 2.0f * M_PI_F * dw * cmul(z, f).y;
  const float bx = cmul(z, gx).x, by = cmul(z, gy).x, bz = cmul(z, gz).x;
  out[0] = alpha * (float)mm;
  out[1] = alpha * (float)nn;
  out[2] = bx * (float)mm;
  out[3] = bx * (float)nn;
  out[4] = by * (float)mm;
  out[5] = by * (float)nn;
  out[6] = bz * (float)mm;
  out[7] = bz * (float)nn;
}
