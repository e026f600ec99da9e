// World views → index-frame views (docs/contract.md "Conventions/View"), and the named patient views.
#include <cmath>
#include <map>

#include "fwvr/view.hpp"

namespace fwvr {
namespace {

Vec3 transpose_times(const Mat3& m, const Vec3& x) {
  Vec3 y{};
  for (int c = 0; c < 3; ++c) y[c] = m[c] * x[0] + m[3 + c] * x[1] + m[6 + c] * x[2];
  return y;
}

}  // namespace

View index_view(const View& world, const Mat3& direction, const Vec3& world_centre) {
  if (world.index_frame) return world;
  View out = world;
  out.basis = ViewBasis{transpose_times(direction, world.direction()), transpose_times(direction, world.u()),
                        transpose_times(direction, world.v())};
  if (world.isocenter) {
    const Vec3& p = *world.isocenter;
    out.isocenter =
        transpose_times(direction, {p[0] - world_centre[0], p[1] - world_centre[1], p[2] - world_centre[2]});
  }
  out.index_frame = true;
  return out;
}

View index_view(const View& world, const Volume& volume) {
  return index_view(world, volume.world_direction(), volume.world_centre());
}

std::optional<View> named_view(const std::string& name) {
  // LPS world: +x left, +y posterior, +z superior. θ = 90° views have v = (0, 0, -1): rows run
  // inferior, so superior is up. AP: the beam runs anterior → posterior (d = +y).
  static const std::map<std::string, std::pair<double, double>> views = {
      {"AP", {90, 90}},    // d = +y; columns u = -x: the patient's right at the image's right
      {"PA", {90, 270}},   // d = -y; u = +x: the patient's left at the right
      {"LL", {90, 0}},     // left lateral, beam right → left, d = +x; u = +y: posterior at the right
      {"RL", {90, 180}},   // right lateral, d = -x; u = -y: anterior at the right
      {"SI", {180, 270}},  // d = -z (from above); v = +y: anterior up; u = +x: left at the right
      {"IS", {0, 90}},     // d = +z (from below); v = +y: anterior up; u = -x: right at the right
  };
  auto it = views.find(name);
  if (it == views.end()) return std::nullopt;
  return View::degrees(it->second.first, it->second.second);
}

}  // namespace fwvr
