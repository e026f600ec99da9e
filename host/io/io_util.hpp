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

// A value quoted for a one-line message: non-printable bytes escaped, long values cut.
std::string quote(std::string_view value);

// Reads a whole regular file; Error(Data) naming the path if it cannot.
std::string read_file(const std::string& path);

// Reads a detached data file named by `field` of the header at `header_path`; failures to
// open it say which header named it.
std::string read_data_file(const std::string& data_path, const std::string& header_path, const std::string& field);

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
bool parse_size(std::string_view s, std::size_t& out);   // non-negative decimal integer
bool parse_int64(std::string_view s, std::int64_t& out);  // optionally signed decimal integer
bool parse_double(std::string_view s, double& out);       // decimal / exponent / nan / inf

// Lower-cased file extension including the dot (".nhdr"); "" if none. ".raw.gz" style
// double extensions are reported by has_suffix.
std::string extension_lower(const std::string& path);
bool has_suffix_ci(std::string_view s, std::string_view suffix);

// Resolves a data file named in a header relative to the header's directory.
std::string resolve_relative(const std::string& header_path, const std::string& file);

}  // namespace fwvr::io
