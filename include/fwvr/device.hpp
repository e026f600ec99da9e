#pragma once
// OpenCL device discovery and selection. The context, queue and compiled programs
// live behind a pimpl so the public headers need no OpenCL headers.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace fwvr {

struct DeviceInfo {
  int index = 0;              // position in the flat list over all platforms
  std::string platform;
  std::string name;
  std::string type;           // CPU, GPU, ACCELERATOR, ...
  std::string version;        // OpenCL version string of the device
  std::string driver;
  std::size_t global_memory = 0;
  std::size_t max_allocation = 0;
  unsigned compute_units = 0;
  bool is_cpu = false;
};

// Every device of every platform, in a stable order (platform, then device).
std::vector<DeviceInfo> list_devices();

namespace detail { struct DeviceState; }

class Device {
 public:
  // selector: "" (then env FWVR_DEVICE, else device 0), an index, or a case-insensitive
  // substring of "platform name / device name". Unknown selector → Error(Usage).
  static Device open(const std::string& selector = "");

  const DeviceInfo& info() const;
  detail::DeviceState& state() const { return *state_; }

 private:
  explicit Device(std::shared_ptr<detail::DeviceState> state) : state_(std::move(state)) {}
  std::shared_ptr<detail::DeviceState> state_;
};

}  // namespace fwvr
