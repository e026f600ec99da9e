#pragma once
// OpenCL device discovery and selection. The context, queue and compiled programs
// live behind a pimpl so the public headers need no OpenCL headers.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "fwvr/cl_types.hpp"
#include "fwvr/export.hpp"

namespace fwvr {

struct FWVR_API DeviceInfo {
  int index = 0;  // position in the flat list over all platforms
  std::string platform;
  std::string name;
  std::string type;     // CPU, GPU, ACCELERATOR, ...
  std::string version;  // OpenCL version string of the device
  std::string driver;
  std::size_t global_memory = 0;
  std::size_t max_allocation = 0;
  unsigned compute_units = 0;
  bool is_cpu = false;
};

// Every device of every platform, in a stable order (platform, then device).
FWVR_API std::vector<DeviceInfo> list_devices();

class Device;
namespace detail {
struct DeviceState;
DeviceState& state_of(const Device& device);  // the library's own access (hidden symbol)
}  // namespace detail

class FWVR_API Device {
 public:
  // selector: "" (then env FWVR_DEVICE, else device 0), an index, or a case-insensitive
  // substring of "platform name / device name". Unknown selector → Error(Usage).
  static Device open(const std::string& selector = "");
  // An application's own OpenCL objects, shared rather than taken over: the library holds
  // its own references (clRetain*) while the Device lives, and every command it issues goes
  // to `queue` (in order, as OpenCL orders one queue). Kernels are built for `device` in
  // `context`. A queue without CL_QUEUE_PROFILING_ENABLE works; the device-side stage
  // times then read 0. Error(Usage) when the queue does not belong to the context/device.
  static Device wrap(ClContext context, ClDeviceId device, ClQueue queue);

  const DeviceInfo& info() const;
  ClContext context() const;  // the context and queue the library uses (not retained for you)
  ClQueue queue() const;

 private:
  friend detail::DeviceState& detail::state_of(const Device& device);
  explicit Device(std::shared_ptr<detail::DeviceState> state) : state_(std::move(state)) {}
  std::shared_ptr<detail::DeviceState> state_;
};

}  // namespace fwvr
