#pragma once
// Host-side description of the spectrum interpolation kernels: the same tap function
// the OpenCL kernel evaluates (kernels/slice_extract.cl), its continuous Fourier
// transform for deapodisation, and the build options that select it on the device.
#include <string>

#include "fwvr/render.hpp"

namespace fwvr::detail {

struct InterpKernel {
  Interp interp;
  int width;        // taps per axis
  int type;         // KTYPE of slice_extract.cl
  double beta = 0;  // ES shape
  double norm = 1;  // ES: 1/∫φ, so the taps sum to ≈ 1

  // Tap weight at offset t (in spectrum bins).
  double weight(double t) const;
  // ∫ weight(t) e^{-2πi t ξ} dt: the spatial attenuation the interpolation causes at
  // position ξ = x/P (fraction of the padded period). Computed by Gauss–Legendre
  // quadrature on short pieces, which is exact for the piecewise polynomials and
  // converges fast for the exponential of semicircle.
  double transform(double xi) const;
  // Spatial pre-weight for padded-array position x/P: 1/transform if deapodising,
  // the B-spline prefilter 1/(2/3 + cos(2πξ)/3) if only prefiltering, else 1.
  double pre_weight(double xi, bool deapodize, bool prefilter) const;
  std::string build_options() const;
};

// β for the exponential of semicircle of width w at oversampling σ = P/N.
double es_beta_for(int width, double oversampling);
// `beta` > 0 overrides es_beta_for (ES kernels only).
InterpKernel make_interp_kernel(Interp interp, double oversampling, double beta = 0);

}  // namespace fwvr::detail
