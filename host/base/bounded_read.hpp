#pragma once
// Reading files whose size is checked before a byte is read: no reader blocks on a FIFO,
// reads an endless device or allocates more than the file (or its header) allows.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace fwvr::base {

// Largest file read_file accepts unless told otherwise: the largest volume the readers
// take (kMaxVoxels doubles) plus room for a header. Callers that know what a header
// promises pass a tighter bound.
inline constexpr std::uint64_t kMaxReadBytes = (std::uint64_t(1) << 34) + (std::uint64_t(1) << 20);

// The size of a regular file, checked before anything is read: Error(Data) naming the path
// for a missing file, a directory, a FIFO, a device (/dev/zero) or a socket, so no reader
// ever blocks on a pipe or reads an endless stream.
std::uint64_t regular_file_size(const std::string& path);

// Reads a whole regular file of at most max_bytes (checked from its size before reading:
// Error(Data) naming the path and both sizes); reads no more than the size it saw, so a
// file that grows meanwhile cannot make it read without end.
std::string read_file(const std::string& path, std::uint64_t max_bytes = kMaxReadBytes);

// Bytes [offset, offset + length) of a regular file: Error(Data) naming the path when the
// file does not hold them (what a reader of some of a volume's planes reads).
std::string read_range(const std::string& path, std::uint64_t offset, std::uint64_t length);
// The same bytes read straight into `out` (length bytes of it), with the same errors: a raw
// float volume is read into its voxels without a byte buffer between.
void read_range_into(const std::string& path, std::uint64_t offset, std::uint64_t length, void* out);

// The first min(size, max_bytes) bytes of a regular file (headers are parsed from this).
std::string read_prefix(const std::string& path, std::size_t max_bytes);

// Lines of a small text file (views, paths): at most max_lines lines of at most
// max_line_bytes each, else Error(Data) naming the file and the line.
std::vector<std::string> read_lines(const std::string& path, std::size_t max_lines, std::size_t max_line_bytes);

// Reads a detached data file named by `field` of the header at `header_path`; failures to
// open it say which header named it.
std::string read_data_file(const std::string& data_path, const std::string& header_path, const std::string& field,
                           std::uint64_t max_bytes = kMaxReadBytes);
// regular_file_size of such a data file, with the same naming.
std::uint64_t data_file_size(const std::string& data_path, const std::string& header_path, const std::string& field);

// Headers are parsed from at most this many leading bytes of a file.
inline constexpr std::size_t kMaxHeaderBytes = std::size_t(1) << 20;

}  // namespace fwvr::base
