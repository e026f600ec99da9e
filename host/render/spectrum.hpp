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

SpectrumGeometry plan_spectrum(const Volume& volume, const SpectrumOptions& options);

struct DeviceSpectrum {
  SpectrumGeometry geometry;
  InterpKernel kernel;
  cl::Mem buffer;  // float2[stored z][stored y][stored x]
  PreprocessTimes times;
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
