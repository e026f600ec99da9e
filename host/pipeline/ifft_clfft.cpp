// clFFT backend: the whole transform stays on the device; only the W × H crop is read back.
#include <clFFT.h>

#include <chrono>
#include <mutex>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "pipeline/ifft.hpp"

namespace fwvr::detail {
namespace {

using Clock = std::chrono::steady_clock;

void check_clfft(clfftStatus status, const char* call) {
  if (status != CLFFT_SUCCESS) cl::throw_cl_error(call, static_cast<cl_int>(status));
}

// clFFT keeps global state: set it up once per process and tear it down at exit.
struct ClfftLibrary {
  ClfftLibrary() {
    clfftSetupData setup;
    check_clfft(clfftInitSetupData(&setup), "clfftInitSetupData");
    check_clfft(clfftSetup(&setup), "clfftSetup");
  }
  ~ClfftLibrary() { clfftTeardown(); }
};
void ensure_clfft() { static ClfftLibrary library; }
std::mutex& clfft_mutex() {
  static std::mutex m;
  return m;
}

class ClfftInverse final : public InverseFft2d {
 public:
  ClfftInverse(DeviceState& device, int size) : InverseFft2d(device), size_(size) {
    std::lock_guard lock(clfft_mutex());
    ensure_clfft();
    std::size_t lengths[2] = {std::size_t(size), std::size_t(size)};
    check_clfft(clfftCreateDefaultPlan(&plan_, device.context.get(), CLFFT_2D, lengths), "clfftCreateDefaultPlan");
    check_clfft(clfftSetPlanPrecision(plan_, CLFFT_SINGLE), "clfftSetPlanPrecision");
    check_clfft(clfftSetLayout(plan_, CLFFT_HERMITIAN_INTERLEAVED, CLFFT_REAL), "clfftSetLayout");
    check_clfft(clfftSetResultLocation(plan_, CLFFT_OUTOFPLACE), "clfftSetResultLocation");
    std::size_t in_strides[2] = {1, std::size_t(size / 2 + 1)};
    std::size_t out_strides[2] = {1, std::size_t(size)};
    check_clfft(clfftSetPlanInStride(plan_, CLFFT_2D, in_strides), "clfftSetPlanInStride");
    check_clfft(clfftSetPlanOutStride(plan_, CLFFT_2D, out_strides), "clfftSetPlanOutStride");
    check_clfft(clfftSetPlanDistance(plan_, std::size_t(size / 2 + 1) * size, std::size_t(size) * size),
                "clfftSetPlanDistance");
    check_clfft(clfftSetPlanScale(plan_, CLFFT_BACKWARD, 1.0f), "clfftSetPlanScale");
    cl_command_queue q = device.queue.get();
    check_clfft(clfftBakePlan(plan_, 1, &q, nullptr, nullptr), "clfftBakePlan");
    result_ = create_buffer(device, CL_MEM_READ_WRITE, std::size_t(size) * size * sizeof(float), "inverse FFT result");
    std::size_t tmp = 0;
    check_clfft(clfftGetTmpBufSize(plan_, &tmp), "clfftGetTmpBufSize");
    if (tmp > 0) temp_ = create_buffer(device, CL_MEM_READ_WRITE, tmp, "clFFT scratch");
  }
  ~ClfftInverse() override {
    std::lock_guard lock(clfft_mutex());
    clfftDestroyPlan(&plan_);
  }

  void execute(cl_mem slice, std::size_t row_stride, Image& image, FrameTimes& times) override {
    auto t0 = Clock::now();
    cl_command_queue q = device_.queue.get();
    enqueue_transform(slice, row_stride);
    cl::check(clFinish(q), "clFinish(inverse FFT)");
    times.ifft_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    t0 = Clock::now();
    std::size_t buffer_origin[3] = {0, 0, 0}, host_origin[3] = {0, 0, 0};
    std::size_t region[3] = {sizeof(float) * image.width, std::size_t(image.height), 1};
    cl::check(
        clEnqueueReadBufferRect(q, result_.get(), CL_TRUE, buffer_origin, host_origin, region, sizeof(float) * size_, 0,
                                sizeof(float) * image.width, 0, image.pixels.data(), 0, nullptr, nullptr),
        "clEnqueueReadBufferRect(image)");
    times.crop_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }

  // Device to device: the transform and the crop are enqueued behind each other on the
  // in-order queue, and nothing is waited for.
  cl::Event execute_to_buffer(cl_mem slice, std::size_t row_stride, int width, int height, cl_mem out,
                              std::size_t offset, FrameTimes&) override {
    enqueue_transform(slice, row_stride);
    std::size_t src_origin[3] = {0, 0, 0}, dst_origin[3] = {offset, 0, 0};
    std::size_t region[3] = {sizeof(float) * std::size_t(width), std::size_t(height), 1};
    cl::Event done;
    cl::check(clEnqueueCopyBufferRect(device_.queue.get(), result_.get(), out, src_origin, dst_origin, region,
                                      sizeof(float) * size_, 0, sizeof(float) * std::size_t(width), 0, 0, nullptr,
                                      done.out()),
              "clEnqueueCopyBufferRect(image)");
    return done;
  }

  cl_mem_flags slice_flags() const override { return CL_MEM_READ_WRITE; }
  FftBackend backend() const override { return FftBackend::clfft; }

 private:
  void enqueue_transform(cl_mem slice, std::size_t row_stride) {
    cl_command_queue q = device_.queue.get();
    cl_mem out = result_.get();
    const std::size_t half = std::size_t(size_ / 2 + 1);
    if (row_stride != half) {
      // clFFT may overwrite a real transform's input: gather the half-plane into a copy.
      if (!half_copy_)
        half_copy_ =
            create_buffer(device_, CL_MEM_READ_WRITE, half * size_ * sizeof(cl_float2), "inverse FFT input copy");
      std::size_t src_origin[3] = {0, 0, 0}, dst_origin[3] = {0, 0, 0};
      std::size_t region[3] = {half * sizeof(cl_float2), std::size_t(size_), 1};
      cl::check(
          clEnqueueCopyBufferRect(q, slice, half_copy_.get(), src_origin, dst_origin, region,
                                  row_stride * sizeof(cl_float2), 0, half * sizeof(cl_float2), 0, 0, nullptr, nullptr),
          "clEnqueueCopyBufferRect(inverse FFT input)");
      slice = half_copy_.get();
    }
    check_clfft(clfftEnqueueTransform(plan_, CLFFT_BACKWARD, 1, &q, 0, nullptr, nullptr, &slice, &out, temp_.get()),
                "clfftEnqueueTransform");
  }

  int size_;
  clfftPlanHandle plan_ = 0;
  cl::Mem result_, temp_, half_copy_;
};

}  // namespace

std::unique_ptr<InverseFft2d> make_fftw_inverse(DeviceState& device, int size);

cl::Event InverseFft2d::execute_to_buffer(cl_mem input, std::size_t row_stride, int width, int height, cl_mem out,
                                          std::size_t offset, FrameTimes& times) {
  Image image(width, height);
  execute(input, row_stride, image, times);
  cl::Event done;
  cl::check(clEnqueueWriteBuffer(device_.queue.get(), out, CL_TRUE, offset, image.pixels.size() * sizeof(float),
                                 image.pixels.data(), 0, nullptr, done.out()),
            "clEnqueueWriteBuffer(image)");
  return done;
}

void InverseFft2d::execute_mapped(void*, float*, int, int, FrameTimes&) {
  fail(ErrorKind::Other, "internal: execute_mapped on a device FFT backend");
}

FftBackend resolve_fft_backend(const DeviceState& device, FftBackend requested) {
  if (requested != FftBackend::automatic) return requested;
  return device.info.is_cpu ? FftBackend::fftw : FftBackend::clfft;
}

std::unique_ptr<InverseFft2d> make_inverse_fft(DeviceState& device, FftBackend backend, int size) {
  if (resolve_fft_backend(device, backend) == FftBackend::fftw) return make_fftw_inverse(device, size);
  return std::make_unique<ClfftInverse>(device, size);
}

}  // namespace fwvr::detail
