#pragma once
// What an opened device holds: context, one in-order profiling queue, and a cache of
// programs built from the embedded kernel sources (keyed by file and build options).
#include <CL/cl.h>

#include <array>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "cl/cl_handles.hpp"
#include "fwvr/device.hpp"

namespace fwvr::detail {

struct DeviceState {
  DeviceInfo info;
  cl_platform_id platform = nullptr;
  cl_device_id device = nullptr;
  cl::Context context;
  cl::Queue queue;

  // Builds (once) the program from embedded kernels/<file> with `options`; a build
  // failure throws Error(Device) carrying the compiler log.
  cl_program program(const std::string& file, const std::string& options);
  cl::Kernel kernel(const std::string& file, const std::string& options, const char* name);
  // Programs this device took from the binary cache (cl/program_cache.hpp) instead of source.
  std::size_t programs_from_cache() const { return from_cache_; }

  // Work-groups the launch table chose, by (kernel name, global range): launch_table.cpp.
  std::mutex launch_mutex;
  std::map<std::pair<std::string, std::array<std::size_t, 2>>, std::array<std::size_t, 2>> launch_cache;

 private:
  std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, cl::Program> programs_;
  std::size_t from_cache_ = 0;
};

// Device buffer of `bytes`; flags as for clCreateBuffer. Names the purpose on failure.
cl::Mem create_buffer(DeviceState& state, cl_mem_flags flags, std::size_t bytes, const char* purpose,
                      void* host = nullptr);
// Milliseconds between an event's start and end (profiling queue).
double event_ms(cl_event event);

}  // namespace fwvr::detail
