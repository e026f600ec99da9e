// The whole-payload inflate of a gzip file, libdeflate (fwvr's path for intact streams of a
// known size) against zlib's streaming inflate (its fallback), alternating, in one process.
// Prints one JSON line: the medians and every time. Built and run by bench/inflate_probe.sh.
#include <libdeflate.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: inflate_probe FILE.gz UNCOMPRESSED_BYTES [ROUNDS]\n");
    return 2;
  }
  std::ifstream f(argv[1], std::ios::binary);
  const std::string in{std::istreambuf_iterator<char>(f), {}};
  const std::size_t size = std::stoull(argv[2]);
  const int rounds = argc > 3 ? std::stoi(argv[3]) : 7;
  std::string out(size, '\0');
  std::vector<double> fast, slow;
  for (int r = 0; r < rounds; ++r) {
    libdeflate_decompressor* d = libdeflate_alloc_decompressor();
    std::size_t made = 0;
    auto t = std::chrono::steady_clock::now();
    const bool ok = libdeflate_gzip_decompress(d, in.data(), in.size(), out.data(), size, &made) == LIBDEFLATE_SUCCESS;
    fast.push_back(ms_since(t));
    libdeflate_free_decompressor(d);
    z_stream z{};
    inflateInit2(&z, 15 + 32);
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    z.avail_in = static_cast<uInt>(in.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(size);
    t = std::chrono::steady_clock::now();
    const bool zok = inflate(&z, Z_FINISH) == Z_STREAM_END;
    slow.push_back(ms_since(t));
    inflateEnd(&z);
    if (!ok || made != size || !zok) {
      std::fprintf(stderr, "inflate_probe: %s does not inflate to %zu bytes\n", argv[1], size);
      return 1;
    }
  }
  std::printf(
      "{\"file\": \"%s\", \"bytes\": %zu, \"libdeflate_median_ms\": %.1f, \"zlib_median_ms\": %.1f, \"libdeflate_ms\": "
      "[",
      argv[1], size, median(fast), median(slow));
  for (std::size_t i = 0; i < fast.size(); ++i) std::printf("%s%.1f", i ? ", " : "", fast[i]);
  std::printf("], \"zlib_ms\": [");
  for (std::size_t i = 0; i < slow.size(); ++i) std::printf("%s%.1f", i ? ", " : "", slow[i]);
  std::printf("]}\n");
  return 0;
}
