#pragma once
// The views of render() and render_many() from their Python arguments: (theta, phi) in degrees,
// rotation matrices, quaternions, rotation vectors or rigid poses, with a shared or per-view
// isocentre. A rotation R maps the image's axes to world (LPS) directions:
//   R[:, 0] = v (increasing row index), R[:, 1] = u (increasing column index), R[:, 2] = d (beam),
// so R(theta, phi) = Rz(phi) @ Ry(theta) and the identity is the view theta = phi = 0.
// A pose is [[R, t], [0, 0, 0, 1]]: t is the view's isocentre (world point on the centre ray).
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"

namespace fwvr::py {

// The Python keywords that give a batch's (or one render's) poses; None where not given.
struct PoseArgs {
  nb::object views;        // (N, 2) theta, phi in degrees
  nb::object rotations;    // (N, 3, 3)
  nb::object quaternions;  // (N, 4) w, x, y, z
  nb::object rotvecs;      // (N, 3) axis * angle (radians)
  nb::object poses;        // (N, 4, 4)
  nb::object isocenters;   // (N, 3)
  nb::object isocenter;    // (3,), shared by every view
};

// render_many's views. Errors name `what` and the index of the bad entry.
std::vector<View> batch_views(const PoseArgs& args, const std::string& what);
// render()'s single pose keywords as a batch of one: rotation (3, 3), quaternion (4,), rotvec
// (3,), pose (4, 4); None where not given. Empty when none of them was given.
std::optional<View> single_pose_view(const nb::object& rotation, const nb::object& quaternion, const nb::object& rotvec,
                                     const nb::object& pose, const nb::object& isocenter);
// (theta, phi) in degrees as a View; theta outside [0, 180] is UsageError naming `what`.
View angle_view(double theta, double phi, const std::string& what);
// A sequence of (theta, phi) pairs or an (N, 2) array (known_views= too).
std::vector<View> angle_views(const nb::handle& views, const std::string& what);
// One isocentre (x, y, z), world LPS; a batch of them is UsageError pointing at isocenters=.
std::optional<Vec3> isocenter_of(const nb::object& iso, const std::string& what);

}  // namespace fwvr::py
