#pragma once
// Where a command's wall time goes, phase by phase from main(): what `--json` reports as
// "process" (options, device open, volume load, preprocessing, frames, output ...), so the
// start-up a user pays is visible beside the in-process frame times.
#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace fwvr::cli {

class ProcessPhases {
 public:
  // The time since the previous mark (or main()) was spent in `phase`; repeated phases add up.
  void mark(const std::string& phase);
  // A phase measured elsewhere (e.g. inside the library) that lies within a marked one.
  void detail(const std::string& phase, double ms);
  // {"phases_ms": {...}, "detail_ms": {...}, "since_main_ms": ...}
  nlohmann::json to_json() const;

 private:
  friend ProcessPhases& process_phases();
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_ = start_;
  std::vector<std::pair<std::string, double>> phases_, details_;
};

// The process's one instance, started by the first call (main() makes it first).
ProcessPhases& process_phases();

}  // namespace fwvr::cli
