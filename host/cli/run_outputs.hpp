#pragma once
// The rule for commands that write several files (render --views, progressive, orbit,
// client): a run that fails part-way removes every file it wrote and every directory it
// created, so a failure never leaves a partial set of outputs next to earlier runs' files.
// Each file is itself written atomically (io/atomic_file), so no file is ever half-written.
#include <filesystem>
#include <string>
#include <vector>

namespace fwvr::cli {

class RunOutputs {
 public:
  RunOutputs() = default;
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;
  // Unless keep() was called: removes the files, then the directories (deepest first, only
  // if empty, so nothing this run did not write is lost).
  ~RunOutputs();

  // create_directories, remembering each level this run created.
  void make_dirs(const std::filesystem::path& dir);
  // `path` was written by this run.
  void wrote(const std::string& path);
  // Success: leave everything in place.
  void keep() { kept_ = true; }
  // Failure, now rather than at destruction (the ranks of an MPI job remove their own files
  // before rank 0 removes the directory): what the destructor would remove, then keep().
  void discard();

 private:
  std::vector<std::filesystem::path> files_, dirs_;
  bool kept_ = false;
};

}  // namespace fwvr::cli
