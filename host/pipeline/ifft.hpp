#pragma once
// The 2-D complex-to-real inverse FFT of a slice, behind a small backend interface:
// clFFT runs on any OpenCL device; FFTW on the mapped, host-visible slice buffer is
// 4–6× faster when the device is the CPU (measured-facts.md).
#include <CL/cl.h>

#include <memory>

#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"
#include "fwvr/image.hpp"
#include "fwvr/render.hpp"

namespace fwvr::detail {

class InverseFft2d {
 public:
  explicit InverseFft2d(DeviceState& device) : device_(device) {}
  virtual ~InverseFft2d() = default;
  // `input` holds M rows of a Hermitian spectrum, `row_stride` complex values apart; the
  // first M/2+1 of each row are used (row_stride = M/2+1: the slice's half-plane; = M: a
  // full plane, e.g. wavelet coefficients, which is then left intact). Writes the
  // top-left W × H of the M × M real result into `image` (unnormalised transform).
  virtual void execute(cl_mem input, std::size_t row_stride, Image& image, FrameTimes& times) = 0;
  // The same W × H crop into the device buffer `out` from byte `offset`; the event completes
  // when it is there. Default (host backends): execute(), then one write of the image.
  virtual cl::Event execute_to_buffer(cl_mem input, std::size_t row_stride, int width, int height, cl_mem out,
                                      std::size_t offset, FrameTimes& times);
  // Host backends (FFTW) only: the transform of a half-plane the caller has mapped at
  // `input` (M rows of M/2+1 values, destroyed), its top-left W × H written to `out` (W
  // floats per row). It touches no queue, so a host thread may run it while the device
  // extracts the next slice (render_many). One caller at a time.
  virtual bool runs_on_host() const { return false; }
  virtual void execute_mapped(void* input, float* out, int width, int height, FrameTimes& times);
  // Flags the slice buffer should be created with (host-visible memory for FFTW).
  virtual cl_mem_flags slice_flags() const = 0;
  virtual FftBackend backend() const = 0;

 protected:
  DeviceState& device_;
};

FftBackend resolve_fft_backend(const DeviceState& device, FftBackend requested);
std::unique_ptr<InverseFft2d> make_inverse_fft(DeviceState& device, FftBackend backend, int size);

}  // namespace fwvr::detail
