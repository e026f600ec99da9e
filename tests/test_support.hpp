#pragma once
// Shared fixtures for the tests: one OpenCL device per test process (opening a
// context and compiling kernels is the slow part on PoCL), and small helpers.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "fwvr/device.hpp"
#include "fwvr/image.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::test {

inline Device& device() {
  static Device d = Device::open();
  return d;
}

// The real CT data: $FWVR_DATA_DIR when set (e.g. /nonexistent to see the suite without it),
// else the compiled-in ../shared/data beside the checkout.
inline std::string data_dir() {
  const char* env = std::getenv("FWVR_DATA_DIR");
  return env && *env ? std::string(env) : std::string(FWVR_DATA_DIR);
}
inline std::string data_file(const char* name) { return (std::filesystem::path(data_dir()) / name).string(); }
inline bool have_data() {
  return std::filesystem::exists(data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr")) &&
         std::filesystem::exists(data_file("ct_head_invesalius_0051_256x256x108_int16le.nhdr"));
}
inline std::string no_data_reason() { return "the real CT data is not in " + data_dir() + " (FWVR_DATA_DIR)"; }

// Skips. Catch2 v2 has no skip, so a test that lacks data or a dependency would pass
// silently. CTest runs each test case in its own process (catch_discover_tests) with
// FWVR_TEST_SKIP_CODE=77 in the environment and SKIP_RETURN_CODE 77: the process prints
// one "SKIPPED: <reason>" line and exits 77, which CTest reports as skipped ("Not Run").
// Run directly (the whole binary, check-memory.sh, a debugger) nothing exits: the line is
// printed, the test case returns, and main() lists every skip after Catch's summary.
inline std::vector<std::string>& skipped_tests() {
  static std::vector<std::string> list;
  return list;
}
inline void skip_test(const std::string& reason) {
  std::printf("SKIPPED: %s\n", reason.c_str());
  std::fflush(stdout);
  if (const char* code = std::getenv("FWVR_TEST_SKIP_CODE"); code && *code) {
    std::fflush(stderr);
    std::_Exit(std::atoi(code));  // no destructors: the OpenCL runtime is torn down by the OS
  }
  skipped_tests().push_back(Catch::getResultCapture().getCurrentTestName() + ": " + reason);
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

// Skips the enclosing test case (see skip_test): use in the TEST_CASE body itself.
#define FWVR_SKIP(reason)            \
  do {                               \
    ::fwvr::test::skip_test(reason); \
    WARN("SKIPPED: " << (reason));   \
    return;                          \
  } while (false)
