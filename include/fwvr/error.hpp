#pragma once
// One exception type for the whole library. Its kind maps one-to-one onto the
// CLI exit codes of docs/contract.md, so callers never have to parse messages.
#include <stdexcept>
#include <string>
#include "fwvr/export.hpp"

namespace fwvr {

enum class ErrorKind : int {
  Other = 1,   // anything else (bug, out of memory, I/O on output)
  Usage = 2,   // bad option, bad argument value
  Data = 3,    // bad input file or data (parse errors, NaN voxels, mismatches)
  Device = 4,  // OpenCL / device failure
};

class FWVR_API Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }
  int exit_code() const noexcept { return static_cast<int>(kind_); }

 private:
  ErrorKind kind_;
};

[[noreturn]] inline void fail(ErrorKind kind, const std::string& message) { throw Error(kind, message); }

}  // namespace fwvr
