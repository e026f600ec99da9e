#include "cli/resident_memory.hpp"

#include <cstring>
#include <fstream>
#include <string>

namespace fwvr::cli {

std::size_t proc_status_bytes(const char* field) {
  std::ifstream status("/proc/self/status");
  const std::size_t n = std::strlen(field);
  for (std::string line; std::getline(status, line);)
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':')
      return std::size_t(std::stoull(line.substr(n + 1))) * 1024;  // "VmRSS:   123456 kB"
  return 0;
}

}  // namespace fwvr::cli
