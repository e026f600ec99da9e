#pragma once
// The 2-D real-to-complex FFT of one padded plane of stage 1 (P_y rows of 2·hx floats, in
// place, FFTW's r2c layout: row cy holds bins cx = 0 .. hx-1), in one of three ways:
//  - whole: FFTW's 2-D plan (every bin);
//  - kept columns: for compact planes whose kept values lie in few columns cx (a view plane
//    holding the y and z axes, e.g. LL), the x FFTs of the rows that hold voxels and the y
//    FFTs of the kept columns only;
//  - kept rows: values in few rows cy (a plane holding x and z, e.g. AP), an r2c along y of
//    the columns that hold voxels, then the x FFTs of the kept rows (a row ky > P_y/2 from the
//    conjugate of P_y - ky).
// A split sums in another order than FFTW's 2-D plan: its values agree to float rounding, not
// to the bit. Bins outside the kept columns / rows are left undefined.
#include <complex>
#include <cstdint>
#include <vector>

#include "pipeline/fftw_util.hpp"

namespace fwvr::detail {

class PlaneFft {
 public:
  // A plane of P_x × P_y with voxels in nx × ny (x in [0, nx - nx/2) ∪ [P_x - nx/2, P_x),
  // likewise y; the rest is zeros), run by up to `threads` threads at once. `keep` (ascending
  // offsets cy·hx + cx): the bins needed, or null for all. FFTW planning time adds to *plan_ms.
  PlaneFft(long px, long py, long nx, long ny, const std::vector<std::int64_t>* keep, int threads, double* plan_ms);
  // Transforms `plane` in place; `thread` < threads names the caller's scratch.
  void run(float* plane, int thread) const;
  // The split modes' plane must be `scratch(thread)` (planned at its alignment); the whole
  // mode takes any plane of alignment() (FFTW's alignment class of what it was planned on).
  float* scratch(int thread) const;
  int alignment() const { return alignment_; }
  bool split() const { return !kept_cx_.empty() || !kept_cy_.empty(); }

 private:
  void plan_whole(double* plan_ms);
  void plan_kept_columns(double* plan_ms);
  void plan_kept_rows(double* plan_ms);
  long px_, py_, nx_, ny_, hx_, row_;
  int alignment_ = 0;
  std::vector<long> kept_cx_, kept_cy_;                                 // one of them set in a split mode
  std::vector<FftwBuffer<std::complex<float>>> plane_, ytrans_, line_;  // per thread
  FftwPlan whole_, rows_low_, rows_high_, column_, cols_low_, cols_high_, line_plan_;
};

}  // namespace fwvr::detail
