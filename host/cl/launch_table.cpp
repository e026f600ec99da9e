// Per-device work-group choices, from the benchmarks (bench/results/REPORT.md). A kernel
// not listed here, or a device the entry does not cover, gets the runtime's choice.
#include <cstring>

#include "cl/launch.hpp"

namespace fwvr::detail {
namespace {

// view_interp on a CPU device: whole rows per work-group, as few groups as the device allows
// but at least two (both cores). Left to itself PoCL cuts the tiny n × n range into many
// groups whose dispatch dominates the frame (the interp study halved the kernel time with
// this). GPUs schedule small groups well: their runtime's choice stands.
Range2 whole_rows(DeviceState& device, cl_kernel kernel, Range2 global) {
  std::size_t max_group = 0;
  cl::check(
      clGetKernelWorkGroupInfo(kernel, device.device, CL_KERNEL_WORK_GROUP_SIZE, sizeof max_group, &max_group, nullptr),
      "clGetKernelWorkGroupInfo");
  const std::size_t n = global[0];
  std::size_t rows = 0;
  for (std::size_t d = 1; d <= global[1] / 2; ++d)
    if (global[1] % d == 0 && n * d <= max_group) rows = d;
  return rows ? Range2{n, rows} : Range2{0, 0};
}

// extract_slice: 32×1 work-items (a warp on NVIDIA; 32×4 slice points), over a range the
// caller pads to it: M/2+1 is odd, and left to itself a runtime may pick a group that divides
// it (7 or 31 for M = 432). On PoCL square tiles of points (16×4 work-items, 16×16 points)
// measured no faster: the gather's misses are the slab's compulsory lines, which any order
// fetches once (bench, 512³ phantom). A device whose limit for the kernel is below 32 gets
// the runtime's choice.
Range2 slice_columns(DeviceState& device, cl_kernel kernel) {
  std::size_t max_group = 0;
  cl::check(
      clGetKernelWorkGroupInfo(kernel, device.device, CL_KERNEL_WORK_GROUP_SIZE, sizeof max_group, &max_group, nullptr),
      "clGetKernelWorkGroupInfo");
  return max_group >= 32 ? Range2{32, 1} : Range2{0, 0};
}

}  // namespace

Range2 table_local_size(DeviceState& device, cl_kernel kernel, const char* name, Range2 global) {
  const bool interp = std::strcmp(name, "view_interp") == 0 && device.info.is_cpu;
  const bool slice = std::strcmp(name, "extract_slice") == 0;
  if (!interp && !slice) return {0, 0};
  // Found once per (device, kernel, range): the kernel's limit does not change between frames.
  auto key = std::make_pair(std::string(name), global);
  std::lock_guard lock(device.launch_mutex);
  auto it = device.launch_cache.find(key);
  if (it != device.launch_cache.end()) return it->second;
  return device.launch_cache[key] = interp ? whole_rows(device, kernel, global) : slice_columns(device, kernel);
}

}  // namespace fwvr::detail
