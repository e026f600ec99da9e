#include "fwvr/validation.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace fwvr::validation {
namespace {

// Small kernel-provided files only: read at most 64 KiB.
std::string slurp(const char* path) {
  std::ifstream in(path);
  if (!in) return {};
  std::string s(1 << 16, '\0');
  in.read(s.data(), std::streamsize(s.size()));
  s.resize(std::size_t(in.gcount()));
  return s;
}

bool parse_bytes(const std::string& text, std::size_t& out) {
  const char* p = text.c_str();
  char* end = nullptr;
  const unsigned long long v = std::strtoull(p, &end, 10);
  if (end == p) return false;  // "max" (no limit) or empty
  out = std::size_t(v);
  return true;
}

}  // namespace

HostMemory available_host_memory_from(const std::string& meminfo, const std::string& cg2_max,
                                      const std::string& cg2_current, const std::string& cg1_limit,
                                      const std::string& cg1_usage) {
  HostMemory m;
  std::istringstream lines(meminfo);
  std::string key;
  std::size_t kb = 0;
  while (lines >> key) {
    if (key == "MemAvailable:" && lines >> kb) {
      m.available = kb * 1024;
      m.limited_by = "MemAvailable";
      break;
    }
    lines.ignore(1 << 20, '\n');
  }
  auto cap = [&](const std::string& limit_text, const std::string& used_text, const char* name) {
    std::size_t limit = 0, used = 0;
    if (!parse_bytes(limit_text, limit)) return;
    // cgroup v1 reports "no limit" as a huge page-rounded number.
    if (limit >= (std::size_t(1) << 62)) return;
    parse_bytes(used_text, used);
    const std::size_t room = used < limit ? limit - used : 0;
    if (room < m.available) {
      m.available = room;
      m.limited_by = name;
    }
  };
  cap(cg2_max, cg2_current, "cgroup v2");
  cap(cg1_limit, cg1_usage, "cgroup v1");
  return m;
}

HostMemory available_host_memory() {
  // cgroup v2: this process's group, from the "0::/path" line of /proc/self/cgroup.
  // cgroup v1: the "N:memory:/path" line, under /sys/fs/cgroup/memory.
  std::string dir2 = "/sys/fs/cgroup", dir1 = "/sys/fs/cgroup/memory";
  std::istringstream groups(slurp("/proc/self/cgroup"));
  for (std::string line; std::getline(groups, line);) {
    if (line.find("..") != std::string::npos) continue;
    if (line.rfind("0::", 0) == 0) dir2 += line.substr(3);
    if (const auto at = line.find(":memory:"); at != std::string::npos) dir1 += line.substr(at + 8);
  }
  auto read = [](const std::string& p) { return slurp(p.c_str()); };
  HostMemory m =
      available_host_memory_from(read("/proc/meminfo"), read(dir2 + "/memory.max"), read(dir2 + "/memory.current"),
                                 read(dir1 + "/memory.limit_in_bytes"), read(dir1 + "/memory.usage_in_bytes"));
  return m;
}

}  // namespace fwvr::validation
