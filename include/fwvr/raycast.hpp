#pragma once
// The spatial-domain peer of FVR: X-ray images by ray marching (O(N³) per view), with
// the same conventions and output as FvrRenderer — the reference FVR is meant to beat,
// and a cross-check of it on real data at oblique views.
#include <memory>

#include "fwvr/device.hpp"
#include "fwvr/export.hpp"
#include "fwvr/image.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

struct FWVR_API RaycastOptions {
  double step = 0;     // world units per sample; 0 = half the smallest voxel spacing
  bool cubic = false;  // Catmull–Rom instead of trilinear sampling
};

namespace detail {
class RaycastImpl;
}

class FWVR_API RayCaster {
 public:
  RayCaster(Device& device, const Volume& volume, const RaycastOptions& options = {});
  ~RayCaster();
  RayCaster(RayCaster&&) noexcept;
  RayCaster& operator=(RayCaster&&) noexcept;

  // `kernel_ms` (optional): device time of the ray-marching kernel.
  Image render(const View& view, const ImageGeometry& geometry, double* kernel_ms = nullptr);
  double step() const;
  double upload_ms() const;

 private:
  std::unique_ptr<detail::RaycastImpl> impl_;
};

}  // namespace fwvr
