#include "cli/run_outputs.hpp"

#include <algorithm>
#include <system_error>

namespace fwvr::cli {

void RunOutputs::make_dirs(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> missing;
  for (fs::path p = dir; !p.empty() && !fs::exists(p); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir);
  dirs_.insert(dirs_.end(), missing.begin(), missing.end());  // deepest first
}

void RunOutputs::wrote(const std::string& path) { files_.emplace_back(path); }

RunOutputs::~RunOutputs() { discard(); }

void RunOutputs::discard() {
  if (kept_) return;
  kept_ = true;
  std::error_code ec;
  for (const auto& f : files_) std::filesystem::remove(f, ec);
  for (const auto& d : dirs_) std::filesystem::remove(d, ec);  // fails harmlessly if not empty
}

}  // namespace fwvr::cli
