// One browser viewer's requests → frames (the protocol is in view_session.hpp).
#include "cli/view_session.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>

#include "fwvr/error.hpp"

namespace fwvr::cli {

static_assert(std::endian::native == std::endian::little, "the frame header is written in host order");

namespace {

double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <class T>
void put(std::vector<std::uint8_t>& out, std::size_t at, T value) {
  std::memcpy(out.data() + at, &value, sizeof value);
}

double number(const nlohmann::json& j, const char* key, double fallback) {
  if (!j.contains(key)) return fallback;
  const auto& v = j.at(key);
  if (!v.is_number()) fail(ErrorKind::Usage, std::string("request field '") + key + "' is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(ErrorKind::Usage, std::string("request field '") + key + "' is not finite");
  return d;
}

}  // namespace

ViewRequest parse_view_request(const std::string& text, const ImageGeometry& defaults) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) fail(ErrorKind::Usage, "request is not a JSON object");
  ViewRequest q;
  const double id = number(j, "id", 0);
  if (id < 0 || id > 4294967295.0 || id != std::floor(id))
    fail(ErrorKind::Usage, "request id must be an integer 0..2^32-1");
  q.id = static_cast<std::uint32_t>(id);
  const double theta = number(j, "theta", -1), phi = number(j, "phi", -1);
  if (!(theta >= 0 && theta <= 180)) fail(ErrorKind::Usage, "request theta must be 0..180 degrees");
  if (!(phi >= 0 && phi < 360)) fail(ErrorKind::Usage, "request phi must be in [0, 360) degrees");
  q.view = View::degrees(theta, phi);
  q.moving = j.value("moving", false);
  // Zoom changes the pixel size and keeps W × H; within 1/16 .. 16 of the default's.
  const double pixel = number(j, "pixel", 0);
  if (pixel != 0 && !(pixel >= defaults.pixel / 16 && pixel <= defaults.pixel * 16))
    fail(ErrorKind::Usage, "request pixel must be 0 (default) or within 1/16..16 of the default pixel");
  q.geometry = pixel == 0 ? defaults : defaults.resized(pixel, defaults.width, defaults.height);
  q.scheme = parse_view_scheme(j.value("scheme", std::string("bilinear")));
  q.u16 = j.value("u16", false);
  return q;
}

void ViewerHandler::on_message(const std::string& text) {
  ViewRequest q = parse_view_request(text, s_.geometry);
  // Latest wins: an older request not begun is dropped, and so are the levels of the view
  // being refined.
  pending_ = q;
  next_level_ = -1;
}

void ViewerHandler::start(const ViewRequest& q) {
  s_.renderer.start(q.view, q.geometry);
  s_.owner = connection_;
  s_.owner_request = q.id;
}

std::optional<std::vector<std::uint8_t>> ViewerHandler::next_frame() {
  const double t0 = now_ms();
  const int M = s_.renderer.levels();
  if (pending_) {
    const ViewRequest q = *pending_;
    pending_.reset();
    if (q.moving) {
      const ImageGeometry sg = s_.stack ? s_.stack->info().geometry : ImageGeometry{};
      const bool from_stack =
          s_.stack && sg.width == q.geometry.width && sg.height == q.geometry.height && sg.pixel == q.geometry.pixel;
      Image image;
      if (from_stack) {
        image = s_.stack->render(q.view, true, q.scheme);
        s_.owner = 0;  // the stack's reconstruction may reuse the renderer's buffers
      } else {
        start(q);
        image = s_.renderer.image(M, true);
      }
      return frame(q, 0, M, image, q.geometry.pixel * double(1 << M), from_stack ? 1 : 0, now_ms() - t0);
    }
    rest_ = q;
    start(q);
    next_level_ = M;
  }
  if (next_level_ < 0 || !rest_) return std::nullopt;
  const ViewRequest& q = *rest_;
  // Another connection (or a moving frame) replaced the renderer's view: start this one again.
  if (s_.owner != connection_ || s_.owner_request != q.id) start(q);
  const int K = next_level_--;
  const Image image = s_.renderer.image(K, K > 0);
  return frame(q, 1, K, image, q.geometry.pixel * double(1 << K), 0, now_ms() - t0);
}

std::vector<std::uint8_t> ViewerHandler::frame(const ViewRequest& q, int kind, int level, const Image& image,
                                               double pixel, int source, double ms) const {
  const std::size_t n = image.pixels.size();
  std::vector<std::uint8_t> out(kViewFrameHeader + n * (q.u16 ? 2 : 4), 0);
  std::memcpy(out.data(), "FWVV", 4);
  put<std::uint32_t>(out, 4, q.id);
  out[8] = std::uint8_t(kind);
  out[9] = std::uint8_t(level);
  out[10] = std::uint8_t(s_.renderer.levels());
  out[11] = q.u16 ? 2 : 1;
  put<std::int32_t>(out, 12, image.width);
  put<std::int32_t>(out, 16, image.height);
  put<float>(out, 20, float(ms));
  put<double>(out, 32, pixel);
  out[40] = std::uint8_t(source);
  if (!q.u16) {
    std::memcpy(out.data() + kViewFrameHeader, image.pixels.data(), n * 4);
    return out;
  }
  // 16 bits over the image's own range: the page maps q back to offset + q·scale.
  const auto [lo, hi] = std::minmax_element(image.pixels.begin(), image.pixels.end());
  const float offset = n ? *lo : 0.0f;
  const float scale = n && *hi > *lo ? (*hi - *lo) / 65535.0f : 0.0f;
  put<float>(out, 24, offset);
  put<float>(out, 28, scale);
  for (std::size_t i = 0; i < n; ++i) {
    const float v = scale > 0 ? std::round((image.pixels[i] - offset) / scale) : 0.0f;
    put<std::uint16_t>(out, kViewFrameHeader + 2 * i, std::uint16_t(std::clamp(v, 0.0f, 65535.0f)));
  }
  return out;
}

}  // namespace fwvr::cli
