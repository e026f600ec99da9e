#pragma once
// A progress line for long multi-view runs: "fwvr: view 12/300" rewritten in place on
// stderr, only when stderr is a terminal and the run has lasted long enough to want one.
#include <chrono>
#include <cstddef>

namespace fwvr::cli {

class ProgressLine {
 public:
  explicit ProgressLine(std::size_t total);
  ~ProgressLine();  // ends the line, if one was drawn
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  void done(std::size_t count);  // `count` views are finished

 private:
  std::size_t total_;
  bool terminal_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace fwvr::cli
