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

}  // namespace

Range2 table_local_size(DeviceState& device, cl_kernel kernel, const char* name, Range2 global) {
  if (std::strcmp(name, "view_interp") == 0 && device.info.is_cpu) {
    // Found once per (device, n): the kernel's limit does not change between frames.
    auto key = std::make_pair(std::string(name), global);
    std::lock_guard lock(device.launch_mutex);
    auto it = device.launch_cache.find(key);
    if (it != device.launch_cache.end()) return it->second;
    return device.launch_cache[key] = whole_rows(device, kernel, global);
  }
  return {0, 0};
}

}  // namespace fwvr::detail
