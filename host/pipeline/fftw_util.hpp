#pragma once
// FFTW3 (single precision) set-up shared by the 3-D preprocessing FFT and the 2-D
// inverse-FFT backend: threads initialised once, planner calls serialised (FFTW's
// planner is not thread-safe), aligned buffers owned by RAII.
#include <fftw3.h>

#include <cstddef>
#include <memory>
#include <mutex>

namespace fwvr::detail {

std::mutex& fftw_planner_mutex();
void fftw_use_threads();  // idempotent; uses the OpenMP thread count

struct FftwFree {
  void operator()(void* p) const { fftwf_free(p); }
};
template <typename T>
using FftwBuffer = std::unique_ptr<T[], FftwFree>;
template <typename T>
FftwBuffer<T> fftw_alloc(std::size_t count) {
  void* p = fftwf_malloc(count * sizeof(T));
  if (!p) throw std::bad_alloc();
  return FftwBuffer<T>(static_cast<T*>(p));
}

struct FftwPlanDeleter {
  void operator()(fftwf_plan p) const {
    if (p) fftwf_destroy_plan(p);
  }
};
using FftwPlan = std::unique_ptr<std::remove_pointer_t<fftwf_plan>, FftwPlanDeleter>;

}  // namespace fwvr::detail
