#pragma once
// zlib / gzip decompression (zlib's inflate, format auto-detected).
#include <cstddef>
#include <string>
#include <string_view>

namespace fwvr::io {

struct Inflated {
  std::string bytes;     // at most limit + 1 bytes
  bool complete = true;  // the compressed stream ended properly (false: it was cut short)
};

// Inflates a zlib or gzip stream (concatenated gzip members are joined). Output stops after
// limit + 1 bytes so an oversized stream is detected without inflating it all; the caller
// compares bytes.size() with what the header implies. Corrupt data or trailing garbage after
// the stream throws Error(Data) naming `path`.
Inflated inflate_stream(std::string_view compressed, std::size_t limit, const std::string& path);

// The same stream inflated in pieces, keeping only its bytes [keep_from, keep_from +
// keep_bytes): what a reader of some planes needs, without holding the rest. `total` counts
// every byte that came out (at most limit + 1), so sizes are checked as with inflate_stream.
struct InflatedRange {
  std::string kept;
  std::size_t total = 0;
  bool complete = true;
};
InflatedRange inflate_range(std::string_view compressed, std::size_t limit, std::size_t keep_from,
                            std::size_t keep_bytes, const std::string& path);

// Compresses with gzip (true) or zlib (false) framing. Throws Error(Other) on failure.
std::string deflate_stream(std::string_view data, bool gzip, int level = 6);

}  // namespace fwvr::io
