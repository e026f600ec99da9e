// The stage names of the timing structs, once for every report.
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/render.hpp"

namespace fwvr {

StageTimes stage_times(const PreprocessTimes& t) {
  return {{"plane_stage_ms", t.plane_stage_ms},
          {"column_fft_ms", t.column_fft_ms},
          {"upload_ms", t.upload_ms},
          {"total_ms", t.total_ms}};
}
StageTimes stage_times(const FrameTimes& t) {
  return {{"tables_ms", t.tables_ms},
          {"slice_ms", t.slice_ms},
          {"ifft_ms", t.ifft_ms},
          {"crop_ms", t.crop_ms},
          {"total_ms", t.total_ms}};
}
StageTimes stage_times(const WaveletTimes& t) {
  return {{"slice_ms", t.slice_ms}, {"expand_ms", t.expand_ms}, {"fwd_ms", t.fwd_ms},
          {"fwr_ms", t.fwr_ms},     {"ifft_ms", t.ifft_ms},     {"total_ms", t.total_ms}};
}

}  // namespace fwvr
