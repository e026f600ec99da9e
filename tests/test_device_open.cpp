// Device::open from several threads at once, in a fresh process (ctest runs each case in its
// own): before the enumeration was serialised, the ICD loader's first initialisation raced
// and one thread saw "no OpenCL device found".
#include <catch2/catch.hpp>

#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "fwvr/device.hpp"
#include "test_support.hpp"

TEST_CASE("Device::open succeeds in every one of several threads started at once", "[device]") {
#if defined(__SANITIZE_ADDRESS__)
  // PoCL started on a thread other than the main one trips AddressSanitizer's own CHECK
  // ("unable to unmap", sanitizer_posix.cpp) when that thread ends: the check runs in the
  // Release suite only.
  FWVR_SKIP("under AddressSanitizer (PoCL started off the main thread trips its unmap CHECK)");
#endif
  constexpr int kThreads = 2;
  std::vector<std::string> errors(kThreads);
  // Closed on this thread, after the others ended (as the renderers' users do).
  std::vector<std::optional<fwvr::Device>> devices(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i)
    threads.emplace_back([&errors, &devices, i] {
      try {
        devices[std::size_t(i)].emplace(fwvr::Device::open());
      } catch (const std::exception& e) {
        errors[std::size_t(i)] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  for (int i = 0; i < kThreads; ++i) {
    INFO("thread " << i);
    CHECK(errors[std::size_t(i)].empty());
  }
}
