#pragma once
// Writing an output file atomically: a temporary file beside it, renamed over it at the end,
// so a failure never leaves a partial file behind. The rename replaces a symlink at the path
// (not the file it points to) with the new regular file.
#include <initializer_list>
#include <string>
#include <string_view>

namespace fwvr::io {

// Error(Usage) naming `path` and what it is when it exists and is not a regular file (a
// directory, a device, a FIFO, a socket, or a symlink to one): outputs never replace those.
// A symlink to a regular file, or a dangling one, passes (the link itself is replaced).
void check_output_path(const std::string& path);

// Writes the concatenation of `parts` to `path`. Throws Error(Other) naming the path on
// failure, Error(Usage) when check_output_path refuses the path.
void write_file_atomic(const std::string& path, std::initializer_list<std::string_view> parts);

}  // namespace fwvr::io
