#pragma once
// fwvr::SpectrumOptions split by concern, as the preprocessing stages consume them: each stage
// takes the part it reads, so a new option of one concern touches the stages of that concern
// only. build_device_spectrum (and the planners) derive them from the public struct.
#include <array>
#include <vector>

#include "fwvr/render.hpp"

namespace fwvr::detail {

// The spectrum kernel and its pre-weight (deapodisation, the B-spline prefilter).
struct KernelOptions {
  SpectrumKernel kernel = SpectrumKernel::es4;
  double es_beta = 0;
  bool deapodize = true;
  bool prefilter = true;
};

// How the volume becomes the stored spectrum: taper, crop, padding and storage precision.
struct StorageOptions {
  int taper_planes = 0;
  bool crop = false;
  float crop_threshold = 0.0f;
  double pad = 0.2;
  std::array<double, 3> pad_axes{-1.0, -1.0, -1.0};
  bool cubic_padding = false;
  Precision precision = Precision::float32;
  std::array<int, 3> quant_block{8, 8, 8};
};

// Which bins are built, and where: a partition's part, or the known views' bins.
struct ScopeOptions {
  const SpectrumPartition* partition = nullptr;    // null: the whole spectrum here
  const std::vector<View>* known_views = nullptr;  // null or empty: any view
  ImageGeometry known_geometry{};
  bool known() const { return known_views && !known_views->empty(); }
};

inline KernelOptions kernel_options(const SpectrumOptions& o) {
  return {o.kernel, o.es_beta, o.deapodize, o.prefilter};
}
inline StorageOptions storage_options(const SpectrumOptions& o) {
  return {o.taper_planes, o.crop, o.crop_threshold, o.pad, o.pad_axes, o.cubic_padding, o.precision, o.quant_block};
}
inline ScopeOptions scope_options(const SpectrumOptions& o) {
  return {o.partition.get(), &o.known_views, o.known_geometry};
}

}  // namespace fwvr::detail
