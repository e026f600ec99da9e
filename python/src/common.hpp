#pragma once
// Shared pieces of the fwvr._fwvr module: the Volume wrapper, the default device, the image
// geometry from Python's size/pixel arguments, and ndarray helpers.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fwvr/device.hpp"
#include "fwvr/render.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::py {
namespace nb = nanobind;
using namespace nb::literals;

// A Volume as Python sees it: the library's Volume, and the NumPy array whose buffer it
// reads (Volume::external) when it was made from one without a copy.
struct PyVolume {
  Volume volume;
  nb::object owner;  // the array behind volume.external (None when volume owns its voxels)
  std::string value_map = "none";
};

// The Python Device: shared so renderers keep it alive.
struct PyDevice {
  std::shared_ptr<Device> device;
};

// device=None → one process-wide default (FWVR_DEVICE, else device 0), opened on first use.
std::shared_ptr<Device> device_or_default(const PyDevice* device);

// size: None, W or (W, H); pixel: None or Δ (world units). None keeps the default geometry;
// a pixel alone keeps its field of view (as the CLI's --pixel).
ImageGeometry image_geometry(const ImageGeometry& fallback, const nb::object& size, const nb::object& pixel);

// The renderers' SpectrumOptions from the Python keywords, planned for the tolerance as the
// CLI's render plans them (fwvr::plan_accuracy); the plan is returned in `plan_dict`.
struct PlanArgs {
  std::optional<double> tol;
  std::optional<std::string> kernel;
  std::optional<double> pad;
  double views = 1;
  int taper = 0;
  bool crop = false;
  std::string precision = "float32";
};
SpectrumOptions planned_options(const Volume& volume, const PlanArgs& args, const DeviceInfo& device,
                                nb::dict& plan_dict);

// A NumPy array that owns `pixels` (moved, no copy), shaped (rows, cols).
nb::ndarray<nb::numpy, float> image_array(std::vector<float>&& pixels, std::size_t rows, std::size_t cols);

// Stage times as a plain dict {"slice_ms": ..., "total_ms": ...}.
nb::dict times_dict(const StageTimes& times);

void bind_volume(nb::module_& m);
void bind_renderer(nb::module_& m);
void bind_progressive(nb::module_& m);

}  // namespace fwvr::py
