#pragma once
// Semantic checks of a view-interpolation stack (.fwvs) read from a file. The CRC only
// proves the bytes are those someone wrote; an adversary recomputes it. So every header
// field is range-checked here, over plain fields (no renderer, no OpenCL), before any
// size derived from it is used, and the payload's values are checked to be finite.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace fwvr {
class ViewStack;
class FwvrRenderer;
}  // namespace fwvr

namespace fwvr::validation {

struct StackHeaderFields {
  std::array<std::uint64_t, 3> dims{};
  std::array<double, 3> spacing{};
  std::array<std::uint64_t, 3> padded{};
  double pad = 0;
  std::int32_t levels = 0;
  std::int32_t ntheta = 0, nphi = 0, pole_refine = 1, hemisphere = 0;
  std::int32_t slice_size = 0, coef_size = 0;
  std::int32_t width = 0, height = 0;
  double pixel = 0;
};

// Error(Data) "<path>: field '<name>' ..." for the first field out of range or
// inconsistent with the others.
void check_stack_header(const std::string& path, const StackHeaderFields& f);

// Every float of the payload (complex float32 pairs) finite: Error(Data) naming the file
// and the first bad element.
void check_stack_payload(const std::string& path, const char* payload, std::size_t bytes);

// A loaded stack spot-checked against the renderer it will serve: the image interpolated
// at one stored node (the last off-pole ring, φ = 0) must match the renderer's own level-M
// image of that view. A stack whose fields were forged consistently (a hemisphere flag
// set on a full-sphere grid, payload from other settings) fails here with Error(Data).
void spot_check_stack(const std::string& path, ViewStack& stack, FwvrRenderer& renderer);

}  // namespace fwvr::validation
