#include "cli/process_phases.hpp"

namespace fwvr::cli {
namespace {
double ms_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
void add(std::vector<std::pair<std::string, double>>& list, const std::string& name, double ms) {
  for (auto& [n, v] : list)
    if (n == name) {
      v += ms;
      return;
    }
  list.emplace_back(name, ms);
}
}  // namespace

ProcessPhases& process_phases() {
  static ProcessPhases phases;
  return phases;
}

void ProcessPhases::mark(const std::string& phase) {
  const auto now = std::chrono::steady_clock::now();
  add(phases_, phase, ms_between(last_, now));
  last_ = now;
}

void ProcessPhases::detail(const std::string& phase, double ms) { add(details_, phase, ms); }

nlohmann::json ProcessPhases::to_json() const {
  nlohmann::json phases = nlohmann::json::object(), details = nlohmann::json::object();
  for (const auto& [n, v] : phases_) phases[n] = v;
  for (const auto& [n, v] : details_) details[n] = v;
  return {{"phases_ms", phases},
          {"detail_ms", details},
          {"since_main_ms", ms_between(start_, std::chrono::steady_clock::now())}};
}

}  // namespace fwvr::cli
