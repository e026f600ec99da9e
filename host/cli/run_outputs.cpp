#include "cli/run_outputs.hpp"

#include <algorithm>
#include <mutex>
#include <set>
#include <system_error>

#include "fwvr/error.hpp"

namespace fwvr::cli {

namespace {
// One lock for every RunOutputs' state and the set of live ones; recursive, since a write
// callback may itself record outputs.
std::recursive_mutex& lock() {
  static std::recursive_mutex m;
  return m;
}
std::set<RunOutputs*>& live() {
  static std::set<RunOutputs*> s;
  return s;
}
}  // namespace

RunOutputs::RunOutputs() {
  std::lock_guard<std::recursive_mutex> hold(lock());
  live().insert(this);
}

RunOutputs::~RunOutputs() {
  std::lock_guard<std::recursive_mutex> hold(lock());
  discard_locked();
  live().erase(this);
}

void RunOutputs::make_dirs(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::lock_guard<std::recursive_mutex> hold(lock());
  // An output directory that exists as something else (a FIFO, a device, a file) is refused
  // like an output file over a non-regular file (exit 2), not replaced or written into.
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    fail(ErrorKind::Usage, dir.string() + ": output directory exists and is not a directory; refusing to replace it");
  std::vector<fs::path> missing;
  for (fs::path p = dir; !p.empty() && !fs::exists(p); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir);
  dirs_.insert(dirs_.end(), missing.begin(), missing.end());  // deepest first
}

void RunOutputs::write(const std::string& path, const std::function<void()>& write_it) {
  std::lock_guard<std::recursive_mutex> hold(lock());
  write_it();
  files_.emplace_back(path);
}

void RunOutputs::wrote(const std::string& path) {
  std::lock_guard<std::recursive_mutex> hold(lock());
  files_.emplace_back(path);
}

void RunOutputs::keep() {
  std::lock_guard<std::recursive_mutex> hold(lock());
  kept_ = true;
}

void RunOutputs::discard() {
  std::lock_guard<std::recursive_mutex> hold(lock());
  discard_locked();
}

void RunOutputs::discard_locked() {
  if (kept_) return;
  kept_ = true;
  std::error_code ec;
  for (const auto& f : files_) std::filesystem::remove(f, ec);
  for (const auto& d : dirs_) std::filesystem::remove(d, ec);  // fails harmlessly if not empty
}

std::size_t RunOutputs::discard_all_and_hold() {
  lock().lock();  // never released: the process exits holding it
  std::size_t removed = 0;
  for (RunOutputs* o : live()) {
    if (!o->kept_) removed += o->files_.size();
    o->discard_locked();
  }
  return removed;
}

}  // namespace fwvr::cli
