// FFTW backend: the slice buffer lives in host-visible memory; mapping it is free on a
// CPU device, so the transform runs on the host with FFTW's threads.
#include <omp.h>

#include <chrono>
#include <cstring>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "pipeline/fftw_util.hpp"
#include "pipeline/fftw_wisdom.hpp"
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
    const std::string key = "c2r2d-" + std::to_string(size) + "-outofplace-t" + std::to_string(omp_get_max_threads());
    plan_.reset(plan_with_wisdom(key, FFTW_DESTROY_INPUT, [&](unsigned flags) {
      return fftwf_plan_dft_c2r_2d(size, size, scratch_.get(), result_.get(), flags);
    }));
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
    // caller keeps) is copied first.
    if (row_stride != half) {
      for (int r = 0; r < size_; ++r)
        std::memcpy(scratch_.get() + r * half, in + r * row_stride, half * sizeof(fftwf_complex));
      in = scratch_.get();
    }
    transform(in);
    cl::check(clEnqueueUnmapMemObject(device_.queue.get(), slice, mapped, 0, nullptr, nullptr),
              "clEnqueueUnmapMemObject(slice)");
    times.ifft_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    crop(image.pixels.data(), image.width, image.height, times);
  }

  bool runs_on_host() const override { return true; }
  void execute_mapped(void* input, float* out, int width, int height, FrameTimes& times) override {
    auto t0 = Clock::now();
    transform(static_cast<fftwf_complex*>(input));
    times.ifft_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    crop(out, width, height, times);
  }
  cl_mem_flags slice_flags() const override { return CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR; }
  FftBackend backend() const override { return FftBackend::fftw; }

 private:
  // The c2r of a half-plane into result_. New-array execution needs the planned alignment:
  // a mapping without it is copied into the scratch plane first.
  void transform(fftwf_complex* in) {
    if (in != scratch_.get() && fftwf_alignment_of(reinterpret_cast<float*>(in)) !=
                                    fftwf_alignment_of(reinterpret_cast<float*>(scratch_.get()))) {
      std::memcpy(scratch_.get(), in, std::size_t(size_) * std::size_t(size_ / 2 + 1) * sizeof(fftwf_complex));
      in = scratch_.get();
    }
    fftwf_execute_dft_c2r(plan_.get(), in, result_.get());
  }
  void crop(float* out, int width, int height, FrameTimes& times) {
    auto t0 = Clock::now();
    for (int r = 0; r < height; ++r)
      std::memcpy(out + std::size_t(r) * width, result_.get() + std::size_t(r) * size_, sizeof(float) * width);
    times.crop_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }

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
