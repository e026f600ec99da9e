// Image output: .npy (float32), .pfm (grey, little-endian), .png (8-bit grey, windowed).
#include <png.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "base/bounded_read.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/atomic_file.hpp"
#include "io/npy.hpp"

using namespace fwvr::base;  // the readers' bounded reads, messages and parsers

namespace fwvr {

namespace {

void check_image(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    fail(ErrorKind::Other, path + ": cannot write an image of " + std::to_string(image.width) + " x " +
                               std::to_string(image.height) + " with " + std::to_string(image.pixels.size()) +
                               " pixels");
}

// float32 little-endian bytes of the given pixels.
std::string le_floats(const float* p, std::size_t n) {
  std::string out(n * 4, '\0');
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits = std::bit_cast<std::uint32_t>(p[i]);
    if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
    std::memcpy(out.data() + 4 * i, &bits, 4);
  }
  return out;
}

}  // namespace

void write_npy(const std::string& path, const Image& image) {
  check_image(path, image);
  write_npy(path, ImageRef{image.pixels.data(), image.width, image.height});
}

void write_npy(const std::string& path, const ImageRef& image) {
  if (!image.pixels || image.width <= 0 || image.height <= 0)
    fail(ErrorKind::Other, path + ": cannot write an image of " + std::to_string(image.width) + " x " +
                               std::to_string(image.height) + " pixels");
  const auto n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  const std::string header =
      io::npy_header("<f4", {static_cast<std::size_t>(image.height), static_cast<std::size_t>(image.width)});
  if constexpr (std::endian::native == std::endian::little) {
    io::write_file_atomic(path, {header, std::string_view(reinterpret_cast<const char*>(image.pixels), n * 4)});
  } else {
    const std::string data = le_floats(image.pixels, n);
    io::write_file_atomic(path, {header, data});
  }
}

void write_pfm(const std::string& path, const Image& image) {
  check_image(path, image);
  // Grey PFM: "Pf", width height, negative scale = little-endian; rows from the bottom up.
  const std::string header = "Pf\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n-1.0\n";
  const auto W = static_cast<std::size_t>(image.width);
  const auto H = static_cast<std::size_t>(image.height);
  std::string data;
  data.reserve(W * H * 4);
  for (std::size_t r = H; r-- > 0;) data += le_floats(image.pixels.data() + r * W, W);
  io::write_file_atomic(path, {header, data});
}

void write_png(const std::string& path, const Image& image, double lo, double hi) {
  check_image(path, image);
  if (!std::isfinite(lo) || !std::isfinite(hi))
    fail(ErrorKind::Usage,
         path + ": PNG window [" + std::to_string(lo) + ", " + std::to_string(hi) + "] is not finite");
  if (lo == hi) {
    double mn = std::numeric_limits<double>::infinity(), mx = -mn;
    for (float v : image.pixels)
      if (std::isfinite(v)) {
        mn = std::min(mn, static_cast<double>(v));
        mx = std::max(mx, static_cast<double>(v));
      }
    lo = std::isfinite(mn) ? mn : 0.0;
    hi = std::isfinite(mx) ? mx : 0.0;
  }
  std::vector<unsigned char> grey(image.pixels.size());
  const double span = hi - lo;
  for (std::size_t i = 0; i < grey.size(); ++i) {
    const double v = static_cast<double>(image.pixels[i]);
    double g = 0.0;
    if (std::isfinite(v) && span != 0.0)
      g = (v - lo) / span * 255.0;
    else if (std::isfinite(v) && span == 0.0)
      g = 0.0;
    g = std::clamp(std::round(g), 0.0, 255.0);
    grey[i] = static_cast<unsigned char>(g);
  }

  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_GRAY;
  // libpng's speed-over-size setting: a 512² CThead view encodes in 3.5 ms instead of 15.9 ms,
  // as 37 KB instead of 22 KB (the .npy is the exact output; the PNG is for looking at). One
  // encoding into a buffer of the largest size it can take, not one to learn the size and a
  // second to write.
  png.flags = PNG_IMAGE_FLAG_FAST;
  png_alloc_size_t size = PNG_IMAGE_PNG_SIZE_MAX(png);
  std::string bytes(size, '\0');
  if (!png_image_write_to_memory(&png, bytes.data(), &size, 0, grey.data(), 0, nullptr) || size == 0) {
    const std::string msg = png.message;
    png_image_free(&png);
    fail(ErrorKind::Other, path + ": PNG encoding failed: " + msg);
  }
  png_image_free(&png);
  bytes.resize(size);
  io::write_file_atomic(path, {bytes});
}

void write_image(const std::string& path, const Image& image) {
  const std::string ext = base::extension_lower(path);
  if (ext == ".npy") return write_npy(path, image);
  if (ext == ".pfm") return write_pfm(path, image);
  if (ext == ".png") return write_png(path, image);
  base::usage_error(path,
                    "unknown image format " + base::quote(ext.empty() ? path : ext) + " (expected .npy, .pfm or .png)");
}

}  // namespace fwvr
