#pragma once
// The transpose of preprocessing (plane_stage.cpp, column_fft.cpp): bins of the stored
// spectrum's layout back to voxels, through the same weights, padding and FFT sizes.
#include <array>
#include <complex>
#include <vector>

#include "pipeline/fftw_util.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

// Every stored bin s holds G(k) for k = s − origin (halo bins too: the anti-periodic and
// Hermitian copies are the same formula at other k), with
//   G(k) = Σ_i w_i x_i e^{−2πi Σ_a k_a (n_a + δ_a)/P_a},   n = i − ⌊N/2⌋, δ = 1/2 for even N,
// w the kernel's separable pre-weight. Its transpose under the real inner product
// Re Σ G conj(H) is x_i = w_i Re Σ_k H(k) e^{+2πi k·(n + δ)/P}: the accumulator's bins are
// folded onto the periodic grid with e^{2πi k·δ/P} (which carries the sign of the
// anti-periodic copies), made Hermitian, inverse-transformed by one c2r 3-D FFT, and read at
// the voxels' padded positions through the weights.
// The stored coordinates of one axis that fold onto each residue r ∈ [0, P) (k ≡ r mod P), with
// their factor e^{2πi k δ/P}: at most a few per residue (the halo's copies).
struct AxisFold {
  struct Entry {
    long stored;
    std::complex<double> phase;
  };
  std::vector<std::vector<Entry>> by_residue;
};

class SpectrumAdjoint {
 public:
  SpectrumAdjoint(const SpectrumGeometry& geometry, const KernelFunction& kernel, const KernelOptions& options);
  // `acc`: float2 per stored bin (the spectrum's layout); `volume`: dims voxels, x fastest
  // (voxels outside the box are set to 0).
  void apply(const std::complex<float>* acc, float* volume);
  double fold_ms = 0, fft_ms = 0, weight_ms = 0;  // the last apply's stages

 private:
  SpectrumGeometry g_;
  std::array<AxisLayout, 3> axes_;
  std::array<std::vector<double>, 3> weight_;
  std::array<AxisFold, 3> fold_;  // per axis, from the geometry alone
  long hx_ = 0;
  FftwBuffer<std::complex<float>> grid_;  // [P_z][P_y][hx], in place
  FftwPlan plan_;
};

}  // namespace fwvr::detail
