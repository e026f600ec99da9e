#pragma once
// Text helpers of the header parsers: trimming, case, whole-token number parsing, file
// extensions and paths relative to a header.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fwvr::base {

std::string_view trim(std::string_view s);
std::string lower(std::string_view s);
std::vector<std::string_view> split_ws(std::string_view s);
// Fields between `sep`s, empty ones kept ("1,,2" is three), except a trailing empty field.
std::vector<std::string> split(const std::string& s, char sep);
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

}  // namespace fwvr::base
