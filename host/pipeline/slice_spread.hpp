#pragma once
// The transpose of one view's forward stages after the spectrum (SliceExtractor, the inverse
// 2-D FFT, the crop and the shadow mask): an image's adjoint spread onto the stored spectrum's
// bins (kernels/slice_spread.cl), added into an accumulator of the spectrum's layout.
#include <CL/cl.h>

#include <array>
#include <complex>
#include <map>
#include <utility>
#include <vector>

#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"
#include "fwvr/view.hpp"
#include "pipeline/fftw_util.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

// The transpose of "the top-left W × H of the c2r 2-D FFT of the half-plane": FFTW's c2r of a
// half-plane h is out = Re Σ_(m ≤ M/2) c_m h(n, m) e^{+2πi(n·r + m·c)/M} with c_m = 2 inside
// and 1 on the columns m = 0 and M/2 (whose imaginary parts it drops), so its transpose is
// c_m times the r2c forward FFT of the zero-filled image. Writes (M/2+1) · M values, rows n.
class SliceImageAdjoint {
 public:
  explicit SliceImageAdjoint(int size);
  void apply(const float* image, int width, int height, std::complex<float>* out);

 private:
  int size_;
  FftwBuffer<float> plane_;
  FftwBuffer<fftwf_complex> half_;
  FftwPlan plan_;
};

// The colour classes (Cm, Cn) of the spread's scatter: plane positions Cm·i, Cn·j apart never
// share a stencil bin (kernels/slice_spread.cl, spread_scatter).
std::pair<int, int> colour_classes(const std::array<double, 3>& bins_u, const std::array<double, 3>& bins_v, int width);

class SliceSpreader {
 public:
  // `spectrum`: a whole float32 spectrum (no partition, no known-view footprint).
  SliceSpreader(DeviceState& device, const DeviceSpectrum& spectrum);
  // Adds the transpose of the view's slice extraction applied to `slice_adjoint` ((M/2+1)·M
  // values, rows n, as SliceImageAdjoint writes them) into `acc` (float2 per stored bin).
  // `index_view`: the view in the volume's centred index frame. Returns the kernel's ms.
  double spread(const View& index_view, const SliceGrid& grid, const std::complex<float>* slice_adjoint, cl_mem acc);
  // The pose sums of kernels/slice_pose.cl over the view's points, summed in double in a fixed
  // order: Σ α·m, Σ α·n, then Σ β_a·m, Σ β_a·n for a = x, y, z.
  std::array<double, 8> pose_sums(const View& index_view, const SliceGrid& grid,
                                  const std::complex<float>* slice_adjoint);

 private:
  void ensure_size(int size);
  // Writes the view's tables and `slice_adjoint` (blocking: the tables are temporaries).
  void upload(const View& view, const SliceGrid& grid, const std::complex<float>* slice_adjoint);
  DeviceState& device_;
  const DeviceSpectrum& spectrum_;
  int size_ = 0;
  SliceTableBuffers tables_;
  cl::Mem adj_;
  cl::Kernel points_, pose_, scatter_;
  cl::Mem pose_sums_;
  std::vector<float> pose_host_;
  cl::Mem first_, value_, weights_;  // per evaluated point: first taps, adjoint value, weights
};

}  // namespace fwvr::detail
