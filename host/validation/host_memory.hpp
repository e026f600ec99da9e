#pragma once
// How much host memory this process may still use: the smaller of the kernel's estimate of
// available memory (MemAvailable in /proc/meminfo, which counts reclaimable cache) and the
// room left under the cgroup's limit (v2 memory.max − memory.current, or v1
// memory.limit_in_bytes − memory.usage_in_bytes). Total RAM is the wrong bound: in a
// container or on a busy machine the OOM killer acts long before it is reached.
#include <cstddef>
#include <string>

namespace fwvr::validation {

struct HostMemory {
  std::size_t available = std::size_t(-1);  // bytes; size_t(-1) when nothing could be read
  std::string limited_by;                   // "MemAvailable", "cgroup v2", "cgroup v1" or ""
};

HostMemory available_host_memory();

// The same computation from given file contents (tests): empty strings mean "absent".
HostMemory available_host_memory_from(const std::string& meminfo, const std::string& cg2_max, const std::string& cg2_current,
                                      const std::string& cg1_limit, const std::string& cg1_usage);

}  // namespace fwvr::validation
