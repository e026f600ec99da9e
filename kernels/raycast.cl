// Direct spatial-domain X-ray projector: the O(N³)-per-view reference FVR is meant to
// beat. One work-item per pixel marches its ray through the volume's bounding box
// (clipped analytically, slab method) with a fixed step, sampling trilinearly (or with
// Catmull–Rom cubics when CUBIC is defined), and sums value × step: the line integral in
// world units, with the conventions of docs/contract.md.

inline float voxel(__global const float* restrict vol, int4 n, int i, int j, int k) {
  if (i < 0 || j < 0 || k < 0 || i >= n.x || j >= n.y || k >= n.z) return 0.0f;
  return vol[i + n.x * (j + n.y * k)];
}

#ifdef CUBIC
inline float4 catmull_rom(float t) {
  float t2 = t * t, t3 = t2 * t;
  return (float4)(-0.5f * t3 + t2 - 0.5f * t, 1.5f * t3 - 2.5f * t2 + 1.0f, -1.5f * t3 + 2.0f * t2 + 0.5f * t,
                  0.5f * t3 - 0.5f * t2);
}
inline float sample(__global const float* restrict vol, int4 n, float3 q) {
  float3 f = floor(q);
  float3 t = q - f;
  int i0 = (int)f.x - 1, j0 = (int)f.y - 1, k0 = (int)f.z - 1;
  float4 wx = catmull_rom(t.x), wy = catmull_rom(t.y), wz = catmull_rom(t.z);
  float wxs[4] = {wx.x, wx.y, wx.z, wx.w}, wys[4] = {wy.x, wy.y, wy.z, wy.w}, wzs[4] = {wz.x, wz.y, wz.z, wz.w};
  float acc = 0.0f;
  for (int c = 0; c < 4; ++c) {
    float plane = 0.0f;
    for (int b = 0; b < 4; ++b) {
      float line = 0.0f;
      for (int a = 0; a < 4; ++a) line += wxs[a] * voxel(vol, n, i0 + a, j0 + b, k0 + c);
      plane += wys[b] * line;
    }
    acc += wzs[c] * plane;
  }
  return acc;
}
#else
inline float sample(__global const float* restrict vol, int4 n, float3 q) {
  float3 f = floor(q);
  float3 t = q - f;
  int i = (int)f.x, j = (int)f.y, k = (int)f.z;
  float c00 = mix(voxel(vol, n, i, j, k), voxel(vol, n, i + 1, j, k), t.x);
  float c10 = mix(voxel(vol, n, i, j + 1, k), voxel(vol, n, i + 1, j + 1, k), t.x);
  float c01 = mix(voxel(vol, n, i, j, k + 1), voxel(vol, n, i + 1, j, k + 1), t.x);
  float c11 = mix(voxel(vol, n, i, j + 1, k + 1), voxel(vol, n, i + 1, j + 1, k + 1), t.x);
  return mix(mix(c00, c10, t.y), mix(c01, c11, t.y), t.z);
}
#endif

// Rays in voxel-index coordinates: q(t) = origin_px + c·du + r·dv + t·dir, t in world units.
// `lo`/`hi`: the box where samples can be non-zero (one voxel beyond the grid for the
// interpolation's reach), in index coordinates.
__kernel void raycast(__global const float* restrict vol, int4 n, float4 origin, float4 du, float4 dv, float4 dir,
                      float4 lo, float4 hi, float step, int width, int height, __global float* restrict image) {
  int c = get_global_id(0), r = get_global_id(1);
  if (c >= width || r >= height) return;
  float3 q0 = origin.xyz + (float)c * du.xyz + (float)r * dv.xyz;
  float3 d = dir.xyz;
  // Slab clipping of the ray against [lo, hi].
  float tmin = -1e30f, tmax = 1e30f;
  float qa[3] = {q0.x, q0.y, q0.z}, da[3] = {d.x, d.y, d.z}, la[3] = {lo.x, lo.y, lo.z}, ha[3] = {hi.x, hi.y, hi.z};
  for (int a = 0; a < 3; ++a) {
    if (fabs(da[a]) < 1e-12f) {
      if (qa[a] < la[a] || qa[a] > ha[a]) {
        image[r * width + c] = 0.0f;
        return;
      }
    } else {
      float t1 = (la[a] - qa[a]) / da[a], t2 = (ha[a] - qa[a]) / da[a];
      tmin = fmax(tmin, fmin(t1, t2));
      tmax = fmin(tmax, fmax(t1, t2));
    }
  }
  float sum = 0.0f;
  if (tmax > tmin) {
    // Samples on a grid of t fixed in world space (t = k·step), so neighbouring rays and
    // views sample consistently; midpoint rule.
    int k0 = (int)ceil(tmin / step - 0.5f), k1 = (int)floor(tmax / step - 0.5f);
    for (int k = k0; k <= k1; ++k) sum += sample(vol, n, q0 + ((float)k + 0.5f) * step * d);
  }
  image[r * width + c] = sum * step;
}
