#pragma once
// Device binaries of the built kernel programs, kept between processes in the cache
// directory (pipeline/cache_file.hpp). A program built from source costs PoCL 60-150 ms
// per process even when its own cache holds the result: it runs the compiler's
// preprocessor over the source to key that cache. From our binary, the build skips it.
// Best effort, like the other caches: a missing, damaged or foreign file, or a binary the
// driver refuses, falls back to the source build and is written anew.
#include <CL/cl.h>

#include <string>

#include "fwvr/device.hpp"

namespace fwvr::detail {

// What a binary is valid for: the platform, device (its OpenCL version string names PoCL's
// target CPU) and driver, the build options and the sources themselves (so an edited kernel
// or another driver version never reuses a file).
std::string program_cache_key(const DeviceInfo& device, const std::string& options, const std::string& source);
// The cache file for a key ("" when there is no cache directory).
std::string program_cache_path(const std::string& file, const std::string& key);
// The program built from the file at `path` if it holds `key` and the driver accepts its
// binary; nullptr otherwise.
cl_program load_program_binary(cl_context context, cl_device_id device, const std::string& path, const std::string& key,
                               const std::string& options);
// Writes a built program's binary for `key` to `path`.
void store_program_binary(cl_program program, const std::string& path, const std::string& key);

}  // namespace fwvr::detail
