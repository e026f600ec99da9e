#pragma once
// Image comparison metrics of docs/contract.md. `a` is the image under test, `b` the reference.
#include <vector>

#include "fwvr/export.hpp"
#include "fwvr/image.hpp"

namespace fwvr {

FWVR_API double rel_l2(const Image& a, const Image& b);  // ‖a-b‖₂ / ‖b‖₂

struct FWVR_API GreyStats {
  double grey_linf = 0;            // max |a-b| in grey values
  double grey_rms = 0;             // sqrt(mean((a-b)²))
  double within5 = 0;              // fraction of pixels with |a-b| ≤ 5 grey values
  std::vector<double> cumulative;  // cumulative[g] = fraction with |a-b| ≤ g, g = 0..255
};
// Grey values: the linear map taking min(b) → 0 and max(b) → 255, applied to both images.
FWVR_API GreyStats grey_stats(const Image& a, const Image& b);

}  // namespace fwvr
