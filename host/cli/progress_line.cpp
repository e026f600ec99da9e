#include "cli/progress_line.hpp"

#include <unistd.h>

#include <cstdio>

namespace fwvr::cli {
namespace {
using Clock = std::chrono::steady_clock;
// Quiet for short runs (a line that flashes by is noise) and at most ~10 redraws a second.
constexpr auto kFirstAfter = std::chrono::milliseconds(500);
constexpr auto kEvery = std::chrono::milliseconds(100);
}  // namespace

ProgressLine::ProgressLine(std::size_t total)
    : total_(total), terminal_(total > 1 && ::isatty(STDERR_FILENO) == 1), start_(Clock::now()), last_(start_) {}

ProgressLine::~ProgressLine() {
  if (drawn_) std::fputc('\n', stderr);
}

void ProgressLine::done(std::size_t count) {
  if (!terminal_) return;
  const auto now = Clock::now();
  if (now - start_ < kFirstAfter || (now - last_ < kEvery && count < total_)) return;
  last_ = now;
  drawn_ = true;
  std::fprintf(stderr, "\rfwvr: view %zu/%zu", count, total_);
  std::fflush(stderr);
}

}  // namespace fwvr::cli
