#include "validation/stack_header_check.hpp"

#include <cmath>
#include <cstring>

#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/io.hpp"
#include "fwvr/validation.hpp"

namespace fwvr::validation {
namespace {
[[noreturn]] void bad(const std::string& path, const std::string& field, const std::string& detail) {
  fail(ErrorKind::Data, path + ": field '" + field + "' " + detail);
}
}  // namespace

void check_stack_header(const std::string& path, const StackHeaderFields& f) {
  double count = 1;
  for (int a = 0; a < 3; ++a) {
    if (f.dims[a] < 2 || f.dims[a] > kMaxVoxels)
      bad(path, "dims", "= " + std::to_string(f.dims[a]) + " along " + "xyz"[a] + " is not a volume size");
    count *= double(f.dims[a]);
  }
  if (count > double(kMaxVoxels)) bad(path, "dims", "describe more than " + std::to_string(kMaxVoxels) + " voxels");
  check_spacing(f.spacing, path + ": field 'spacing'", ErrorKind::Data);
  if (!std::isfinite(f.pad) || f.pad < 0 || f.pad > 4) bad(path, "pad", "= " + number(f.pad) + " is outside [0, 4]");
  for (int a = 0; a < 3; ++a)
    if (f.padded[a] < f.dims[a] || double(f.padded[a]) > 5.0 * double(f.dims[a]) + 16)
      bad(path, "padded",
          "= " + std::to_string(f.padded[a]) + " along " + "xyz"[a] + " does not fit dims " +
              std::to_string(f.dims[a]) + " at pad <= 4");
  if (f.levels < 1 || f.levels > 8) bad(path, "levels", "= " + std::to_string(f.levels) + " is outside 1..8");
  if (f.hemisphere != 0 && f.hemisphere != 1)
    bad(path, "hemisphere", "= " + std::to_string(f.hemisphere) + ", expected 0 or 1");
  if (f.pole_refine < 1 || f.pole_refine > 64)
    bad(path, "pole_refine", "= " + std::to_string(f.pole_refine) + " is outside 1..64");
  if (f.ntheta < 2 || f.ntheta > 100000) bad(path, "ntheta", "= " + std::to_string(f.ntheta) + " is outside 2..100000");
  // A full-sphere grid has 2·(90/Δθ) + 1 rings: an odd count.
  if (f.hemisphere == 0 && (f.ntheta - 1) % 2 != 0)
    bad(path, "ntheta",
        "= " + std::to_string(f.ntheta) + " is even, impossible for a full-sphere stack (hemisphere 0)");
  if (f.nphi < 4 || f.nphi > 100000) bad(path, "nphi", "= " + std::to_string(f.nphi) + " is outside 4..100000");
  if (f.width < 1 || f.width > kMaxImageSide)
    bad(path, "width", "= " + std::to_string(f.width) + " is outside 1.." + std::to_string(kMaxImageSide));
  if (f.height < 1 || f.height > kMaxImageSide)
    bad(path, "height", "= " + std::to_string(f.height) + " is outside 1.." + std::to_string(kMaxImageSide));
  if (!std::isfinite(f.pixel) || !(f.pixel > 0))
    bad(path, "pixel", "= " + number(f.pixel) + " is not a positive finite number");
  std::array<std::size_t, 3> dims{std::size_t(f.dims[0]), std::size_t(f.dims[1]), std::size_t(f.dims[2])};
  const double need = std::ceil(diagonal(dims, f.spacing) / f.pixel - 1e-9);
  if (!(need <= kMaxSliceGrid))
    bad(path, "pixel",
        "= " + number(f.pixel) + " needs a slice grid of " + number(need) + ", more than " +
            std::to_string(kMaxSliceGrid));
  if (f.slice_size < 8 || f.slice_size > kMaxSliceGrid || f.slice_size < f.width || f.slice_size < f.height)
    bad(path, "slice_size",
        "= " + std::to_string(f.slice_size) + " cannot hold a " + std::to_string(f.width) + "x" +
            std::to_string(f.height) + " image");
  if (f.coef_size < 1 || (std::int64_t(f.coef_size) << f.levels) != f.slice_size)
    bad(path, "coef_size",
        "= " + std::to_string(f.coef_size) + " does not match slice_size " + std::to_string(f.slice_size) +
            " at levels " + std::to_string(f.levels));
}

void check_stack_payload(const std::string& path, const char* payload, std::size_t bytes) {
  const std::size_t n = bytes / sizeof(float);
  for (std::size_t i = 0; i < n; ++i) {
    float v;
    std::memcpy(&v, payload + i * sizeof(float), sizeof v);
    if (!std::isfinite(v))
      fail(ErrorKind::Data, path + ": payload value " + std::to_string(i / 2) +
                                (i % 2 ? " (imaginary part)" : " (real part)") + " is " + number(double(v)) +
                                ": a stack holds finite coefficients only");
  }
}

void spot_check_stack(const std::string& path, ViewStack& stack, FwvrRenderer& renderer) {
  const StackInfo& info = stack.info();
  // The last ring that is not a pole: θ = (N−2)·Δθ for a full sphere, π/2 for a hemisphere.
  const int ring = info.hemisphere ? info.ntheta - 1 : info.ntheta - 2;
  const View view{ring * info.dtheta(), 0.0};
  const Image from_stack = stack.render(view, info.geometry, false);
  renderer.start(view, info.geometry);
  const Image direct = renderer.image(info.levels);
  double diff = 0, ref = 0;
  for (std::size_t i = 0; i < direct.pixels.size() && i < from_stack.pixels.size(); ++i) {
    diff += std::pow(double(from_stack.pixels[i]) - double(direct.pixels[i]), 2);
    ref += std::pow(double(direct.pixels[i]), 2);
  }
  // Relative L2; an all-zero view (empty volume) must come out all zero.
  const double err = ref > 0 ? std::sqrt(diff / ref) : std::sqrt(diff);
  if (!(err <= 1e-3))
    fail(ErrorKind::Data, path + ": payload does not match its header: the node at theta " +
                              number(view.theta * 180 / 3.14159265358979323846) +
                              " deg differs from the renderer's image by rel. L2 " + number(err) +
                              " (fields 'hemisphere'/'ntheta' forged, or coefficients from other settings)");
}

}  // namespace fwvr::validation
