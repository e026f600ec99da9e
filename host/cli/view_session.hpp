#pragma once
// What one browser viewer asks of the renderer (`fwvr view`): the page's requests are JSON text,
//   {"id": N, "theta": DEG, "phi": DEG, "moving": true|false, "pixel": Δ (0 = default),
//    "scheme": "bilinear"|"cubic"|"aligned", "u16": true|false}
// and the answers binary frames: a 48-byte little-endian header, then the pixels:
//   "FWVV" | u32 id | u8 kind (0 moving, 1 refinement at rest) | u8 level | u8 levels M
//   | u8 element (1 float32, 2 uint16) | i32 width | i32 height | f32 server_ms
//   | f32 offset | f32 scale (uint16: value = offset + q·scale) | f64 pixel | u8 source
//   (0 direct FWVR, 1 interpolated from the stack) | 7 bytes 0 | width·height elements, row 0 first.
// A moving request gets one frame: C^M interpolated from the stack (Algorithm 3) at level M's native
// resolution, or direct FWVR level M when zoomed off the stack's geometry. A request at rest gets
// levels M, M−1, …, 0 (Algorithm 2: native resolution for K > 0, full size for 0), one per
// next_frame() call, so a newer request cancels the levels not yet made.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cli/view_http.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/interp.hpp"

namespace fwvr::cli {

constexpr std::size_t kViewFrameHeader = 48;

// The renderer shared by every connection; it holds one started view, so a connection whose
// view was replaced by another's starts its own again.
struct SharedRenderer {
  FwvrRenderer& renderer;
  ViewStack* stack = nullptr;  // may be null: moving frames are then direct level-M FWVR
  ImageGeometry geometry;      // the default image (the stack's, when there is one)
  std::string hello;           // settings the page shows (JSON, built by cmd_view.cpp)
  std::uint64_t owner = 0;     // connection whose view the renderer holds (0: none)
  std::uint32_t owner_request = 0;
};

struct ViewRequest {
  std::uint32_t id = 0;
  View view;
  bool moving = false;
  ImageGeometry geometry;
  ViewScheme scheme = ViewScheme::bilinear;
  bool u16 = false;
};

// Parses and range-checks one request (Error(Usage) naming the field otherwise).
ViewRequest parse_view_request(const std::string& text, const ImageGeometry& defaults);

class ViewerHandler : public ViewHandler {
 public:
  ViewerHandler(SharedRenderer& shared, std::uint64_t connection) : s_(shared), connection_(connection) {}
  std::string hello() override { return s_.hello; }
  void on_message(const std::string& text) override;
  std::optional<std::vector<std::uint8_t>> next_frame() override;

 private:
  std::vector<std::uint8_t> frame(const ViewRequest& q, int kind, int level, const Image& image, double pixel,
                                  int source, double ms) const;
  void start(const ViewRequest& q);
  SharedRenderer& s_;
  std::uint64_t connection_;
  std::optional<ViewRequest> pending_;  // the latest request not begun (older ones are dropped)
  std::optional<ViewRequest> rest_;     // the view being refined
  int next_level_ = -1;                 // next refinement level of rest_ (−1: none)
};

}  // namespace fwvr::cli
