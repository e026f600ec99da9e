#pragma once
// The padded, deapodised, Hermitian half-spectrum of a volume, resident on the device.
#include <array>

#include "device/cl_handles.hpp"
#include "device/device_state.hpp"
#include "fwvr/render.hpp"
#include "render/interp_kernel.hpp"

namespace fwvr::detail {

// Smallest even n' ≥ n whose prime factors are 2, 3, 5, 7 (fast FFT sizes).
std::size_t fast_even_size(std::size_t n);
// Smallest multiple of `multiple` ≥ n that is 2·3·5·7-smooth.
std::size_t fast_size_multiple(std::size_t n, std::size_t multiple);

// Padded sizes, halo, crop box (scans the voxels when options.crop) and storage layout.
SpectrumGeometry plan_spectrum(const Volume& volume, const SpectrumOptions& options);
// The same from dims alone (no crop): what plan_memory uses for absurd sizes.
SpectrumGeometry plan_spectrum_box(const Volume& volume, std::array<std::size_t, 3> box_offset,
                                   std::array<std::size_t, 3> box, const SpectrumOptions& options);
// Bounding box of |v| > threshold (whole volume if none), at least 2 voxels per axis.
void content_box(const Volume& volume, float threshold, std::array<std::size_t, 3>& offset, std::array<std::size_t, 3>& box);
// The memory plan for a spectrum geometry (the library's own numbers).
MemoryPlan plan_memory(const SpectrumGeometry& g, std::size_t volume_voxels, const ImageGeometry& image, const DeviceInfo& device);
// Throws Error(plan.problem_kind) with plan.problem when the plan does not fit.
void require_fits(const MemoryPlan& plan);

struct DeviceSpectrum {
  SpectrumGeometry geometry;
  InterpKernel kernel;
  cl::Mem buffer;  // float2 or short2 [stored z][stored y][stored x]
  cl::Mem scales;  // int16: float per scale block [z][y][x]; float32: one unused float
  MemoryPlan plan;
  PreprocessTimes times;
  // slice_extract.cl options: kernel + precision (+ scale block sizes).
  std::string build_options() const;
  // Offsets of bin (0,0,0) inside the stored array, per axis.
  std::array<int, 3> origin() const {
    return {geometry.halo, static_cast<int>(geometry.padded[1] / 2) + geometry.halo,
            static_cast<int>(geometry.padded[2] / 2) + geometry.halo};
  }
};

// Pads (volume centre at the world origin), applies the kernel's separable pre-weight,
// runs the 3-D real-to-complex FFT (FFTW, host), turns it into the spectrum of the
// centred volume, G(k) = Σ V e^{-2πi k·p/(P s)}, adds the halo and uploads it.
DeviceSpectrum build_device_spectrum(DeviceState& device, const Volume& volume, const SpectrumOptions& options);

}  // namespace fwvr::detail
