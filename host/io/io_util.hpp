#pragma once
// Small helpers shared by the volume/image readers and writers (internal to host/io).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fwvr::io {

// Throws Error(Data, "<path>: <what>").
[[noreturn]] void data_error(const std::string& path, const std::string& what);
// Throws Error(Usage, "<path>: <what>").
[[noreturn]] void usage_error(const std::string& path, const std::string& what);
// Error(Usage) naming `path` unless z-planes [z_begin, z_end) lie within `depth` planes (the
// readers of a slab).
void check_plane_range(const std::string& path, std::size_t z_begin, std::size_t z_end, std::size_t depth);

// A value quoted for a one-line message: non-printable bytes escaped, long values cut.
std::string quote(std::string_view value);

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

// Text from another party (a server's error message) made safe for one line of a
// terminal: control bytes, escapes and non-ASCII bytes become '?', at most max_chars kept.
std::string printable_line(std::string_view text, std::size_t max_chars = 200);

// Reads a detached data file named by `field` of the header at `header_path`; failures to
// open it say which header named it.
std::string read_data_file(const std::string& data_path, const std::string& header_path, const std::string& field,
                           std::uint64_t max_bytes = kMaxReadBytes);
// regular_file_size of such a data file, with the same naming.
std::uint64_t data_file_size(const std::string& data_path, const std::string& header_path, const std::string& field);

// Headers are parsed from at most this many leading bytes of a file.
inline constexpr std::size_t kMaxHeaderBytes = std::size_t(1) << 20;

// zlib's CRC-32 of `size` bytes, continuing `crc` (0 to start), for any size (zlib itself
// takes 32-bit lengths): the checksum of the stack files and of the stream's messages.
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size);

// Checked arithmetic.
std::optional<std::size_t> checked_mul(std::size_t a, std::size_t b);
std::optional<std::size_t> checked_add(std::size_t a, std::size_t b);

// Validates dims from a header: every size > 0, product without overflow and <= kMaxVoxels,
// and the byte count (voxels * element_size) representable. Returns the voxel count.
std::size_t checked_voxel_count(const std::string& path, const std::string& field,
                                const std::array<std::size_t, 3>& dims, std::size_t element_size);

// Text helpers.
std::string_view trim(std::string_view s);
std::string lower(std::string_view s);
std::vector<std::string_view> split_ws(std::string_view s);
bool iequals(std::string_view a, std::string_view b);

// Strict number parsing: the whole token must be consumed.
bool parse_size(std::string_view s, std::size_t& out);    // non-negative decimal integer
bool parse_int64(std::string_view s, std::int64_t& out);  // optionally signed decimal integer
bool parse_double(std::string_view s, double& out);       // decimal / exponent / nan / inf

// Lower-cased file extension including the dot (".nhdr"); "" if none. ".raw.gz" style
// double extensions are reported by has_suffix.
std::string extension_lower(const std::string& path);
bool has_suffix_ci(std::string_view s, std::string_view suffix);

// Resolves a data file named in a header relative to the header's directory.
std::string resolve_relative(const std::string& header_path, const std::string& file);

}  // namespace fwvr::io
