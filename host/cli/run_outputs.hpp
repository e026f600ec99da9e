#pragma once
// The rule for commands that write several files (render --views, progressive, orbit,
// client, precompute): a run that fails part-way, or is interrupted by SIGINT or SIGTERM,
// removes every file it wrote and every directory it created, so it never leaves a partial
// set of outputs next to earlier runs' files. Each file is itself written atomically
// (io/atomic_file), so no file is ever half-written.
//
// Interrupts (cli/interrupts.hpp) are handled on a thread of their own, which removes the
// outputs of every live RunOutputs and exits: so each write and its record happen under one
// lock (write()), and the interrupt thread takes that lock first, so it never sees a file
// that is written but not yet recorded, nor a temporary file still open.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace fwvr::cli {

class RunOutputs {
 public:
  RunOutputs();
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;
  // Unless keep() was called: removes the files, then the directories (deepest first, only
  // if empty, so nothing this run did not write is lost).
  ~RunOutputs();

  // create_directories, remembering each level this run created. A path that exists and is
  // not a directory is refused (Error(Usage)).
  void make_dirs(const std::filesystem::path& dir);
  // Runs `write_it`, which writes `path`, and records the path as written by this run; an
  // interrupt waits until both are done.
  void write(const std::string& path, const std::function<void()>& write_it);
  // `path` was written by this run.
  void wrote(const std::string& path);
  // Success: leave everything in place.
  void keep();
  // Failure, now rather than at destruction (the ranks of an MPI job remove their own files
  // before rank 0 removes the directory): what the destructor would remove, then keep().
  void discard();

  // For the interrupt thread: discards the outputs of every live RunOutputs and returns how
  // many files were removed. Leaves the lock held, so no write starts before the exit.
  static std::size_t discard_all_and_hold();

 private:
  void discard_locked();
  std::vector<std::filesystem::path> files_, dirs_;
  bool kept_ = false;
};

}  // namespace fwvr::cli
