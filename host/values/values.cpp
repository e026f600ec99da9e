// CT value mappings applied to a volume before the transform.
#include "fwvr/values.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <system_error>

#include "fwvr/error.hpp"

namespace fwvr {
namespace {

constexpr const char* kForms = "expected auto, none, hu or window:LO,HI";

bool parse_double(std::string_view s, double& out) {
  // std::from_chars rejects a leading '+'; accept it for friendliness.
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(out);
}

void check_window(double lo, double hi, const std::string& what) {
  if (!(hi > lo)) fail(ErrorKind::Usage, "value mapping '" + what + "': window HI must be greater than LO");
}

// std::min_element's value: NaN if the first value is NaN, else the least of the others
// with NaNs skipped; an order-free reduction that vectorises at memory speed.
float volume_min(const float* v, std::size_t n) {
  if (std::isnan(v[0])) return v[0];
  float lo = v[0];
#pragma omp simd reduction(min : lo)
  for (std::size_t i = 0; i < n; ++i) lo = v[i] < lo ? v[i] : lo;  // a NaN compares false: skipped
  return lo;
}

}  // namespace

ValueMap automatic_value_map(double volume_min) { return volume_min < -500.0 ? ValueMap::hu_to_mu : ValueMap::none; }

ValueMapping parse_value_mapping(const std::string& text) {
  ValueMapping m;
  if (text == "auto") {
    m.map = ValueMap::automatic;
  } else if (text == "none") {
    m.map = ValueMap::none;
  } else if (text == "hu") {
    m.map = ValueMap::hu_to_mu;
  } else if (text.rfind("window:", 0) == 0) {
    const std::string_view args = std::string_view(text).substr(7);
    const auto comma = args.find(',');
    double lo = 0.0;
    double hi = 0.0;
    if (comma == std::string_view::npos || !parse_double(args.substr(0, comma), lo) ||
        !parse_double(args.substr(comma + 1), hi))
      fail(ErrorKind::Usage, "value mapping '" + text + "': window needs two finite numbers, window:LO,HI");
    check_window(lo, hi, text);
    m.map = ValueMap::window;
    m.window_lo = lo;
    m.window_hi = hi;
  } else {
    fail(ErrorKind::Usage, "value mapping '" + text + "' is unknown (" + kForms + ")");
  }
  return m;
}

ValueMap apply_value_mapping(Volume& volume, const ValueMapping& mapping) {
  ValueMap map = mapping.map;
  if (map == ValueMap::automatic)
    map = volume.size() != 0 ? automatic_value_map(volume_min(volume.data(), volume.size())) : ValueMap::none;
  // A mapping that changes values writes a copy, never the caller's external buffer.
  if (map != ValueMap::none && volume.external) {
    volume.voxels.assign(volume.external, volume.external + volume.count());
    volume.external = nullptr;
  }
  switch (map) {
    case ValueMap::automatic:
    case ValueMap::none:
      break;
    case ValueMap::hu_to_mu:
      for (float& x : volume.voxels) x = static_cast<float>(std::max(0.0, (static_cast<double>(x) + 1000.0) / 1000.0));
      break;
    case ValueMap::window: {
      const double lo = mapping.window_lo;
      const double hi = mapping.window_hi;
      if (!std::isfinite(lo) || !std::isfinite(hi))
        fail(ErrorKind::Usage, "value mapping: window bounds must be finite");
      check_window(lo, hi, "window:" + std::to_string(lo) + "," + std::to_string(hi));
      const double inv = 1.0 / (hi - lo);
      for (float& x : volume.voxels) x = static_cast<float>((std::clamp(static_cast<double>(x), lo, hi) - lo) * inv);
      break;
    }
  }
  return map;
}

}  // namespace fwvr
