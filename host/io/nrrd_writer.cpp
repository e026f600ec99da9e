// write_nrrd: attached NRRD, float32 little-endian, raw or gzip encoding.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/atomic_file.hpp"
#include "io/decompress.hpp"

namespace fwvr {

namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

void write_nrrd(const std::string& path, const Volume& volume, bool gzip) {
  const auto& d = volume.dims;
  if (d[0] == 0 || d[1] == 0 || d[2] == 0 || volume.voxels.size() != volume.count())
    fail(ErrorKind::Other, path + ": cannot write a volume of " + std::to_string(d[0]) + "x" + std::to_string(d[1]) +
                               "x" + std::to_string(d[2]) + " with " + std::to_string(volume.voxels.size()) +
                               " voxels");
  for (double s : volume.spacing)
    if (!std::isfinite(s) || !(s > 0))
      fail(ErrorKind::Other, path + ": cannot write a volume with spacing " + exact(s));
  std::string header = "NRRD0004\n# written by fwvr\ntype: float\ndimension: 3\n";
  header += "sizes: " + std::to_string(d[0]) + " " + std::to_string(d[1]) + " " + std::to_string(d[2]) + "\n";
  header +=
      "spacings: " + exact(volume.spacing[0]) + " " + exact(volume.spacing[1]) + " " + exact(volume.spacing[2]) + "\n";
  header += "endian: little\n";
  header += gzip ? "encoding: gzip\n\n" : "encoding: raw\n\n";
  std::string data(volume.voxels.size() * 4, '\0');
  for (std::size_t i = 0; i < volume.voxels.size(); ++i) {
    std::uint32_t bits = std::bit_cast<std::uint32_t>(volume.voxels[i]);
    if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
    std::memcpy(data.data() + 4 * i, &bits, 4);
  }
  if (gzip) data = io::deflate_stream(data, true);
  io::write_file_atomic(path, {header, data});
}

}  // namespace fwvr
