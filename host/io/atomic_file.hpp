#pragma once
// Writing an output file atomically: a temporary file beside it, renamed over it at the end,
// so a failure never leaves a partial file behind.
#include <initializer_list>
#include <string>
#include <string_view>

namespace fwvr::io {

// Writes the concatenation of `parts` to `path`. Throws Error(Other) naming the path on failure.
void write_file_atomic(const std::string& path, std::initializer_list<std::string_view> parts);

}  // namespace fwvr::io
