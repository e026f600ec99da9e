#include "pipeline/fftw_util.hpp"

#include <omp.h>

namespace fwvr::detail {

std::mutex& fftw_planner_mutex() {
  static std::mutex m;
  return m;
}

void fftw_use_threads() {
  static std::once_flag once;
  std::call_once(once, [] { fftwf_init_threads(); });
  fftwf_plan_with_nthreads(omp_get_max_threads());
}

}  // namespace fwvr::detail
