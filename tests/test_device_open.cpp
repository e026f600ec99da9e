// Device::open from several threads at once, in a fresh process (ctest runs each case in its
// own): before the enumeration was serialised, the ICD loader's first initialisation raced
// and one thread saw "no OpenCL device found".
#include <catch2/catch.hpp>

#include <string>
#include <thread>
#include <vector>

#include "fwvr/device.hpp"

TEST_CASE("Device::open succeeds in every one of several threads started at once", "[device]") {
  constexpr int kThreads = 4;
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i)
    threads.emplace_back([&errors, i] {
      try {
        fwvr::Device device = fwvr::Device::open();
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
