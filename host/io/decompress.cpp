#include "io/decompress.hpp"

#include <zlib.h>
#ifdef FWVR_HAVE_LIBDEFLATE
#include <libdeflate.h>
#endif

#include <algorithm>
#include <climits>
#include <functional>
#include <memory>
#include <optional>

#include "base/bounded_read.hpp"
#include "base/messages.hpp"
#include "fwvr/error.hpp"

namespace fwvr::io {

using namespace base;  // the readers' bounded reads, messages and parsers

namespace {

constexpr std::size_t kChunk = std::size_t(1) << 20;

struct InflateGuard {
  z_stream* s;
  ~InflateGuard() { inflateEnd(s); }
};

bool is_gzip_magic(const unsigned char* p, std::size_t n) { return n >= 2 && p[0] == 0x1f && p[1] == 0x8b; }

}  // namespace

namespace {

// The inflate loop: the output in pieces of at most kChunk bytes to `sink`, until the stream
// ends or `cap` bytes came out (enough to know it is oversized). Returns whether the stream
// ended properly; corrupt data or trailing garbage throws Error(Data) naming `path`.
bool inflate_pieces(std::string_view compressed, std::size_t cap, const std::string& path,
                    const std::function<void(const char*, std::size_t)>& sink) {
  z_stream zs{};
  // 15 + 32: zlib or gzip header, detected automatically.
  if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(ErrorKind::Other, path + ": cannot initialise zlib");
  InflateGuard guard{&zs};
  const auto* in = reinterpret_cast<const unsigned char*>(compressed.data());
  std::size_t in_left = compressed.size(), produced = 0;
  if (in_left == 0) return false;
  std::string piece(std::min(kChunk, std::max<std::size_t>(cap, 1)), '\0');
  for (;;) {
    if (produced >= cap) return true;  // enough to know it is oversized
    const std::size_t want = std::min(piece.size(), cap - produced);
    const uInt in_now = static_cast<uInt>(std::min<std::size_t>(in_left, UINT_MAX));
    zs.next_in = const_cast<Bytef*>(in);
    zs.avail_in = in_now;
    zs.next_out = reinterpret_cast<Bytef*>(piece.data());
    zs.avail_out = static_cast<uInt>(want);
    const int rc = inflate(&zs, Z_NO_FLUSH);
    const std::size_t consumed = in_now - zs.avail_in, out = want - zs.avail_out;
    in += consumed;
    in_left -= consumed;
    if (out > 0) sink(piece.data(), out);
    produced += out;
    if (rc == Z_STREAM_END) {
      // Another gzip member may follow (as `cat a.gz b.gz` makes); anything else is garbage.
      if (in_left == 0) return true;
      if (is_gzip_magic(in, in_left)) {
        if (inflateReset(&zs) != Z_OK) fail(ErrorKind::Other, path + ": zlib reset failed");
        continue;
      }
      data_error(path, "corrupt compressed data: " + std::to_string(in_left) +
                           " bytes of trailing garbage after the compressed stream");
    }
    if (rc == Z_NEED_DICT || rc == Z_DATA_ERROR || rc == Z_STREAM_ERROR || rc == Z_MEM_ERROR) {
      const std::string msg = zs.msg ? zs.msg : "invalid data";
      data_error(path, "corrupt gzip/zlib data (" + msg + ") at compressed byte " +
                           std::to_string(compressed.size() - in_left));
    }
    const bool progress = consumed > 0 || out > 0;
    if (in_left == 0 && (rc == Z_BUF_ERROR || zs.avail_out > 0)) return false;  // input ran out first
    if (!progress) data_error(path, "corrupt gzip/zlib data (inflate makes no progress)");
  }
}

}  // namespace

#ifdef FWVR_HAVE_LIBDEFLATE
namespace {
// The whole stream inflated by libdeflate into exactly `size` bytes, if it is one intact gzip
// member or zlib stream of exactly that size with nothing after it; nullopt otherwise (a
// damaged, short, long or multi-member stream), so zlib's loop takes it and names the fault.
std::optional<std::string> inflate_whole(std::string_view compressed, std::size_t size) {
  if (compressed.size() < 2 || size == 0) return std::nullopt;
  std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> d(libdeflate_alloc_decompressor(),
                                                                                 &libdeflate_free_decompressor);
  if (!d) return std::nullopt;
  std::string out(size, '\0');
  std::size_t in_used = 0, out_made = 0;
  const bool gzip = is_gzip_magic(reinterpret_cast<const unsigned char*>(compressed.data()), compressed.size());
  const libdeflate_result rc = gzip ? libdeflate_gzip_decompress_ex(d.get(), compressed.data(), compressed.size(),
                                                                    out.data(), size, &in_used, &out_made)
                                    : libdeflate_zlib_decompress_ex(d.get(), compressed.data(), compressed.size(),
                                                                    out.data(), size, &in_used, &out_made);
  if (rc != LIBDEFLATE_SUCCESS || out_made != size || in_used != compressed.size()) return std::nullopt;
  return out;
}
}  // namespace
#endif

Inflated inflate_stream(std::string_view compressed, std::size_t limit, const std::string& path) {
  Inflated result;
#ifdef FWVR_HAVE_LIBDEFLATE
  // The size is known (the header's): libdeflate inflates the usual, intact case in one call.
  if (limit != SIZE_MAX)
    if (std::optional<std::string> whole = inflate_whole(compressed, limit)) {
      result.bytes = std::move(*whole);
      return result;
    }
#endif
  const std::size_t cap = limit == SIZE_MAX ? limit : limit + 1;
  // Grow the output as data arrives (never trust the header's size for the allocation).
  result.bytes.reserve(std::min(cap, std::max<std::size_t>(kChunk, compressed.size() * 4)));
  result.complete =
      inflate_pieces(compressed, cap, path, [&](const char* p, std::size_t n) { result.bytes.append(p, n); });
  return result;
}

InflatedRange inflate_range(std::string_view compressed, std::size_t limit, std::size_t keep_from,
                            std::size_t keep_bytes, const std::string& path) {
  InflatedRange result;
  const std::size_t cap = limit == SIZE_MAX ? limit : limit + 1;
  const std::size_t keep_to = keep_from + keep_bytes;
  result.kept.reserve(std::min(keep_bytes, cap));
  result.complete = inflate_pieces(compressed, cap, path, [&](const char* p, std::size_t n) {
    const std::size_t at = result.total, lo = std::max(at, keep_from), hi = std::min(at + n, keep_to);
    if (lo < hi) result.kept.append(p + (lo - at), hi - lo);
    result.total += n;
  });
  return result;
}

std::string deflate_stream(std::string_view data, bool gzip, int level) {
  z_stream zs{};
  if (deflateInit2(&zs, level, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    fail(ErrorKind::Other, "cannot initialise zlib compression");
  std::string out;
  out.resize(deflateBound(&zs, static_cast<uLong>(std::min<std::size_t>(data.size(), ULONG_MAX))) + 64);
  const auto* in = reinterpret_cast<const unsigned char*>(data.data());
  std::size_t in_left = data.size();
  std::size_t produced = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (out.size() - produced < kChunk) out.resize(out.size() + kChunk);
    const uInt in_now = static_cast<uInt>(std::min<std::size_t>(in_left, UINT_MAX));
    zs.next_in = const_cast<Bytef*>(in);
    zs.avail_in = in_now;
    const std::size_t room = std::min<std::size_t>(out.size() - produced, UINT_MAX);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(room);
    rc = deflate(&zs, in_left == in_now ? Z_FINISH : Z_NO_FLUSH);
    in += in_now - zs.avail_in;
    in_left -= in_now - zs.avail_in;
    produced += room - zs.avail_out;
    if (rc == Z_STREAM_ERROR) {
      deflateEnd(&zs);
      fail(ErrorKind::Other, "zlib compression failed");
    }
  }
  deflateEnd(&zs);
  out.resize(produced);
  return out;
}

}  // namespace fwvr::io
