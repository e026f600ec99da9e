// Clears the pixels whose ray misses the volume's box: those outside the convex polygon
// (counter-clockwise, n ≤ 6 vertices in image-plane world units) its corners project to.
// One work-item per pixel of the W × H image that starts at float `offset` of `image`.
__kernel void zero_outside_shadow(__global float* image, uint offset, int width, int height, float pixel, float8 px,
                                  float8 py, int n, float slack) {
  const int c = get_global_id(0), r = get_global_id(1);
  if (c >= width || r >= height) return;
  const float x = ((float)c - 0.5f * (float)(width - 1)) * pixel;
  const float y = ((float)r - 0.5f * (float)(height - 1)) * pixel;
  const float vx[8] = {px.s0, px.s1, px.s2, px.s3, px.s4, px.s5, px.s6, px.s7};
  const float vy[8] = {py.s0, py.s1, py.s2, py.s3, py.s4, py.s5, py.s6, py.s7};
  bool inside = true;
  for (int i = 0; i < n; ++i) {
    const int j = i + 1 == n ? 0 : i + 1;
    const float ex = vx[j] - vx[i], ey = vy[j] - vy[i];
    // Left of (or on) every edge, within the slack times the edge's length.
    if (ex * (y - vy[i]) - ey * (x - vx[i]) < -slack * sqrt(ex * ex + ey * ey)) inside = false;
  }
  if (!inside) image[offset + (uint)r * (uint)width + (uint)c] = 0.0f;
}
