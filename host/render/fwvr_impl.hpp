#pragma once
// The FWVR renderer's state, shared with the view-interpolation layer (Algorithm 3),
// which feeds its own (interpolated) approximation coefficients into the same
// reconstruction and inverse FFT.
#include <array>
#include <map>
#include <memory>

#include "fwvr/fourier_wavelet.hpp"
#include "pipeline/wavelet.hpp"
#include "render/fvr_impl.hpp"

namespace fwvr::detail {

// Taps of the synthesis lowpass (the shortest signal the paper's spatial form allows).
int filter_support(const std::string& name);

class FwvrImpl {
 public:
  FwvrImpl(Device& device, const Volume& volume, const SpectrumOptions& spectrum, const WaveletOptions& wavelet,
           FftBackend fft);

  struct Plan {
    int size = 0;
    std::unique_ptr<FourierWavelet> transform;
    FourierWavelet::Pyramid pyramid;
    cl::Mem c0, accum, scratch[2];
  };
  // Slice grid resources for size M (transform, pyramid, planes), created once.
  Plan& plan(int size);
  // The plan for `geometry` (validated, its slice grid in `grid`, the depth checked).
  Plan& checked_plan(const ImageGeometry& geometry, SliceGrid& grid);
  WaveletTimes start(const View& view, const ImageGeometry& geometry);
  Image image(int level, bool native, WaveletTimes* times);
  // Refuses a depth the slice grid of `size` bins cannot hold, naming the largest valid one.
  void check_depth(int size, const ImageGeometry& geometry);
  // The level-0 plane of the level-K image of the current view (details of levels > K).
  cl_mem reconstruct(Plan& p, int level, WaveletTimes& t);
  // Algorithm 3's last steps for externally supplied level-M coefficients `c_top`
  // ((M/2^levels)² bins, e.g. interpolated from a stack): the approximation image at
  // native resolution or full size for `geometry`, without touching the current view.
  Image image_from_approximation(cl_mem c_top, const ImageGeometry& geometry, bool native, WaveletTimes* times);

  // The stage interface the view-interpolation stack builds on (host/stack/):
  // slice + FWD of `view` → its level-M approximation (valid until the next call);
  cl_mem approximation(const View& view, const ImageGeometry& geometry);
  // the level-0 plane of that view;
  cl_mem level0_plane() const;
  // the FWD of a plane made from it (same grid) → that plane's level-M approximation. The
  // pyramid then belongs to no view: image() needs a new start().
  cl_mem approximation_of_plane(cl_mem level0);
  // The current view's pyramid (after start()), e.g. for streaming it out.
  const FourierWavelet::Pyramid& pyramid() const;
  DeviceState& state() { return core().state_; }
  // Memory flags of coefficient planes of side `size` for the inverse FFT in use.
  cl_mem_flags plane_flags(int size) { return core().resources(size).fft->slice_flags(); }
  FvrImpl& core() { return impl_of(fvr_); }
  const FvrImpl& core() const { return impl_of(const_cast<FvrRenderer&>(fvr_)); }

  FvrRenderer fvr_;
  WaveletFilter filter_;
  WaveletOptions wavelet_;
  cl::Kernel expand_;
  std::map<int, Plan> plans_;
  Plan* current_ = nullptr;
  ImageGeometry geometry_;
  View view_;
  bool has_view_ = false;       // the current plan's pyramid is start()'s view
  int accumulated_level_ = -1;  // level of the image held in Plan::accum, -1: none
};

}  // namespace fwvr::detail
