#pragma once
// Files that fwvr keeps between processes ($XDG_CACHE_HOME/fwvr, default ~/.cache/fwvr):
// measured FFTW plans (fftw_wisdom.cpp), the accuracy model's kernel-transform tables
// (accuracy_model.cpp) and kernel binaries (cl/program_cache.cpp). Best effort throughout: a
// missing, unreadable or unwritable cache never fails anything, it only costs the work the
// file would have saved. A cache directory that cannot be written is replaced, for the
// process, by a private temporary one (removed at exit), with one warning line on stderr.
#include <cstddef>
#include <string>

namespace fwvr::base {

// The cache directory ("" when neither XDG_CACHE_HOME nor HOME is set), or the private
// temporary one when it is not writable.
std::string cache_dir();
// Before the OpenCL platform is opened: POCL_CACHE_DIR, unless the user set it, names PoCL's
// default kernel cache ($XDG_CACHE_HOME/pocl/kcache), or the private temporary cache when
// that is not writable (PoCL cannot start without one; fwvr then said "no OpenCL device").
void prepare_opencl_cache();
// `s` with every character but [A-Za-z0-9.-] replaced by '_' (a file name from a key).
std::string cache_file_name(const std::string& s);
// A regular file of at most max_bytes, whole ("" when absent, larger or unreadable).
std::string read_cache_file(const std::string& path, std::size_t max_bytes);
// Written to a temporary file renamed over `path`, so a reader never sees half a file.
void write_cache_file(const std::string& dir, const std::string& path, const std::string& bytes);

}  // namespace fwvr::base
