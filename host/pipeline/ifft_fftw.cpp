// FFTW backend: the slice buffer lives in host-visible memory; mapping it is free on a
// CPU device, so the transform runs on the host with FFTW's threads.
#include <chrono>
#include <cstring>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "pipeline/fftw_util.hpp"
#include "pipeline/ifft.hpp"

namespace fwvr::detail {
namespace {

using Clock = std::chrono::steady_clock;

class FftwInverse final : public InverseFft2d {
 public:
  FftwInverse(DeviceState& device, int size)
      : InverseFft2d(device),
        size_(size),
        scratch_(fftw_alloc<fftwf_complex>(std::size_t(size) * (size / 2 + 1))),
        result_(fftw_alloc<float>(std::size_t(size) * size)) {
    std::lock_guard lock(fftw_planner_mutex());
    fftw_use_threads();
    plan_.reset(fftwf_plan_dft_c2r_2d(size, size, scratch_.get(), result_.get(), FFTW_ESTIMATE | FFTW_DESTROY_INPUT));
    if (!plan_) fail(ErrorKind::Other, "FFTW could not plan the 2-D inverse FFT of size " + std::to_string(size));
  }

  void execute(cl_mem slice, std::size_t row_stride, Image& image, FrameTimes& times) override {
    auto t0 = Clock::now();
    const std::size_t half = std::size_t(size_ / 2 + 1);
    std::size_t bytes = std::size_t(size_) * row_stride * sizeof(fftwf_complex);
    cl_int err = CL_SUCCESS;
    void* mapped = clEnqueueMapBuffer(device_.queue.get(), slice, CL_TRUE, CL_MAP_READ | CL_MAP_WRITE, 0, bytes, 0,
                                      nullptr, nullptr, &err);
    cl::check(err, "clEnqueueMapBuffer(slice)");
    auto* in = static_cast<fftwf_complex*>(mapped);
    // A multi-dimensional c2r destroys its input: a full plane (wavelet coefficients the
    // caller keeps) is copied first; so is a half-plane whose mapping lacks the planned
    // alignment (new-array execution requires it).
    if (row_stride != half) {
      for (int r = 0; r < size_; ++r)
        std::memcpy(scratch_.get() + r * half, in + r * row_stride, half * sizeof(fftwf_complex));
      in = scratch_.get();
    } else if (fftwf_alignment_of(reinterpret_cast<float*>(in)) !=
               fftwf_alignment_of(reinterpret_cast<float*>(scratch_.get()))) {
      std::memcpy(scratch_.get(), in, bytes);
      in = scratch_.get();
    }
    fftwf_execute_dft_c2r(plan_.get(), in, result_.get());
    cl::check(clEnqueueUnmapMemObject(device_.queue.get(), slice, mapped, 0, nullptr, nullptr),
              "clEnqueueUnmapMemObject(slice)");
    times.ifft_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    t0 = Clock::now();
    for (int r = 0; r < image.height; ++r)
      std::memcpy(&image.pixels[std::size_t(r) * image.width], result_.get() + std::size_t(r) * size_,
                  sizeof(float) * image.width);
    times.crop_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
  cl_mem_flags slice_flags() const override { return CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR; }
  FftBackend backend() const override { return FftBackend::fftw; }

 private:
  int size_;
  FftwBuffer<fftwf_complex> scratch_;
  FftwBuffer<float> result_;
  FftwPlan plan_;
};

}  // namespace

std::unique_ptr<InverseFft2d> make_fftw_inverse(DeviceState& device, int size) {
  return std::make_unique<FftwInverse>(device, size);
}

}  // namespace fwvr::detail
