#pragma once
// A 2-D float image: H rows × W columns, row-major, row 0 first (top of a PNG).
#include <cstddef>
#include <vector>
#include "fwvr/export.hpp"

namespace fwvr {

struct FWVR_API Image {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;  // width*height, row-major

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0f) {}
  float& at(int r, int c) {
    return pixels[static_cast<std::size_t>(r) * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)];
  }
  float at(int r, int c) const {
    return pixels[static_cast<std::size_t>(r) * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)];
  }
};

// Pixels held elsewhere (a batch's buffer, a caller's array): W·H floats, row-major, valid
// as long as their owner says.
struct FWVR_API ImageRef {
  const float* pixels = nullptr;
  int width = 0, height = 0;
};

}  // namespace fwvr
