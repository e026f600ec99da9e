#include "io/decompress.hpp"

#include <zlib.h>

#include <algorithm>
#include <climits>

#include "fwvr/error.hpp"
#include "io/io_util.hpp"

namespace fwvr::io {

namespace {

constexpr std::size_t kChunk = std::size_t(1) << 20;

struct InflateGuard {
  z_stream* s;
  ~InflateGuard() { inflateEnd(s); }
};

bool is_gzip_magic(const unsigned char* p, std::size_t n) { return n >= 2 && p[0] == 0x1f && p[1] == 0x8b; }

}  // namespace

Inflated inflate_stream(std::string_view compressed, std::size_t limit, const std::string& path) {
  Inflated result;
  z_stream zs{};
  // 15 + 32: zlib or gzip header, detected automatically.
  if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(ErrorKind::Other, path + ": cannot initialise zlib");
  InflateGuard guard{&zs};

  const auto* in = reinterpret_cast<const unsigned char*>(compressed.data());
  std::size_t in_left = compressed.size();
  const std::size_t cap = limit == SIZE_MAX ? limit : limit + 1;
  // Grow the output as data arrives (never trust the header's size for the allocation).
  result.bytes.reserve(std::min(cap, std::max<std::size_t>(kChunk, compressed.size() * 4)));
  if (in_left == 0) {
    result.complete = false;
    return result;
  }

  for (;;) {
    if (result.bytes.size() >= cap) return result;  // enough to know it is oversized
    const std::size_t want = std::min(kChunk, cap - result.bytes.size());
    const std::size_t old = result.bytes.size();
    result.bytes.resize(old + want);
    const uInt in_now = static_cast<uInt>(std::min<std::size_t>(in_left, UINT_MAX));
    zs.next_in = const_cast<Bytef*>(in);
    zs.avail_in = in_now;
    zs.next_out = reinterpret_cast<Bytef*>(result.bytes.data() + old);
    zs.avail_out = static_cast<uInt>(want);
    const int rc = inflate(&zs, Z_NO_FLUSH);
    const std::size_t consumed = in_now - zs.avail_in;
    in += consumed;
    in_left -= consumed;
    result.bytes.resize(old + (want - zs.avail_out));
    if (rc == Z_STREAM_END) {
      // Another gzip member may follow (as `cat a.gz b.gz` makes); anything else is garbage.
      if (in_left == 0) return result;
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
    const bool progress = consumed > 0 || zs.avail_out < want;
    if (in_left == 0 && (rc == Z_BUF_ERROR || zs.avail_out > 0)) {
      result.complete = false;  // input ran out before the end of the stream
      return result;
    }
    if (!progress) data_error(path, "corrupt gzip/zlib data (inflate makes no progress)");
  }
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
