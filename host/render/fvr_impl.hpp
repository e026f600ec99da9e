#pragma once
// The FVR plan's state, shared with the Fourier-wavelet renderer (same spectrum, same
// slice extraction, same inverse-FFT resources).
#include <chrono>
#include <map>
#include <memory>

#include "fwvr/render.hpp"
#include "render/inverse_fft.hpp"
#include "render/slice_extractor.hpp"
#include "render/spectrum.hpp"

namespace fwvr::detail {

void validate_geometry(const ImageGeometry& g);
void validate_view(const View& v);

class FvrImpl {
 public:
  FvrImpl(Device& device, const Volume& volume, const SpectrumOptions& options, FftBackend fft);

  struct SizeResources {
    std::unique_ptr<InverseFft2d> fft;
    cl::Mem slice;
  };
  // The inverse FFT and slice buffer for a slice grid of size M (created once per M).
  SizeResources& resources(int size);
  SliceGrid grid(const ImageGeometry& geometry) const { return {slice_grid_size(spectrum_.geometry, geometry, grid_multiple_), geometry}; }
  Image render(const View& view, const ImageGeometry& geometry, FrameTimes* times);
  ImageGeometry default_geometry() const;

  Device device_;
  DeviceState& state_;
  SpectrumOptions options_;
  DeviceSpectrum spectrum_;
  SliceExtractor extractor_;
  FftBackend backend_;
  int grid_multiple_ = 4;  // M is a multiple of this (FWVR raises it to 2^(levels+1))
  std::map<int, SizeResources> sizes_;
};

}  // namespace fwvr::detail
