#pragma once
// EXPERIMENTAL: for benchmarks and research; may change or disappear in any release.
//
// The slice stage of Fourier volume rendering on its own: the resident spectrum of a
// volume, the device slice kernel for one view, and the library's C++ reference loop of
// the same kernel on the same spectrum, so the two can be timed side by side and the
// slice values compared with other evaluators of the volume's Fourier transform (NUFFT).
//   fwvr::experimental::SliceStage stage(device, volume, options);
//   double kernel_ms = stage.run_device(view, image);     // profiling-event time
//   double cpp_ms = stage.run_reference(view, image);     // steady_clock, tables untimed
//   double diff = max|stage.device_slice() - stage.reference_slice()|;
#include <array>
#include <complex>
#include <memory>
#include <vector>

#include "fwvr/device.hpp"
#include "fwvr/export.hpp"
#include "fwvr/image.hpp"
#include "fwvr/render.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::experimental {

// Values of the plain spectrum G(ω) = Σ V(p) e^{-2πi ω·p} (p: voxel centre in world units,
// volume centre at the origin) at the points ω (cycles per world unit, x y z) of a slice.
struct FWVR_API SpectrumSamples {
  std::vector<std::array<double, 3>> omega;
  std::vector<std::complex<float>> values;
};

class FWVR_API SliceStage {
 public:
  // Builds the spectrum as FvrRenderer does (pad, deapodise, 3-D FFT, upload).
  SliceStage(Device& device, const Volume& volume, const SpectrumOptions& options = {});
  ~SliceStage();
  SliceStage(SliceStage&&) noexcept;
  SliceStage& operator=(SliceStage&&) noexcept;

  const SpectrumGeometry& geometry() const;
  const PreprocessTimes& preprocess_times() const;
  int taps() const;  // kernel weights per slice point (width³)
  // M of the slice grid for an image; the slice holds (M/2+1)·M values, row n at n·(M/2+1).
  int slice_size(const ImageGeometry& image) const;

  // Runs the device slice kernel for the view; returns its time in ms (profiling event).
  double run_device(const View& view, const ImageGeometry& image);
  // The last device slice, read back to the host.
  std::vector<std::complex<float>> device_slice() const;
  // Runs the C++/OpenMP reference loop on the same spectrum (mapped once, read in place on a
  // CPU device); the per-view tables are built before the timed region, as the kernel's
  // time excludes them too. Returns ms (steady_clock).
  double run_reference(const View& view, const ImageGeometry& image);
  const std::vector<std::complex<float>>& reference_slice() const;

  // The device slice of the view with the image-centring phases and the line-integral scale
  // divided out: G(ω) at the slice points. The Nyquist row and column (where the kernel sums
  // the ±M/2 bins) and points beyond the volume's Nyquist band (where it returns 0 by design)
  // are left out.
  SpectrumSamples spectrum_samples(const View& view, const ImageGeometry& image);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fwvr::experimental
