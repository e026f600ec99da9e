#pragma once
// Shared fixtures for the tests: one OpenCL device per test process (opening a
// context and compiling kernels is the slow part on PoCL), and small helpers.
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "fwvr/device.hpp"
#include "fwvr/image.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::test {

inline Device& device() {
  static Device d = Device::open();
  return d;
}

inline std::string data_file(const char* name) { return (std::filesystem::path(FWVR_DATA_DIR) / name).string(); }
inline bool have_data() {
  return std::filesystem::exists(data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr"));
}

// A built-in phantom's voxels ("phantom:shepp-logan:32"); throws on a spec that is not one.
inline Volume phantom_volume(const char* spec) {
  Phantom phantom;
  Volume volume;
  if (!parse_phantom_spec(spec, phantom, volume)) throw std::invalid_argument(std::string("not a phantom: ") + spec);
  return volume;
}

inline double max_abs(const Image& a) {
  double m = 0;
  for (float v : a.pixels) m = std::max(m, double(std::fabs(v)));
  return m;
}

}  // namespace fwvr::test
