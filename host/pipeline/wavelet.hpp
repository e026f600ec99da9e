#pragma once
// Fourier-domain 2-D wavelet transform (paper section 2.3.2, eqs. 7–12) of complex
// arrays on an OpenCL device: filter-multiply + fold (analysis, FWD) and tile + filter-
// multiply (synthesis, FWR), with every filter applied as its exact frequency response.
//
// Arrays: complex float2, row-major [row][col], `rows` × `cols`, standard DFT order
// (index k ↔ frequency k/N cycles per sample, k ≥ N/2 meaning k − N). Level j has
// (rows/2^j) × (cols/2^j) bins; the level-j filters are the level-0 responses evaluated
// on that level's own grid, H^j_k = H(k / N_j) (eq. 10).
//
// Conventions (unnormalised DFTs, as in the paper):
//   analysis   C^{j+1} = [conj(H̃⊗H̃) • C^j]^down,  D^{j+1,τ} = [conj(G̃^τ) • C^j]^down, with
//              G̃^1 = H̃⊗G̃, G̃^2 = G̃⊗H̃, G̃^3 = G̃⊗G̃ (the paper's H̃, G̃ matrices are these conjugates)
//   synthesis  C^j = H⊗H • [C^{j+1}]^up + Σ_τ G^{j,τ} • [D^{j+1,τ}]^up
//   [X]^down_{k,l} = ¼ Σ of the four aliases (eq. 7), [X]^up = X tiled 2×2 (eq. 9)
//   τ = 1: (row filter H, column filter G), τ = 2: (G, H), τ = 3: (G, G)   [row = first index]
// Spatially this is c^{j+1}[k] = Σ_n h̃[n − 2k] c^j[n] (correlation with the dual filter),
// c^j[n] = Σ_k h[n − 2k] c^{j+1}[k] + …, with the FIR taps advanced by p = F/2 − 1 samples
// (F = pywt filter length) so that FWD equals PyWavelets' wavedec2(mode='periodization')
// exactly (filters.hpp): D^{j,1} = pywt cV, D^{j,2} = cH, D^{j,3} = cD, C^M = cA, each the
// unnormalised DFT of pywt's array. Spline filters are centred (cubic: taps −2..2).
// Every call is enqueued on device.queue and waited for; the object is not thread-safe
// (its kernels carry arguments), use one per thread.
#include <CL/cl.h>

#include <array>
#include <complex>
#include <memory>
#include <string>
#include <vector>

#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"

namespace fwvr::detail {

// Frequency responses at ν (cycles per sample) of the synthesis lowpass h, synthesis
// highpass g and the analysis (dual) filters h̃, g̃ (applied conjugated: correlation).
// Σ h = Σ h̃ = √2. Perfect reconstruction: conj(H̃)H + conj(G̃)G = 2 and
// conj(H̃(ν+½))H(ν) + conj(G̃(ν+½))G(ν) = 0. All responses are 1-periodic.
struct WaveletResponse {
  std::complex<double> h, g, ht, gt;
};

class WaveletFilter {
 public:
  // haar, bspline1..bspline4, ortho-spline1..ortho-spline4, bior2.2, bior4.4, db2..db10.
  // Unknown name → Error(Usage) listing the known names.
  static WaveletFilter make(const std::string& name);
  WaveletResponse at(double nu) const;
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  std::shared_ptr<const void> impl_;  // family-specific data (taps or spline degree)
  WaveletResponse (*eval_)(const void*, double) = nullptr;
};

std::vector<std::string> wavelet_names();

// The device transform for one array size and depth. Buffers are created by the caller
// (e.g. with create_buffer) or by allocate_pyramid().
class FourierWavelet {
 public:
  // rows, cols: positive multiples of 2^levels (else Error(Usage)); levels in 1..16.
  // Builds the per-level filter tables (double on the host, uploaded as float) once.
  FourierWavelet(DeviceState& device, const WaveletFilter& filter, int rows, int cols, int levels);
  ~FourierWavelet();
  FourierWavelet(FourierWavelet&&) noexcept;
  FourierWavelet& operator=(FourierWavelet&&) noexcept;

  int rows(int level) const;  // rows / 2^level
  int cols(int level) const;
  int levels() const;

  struct Pyramid {
    std::vector<cl::Mem> approx;                 // approx[j] = C^j, j = 0..levels (approx[0] may be empty)
    std::vector<std::array<cl::Mem, 3>> detail;  // detail[j] = D^{j,τ}, j = 1..levels (detail[0] unused)
  };
  // Buffers for C^1..C^M and D^{1..M,τ} (C^0 is the caller's input). `flags` as clCreateBuffer.
  Pyramid allocate_pyramid(cl_mem_flags flags = CL_MEM_READ_WRITE) const;

  // FWD: from C^0 (rows × cols) fills pyramid.approx[1..M] and pyramid.detail[1..M].
  // Returns device time in ms (profiling events).
  double analyze(cl_mem c0, Pyramid& pyramid);
  // One FWR step: C^j (level j) from C^{j+1} and the three D^{j+1,τ}; `details` nullptr
  // means all-zero details. `c_out` may not alias the inputs. Returns device ms.
  double synthesize(int j, cl_mem c_next, const std::array<cl_mem, 3>* details, cl_mem c_out);
  // Non-pyramidal reconstruction (paper section 2.3.3, [26]): adds to the level-0 array
  // `c0_accum` the contribution of level j's coefficients, upsampled straight to full
  // resolution and multiplied by one precomputed combined filter:
  //   approximation (j = M):  Π_{i<M} H(2^i ν) ⊗ … • tile_{2^M}(C^M)
  //   details of level j:     Σ_τ [combined G/H filters of level j] • tile_{2^j}(D^{j,τ})
  // Call add_approximation once (it overwrites c0_accum), then add_details(j) for any
  // j; the sum equals the pyramidal FWR with exactly those details. Returns device ms.
  double add_approximation(cl_mem c_top, cl_mem c0_accum);
  double add_details(int j, const std::array<cl_mem, 3>& details, cl_mem c0_accum);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fwvr::detail
