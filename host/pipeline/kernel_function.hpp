#pragma once
// Host-side description of the spectrum interpolation kernels: the same tap function
// the OpenCL kernel evaluates (kernels/slice_extract.cl), its continuous Fourier
// transform for deapodisation, and the build options that select it on the device.
#include <cstddef>
#include <string>
#include <vector>

#include "fwvr/render.hpp"

namespace fwvr::detail {

struct KernelFunction {
  SpectrumKernel kernel;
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
  // transform() at the n points xi0 + i·step, by the same quadrature: the tap weight is
  // evaluated once per node, not once per node and point, and cos(2π t ξ) is advanced by a
  // rotation per node (re-seeded every 64 points, so rounding stays near 1e-15 of φ̂(0)).
  // Point by point, the deapodisation weights of a 256³ box took ~80 ms of every process.
  std::vector<double> transform_grid(double xi0, double step, std::size_t n) const;
  // Spatial pre-weight for padded-array position x/P: 1/transform if deapodising,
  // the B-spline prefilter 1/(2/3 + cos(2πξ)/3) if only prefiltering, else 1.
  double pre_weight(double xi, bool deapodize, bool prefilter) const;
  // pre_weight at xi0 + i·step for i < n (the deapodisation through transform_grid).
  std::vector<double> pre_weights(double xi0, double step, std::size_t n, bool deapodize, bool prefilter) const;
  std::string build_options() const;
};

// The quadrature of KernelFunction::transform: 16-point Gauss–Legendre (positive nodes and their
// weights on [-1, 1]) on pieces of 1/kTransformPiecesPerBin bin, shared with the accuracy
// model's tables so both integrate the same way.
inline constexpr double kGaussLegendre16X[8] = {0.0950125098376374, 0.2816035507792589, 0.4580167776572274,
                                                0.6178762444026438, 0.7554044083550030, 0.8656312023878318,
                                                0.9445750230732326, 0.9894009349916499};
inline constexpr double kGaussLegendre16W[8] = {0.1894506104550685, 0.1826034150449236, 0.1691565193950025,
                                                0.1495959888165767, 0.1246289712555339, 0.0951585116824928,
                                                0.0622535239386479, 0.0271524594117541};
inline constexpr int kTransformPiecesPerBin = 16;

// β for the exponential of semicircle of width w at oversampling σ = P/N.
double es_beta_for(int width, double oversampling);
// `beta` > 0 overrides es_beta_for (ES kernels only).
KernelFunction make_kernel_function(SpectrumKernel interp, double oversampling, double beta = 0);

}  // namespace fwvr::detail
