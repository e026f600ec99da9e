// poses.hpp: Python pose arguments → library Views (View::basis for rotations).
#include "poses.hpp"

#include <array>
#include <cmath>

#include "fwvr/error.hpp"

namespace fwvr::py {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The library accepts theta up to 1e-12 rad beyond [0, pi] (rounding of radians): the same here.
constexpr double kThetaSlackDeg = 1e-12 * 180.0 / kPi;
constexpr double kOrthoTol = 1e-6;  // View::basis's own bound: float rounding of a unit basis

std::string repr(double x) { return nb::cast<std::string>(nb::repr(nb::float_(x))); }

// `value` as a C-contiguous float64 array whose shape is `trailing` after a leading N (or exactly
// `trailing` when batch is false); UsageError naming `name` and the shape it has otherwise.
nb::object float_rows(const nb::handle& value, const std::string& name, const std::vector<long>& trailing, bool batch,
                      const std::string& form) {
  if (nb::isinstance<nb::str>(value) || nb::isinstance<nb::bytes>(value))
    throw nb::type_error((name + ": expected numbers " + form + ", got a string").c_str());
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a;
  try {
    a = np.attr("asarray")(value, "dtype"_a = np.attr("float64"));
  } catch (nb::python_error& e) {
    if (!e.matches(PyExc_ValueError) && !e.matches(PyExc_TypeError)) throw;
    fail(ErrorKind::Usage, name + ": expected numbers " + form + " (a ragged or non-numeric sequence was given)");
  }
  const nb::tuple shape = nb::cast<nb::tuple>(a.attr("shape"));
  bool ok = nb::len(shape) == trailing.size() + (batch ? 1 : 0);
  for (std::size_t i = 0; ok && i < trailing.size(); ++i)
    ok = nb::cast<long>(shape[i + (batch ? 1 : 0)]) == trailing[i];
  if (!ok)
    fail(ErrorKind::Usage, name + ": expected shape " + form + ", got " + nb::cast<std::string>(nb::repr(shape)));
  return np.attr("ascontiguousarray")(a);
}

using Rows = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

std::size_t rows_of(const nb::object& a) { return nb::cast<std::size_t>(a.attr("shape")[0]); }

void require_finite(const double* x, std::size_t n, const std::string& name) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) fail(ErrorKind::Usage, name + ": holds a NaN or Inf");
}

// R (row-major) as a view basis; UsageError naming `name` unless R is a rotation.
View rotation_view(const double* r, const std::string& name) {
  require_finite(r, 9, name);
  for (int c = 0; c < 3; ++c)
    for (int e = 0; e < 3; ++e) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += r[3 * k + c] * r[3 * k + e];
      if (!(std::fabs(dot - (c == e ? 1.0 : 0.0)) <= kOrthoTol))
        fail(ErrorKind::Usage, name + ": not a rotation: its columns are not orthonormal within 1e-6 (column " +
                                   std::to_string(c) + " . column " + std::to_string(e) + " = " + repr(dot) + ")");
    }
  const double det =
      r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]);
  if (det < 0)
    fail(ErrorKind::Usage, name +
                               ": a reflection (determinant -1), not a rotation; mirror images with "
                               "display='source' instead");
  View v;
  const Vec3 rows{r[0], r[3], r[6]}, cols{r[1], r[4], r[7]}, beam{r[2], r[5], r[8]};
  v.basis = ViewBasis{beam, cols, rows};
  return v;
}

// Unit quaternion (w, x, y, z) → rotation matrix, row-major.
std::array<double, 9> quaternion_matrix(const double* q, const std::string& name) {
  require_finite(q, 4, name);
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::fabs(n - 1.0) <= kOrthoTol))
    fail(ErrorKind::Usage,
         name + ": norm " + repr(n) + ": a rotation quaternion (w, x, y, z) has norm 1 (within 1e-6)");
  const double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

// Rotation vector (axis times angle in radians) → rotation matrix (Rodrigues), row-major.
std::array<double, 9> rotvec_matrix(const double* r, const std::string& name) {
  require_finite(r, 3, name);
  const double angle = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  // R = I + a K + b K^2 with K the cross-product matrix of r: a = sin(t)/t, b = (1 - cos t)/t^2
  // (their series below 1e-4, where the quotients lose digits).
  const double t2 = angle * angle;
  const double a = angle < 1e-4 ? 1 - t2 / 6 : std::sin(angle) / angle;
  const double b = angle < 1e-4 ? 0.5 - t2 / 24 : (1 - std::cos(angle)) / t2;
  const double x = r[0], y = r[1], z = r[2];
  return {1 - b * (y * y + z * z), -a * z + b * x * y,      a * y + b * x * z,
          a * z + b * x * y,       1 - b * (x * x + z * z), -a * x + b * y * z,
          -a * y + b * x * z,      a * x + b * y * z,       1 - b * (x * x + y * y)};
}

// A 4x4 rigid pose → its rotation's view with the translation as isocentre.
View pose_view(const double* p, const std::string& name) {
  require_finite(p, 16, name);
  if (!(p[12] == 0 && p[13] == 0 && p[14] == 0 && p[15] == 1))
    fail(ErrorKind::Usage, name + ": the last row of a rigid pose must be (0, 0, 0, 1)");
  const double r[9] = {p[0], p[1], p[2], p[4], p[5], p[6], p[8], p[9], p[10]};
  View v = rotation_view(r, name + " (its rotation [:3, :3])");
  v.isocenter = Vec3{p[3], p[7], p[11]};
  return v;
}

std::string indexed(const std::string& name, std::size_t i) { return name + "[" + std::to_string(i) + "]"; }

}  // namespace

View angle_view(double theta, double phi, const std::string& what) {
  if (!std::isfinite(theta) || theta < -kThetaSlackDeg || theta > 180.0 + kThetaSlackDeg)
    fail(ErrorKind::Usage, what + "theta=" + repr(theta) + " is outside [0, 180] degrees");
  if (!std::isfinite(phi)) fail(ErrorKind::Usage, what + "phi=" + repr(phi) + " is not a finite angle");
  return View::degrees(theta, phi);
}

std::vector<View> angle_views(const nb::handle& views, const std::string& what) {
  const nb::object a = float_rows(views, what, {2}, true, "(N, 2): (theta, phi) pairs in degrees");
  const auto rows = nb::cast<Rows>(a);
  std::vector<View> out;
  for (std::size_t i = 0; i < rows_of(a); ++i)
    out.push_back(angle_view(rows.data()[2 * i], rows.data()[2 * i + 1], indexed(what, i) + ": "));
  return out;
}

std::optional<Vec3> isocenter_of(const nb::object& iso, const std::string& what) {
  if (iso.is_none()) return std::nullopt;
  if (nb::isinstance<nb::str>(iso) || nb::isinstance<nb::bytes>(iso))
    throw nb::type_error((what + ": expected three numbers (x, y, z), got a string").c_str());
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a;
  try {
    a = np.attr("asarray")(iso, "dtype"_a = np.attr("float64"));
  } catch (nb::python_error& e) {
    if (!e.matches(PyExc_ValueError) && !e.matches(PyExc_TypeError)) throw;
    fail(ErrorKind::Usage, what + ": expected three numbers (x, y, z), world LPS");
  }
  const long ndim = nb::cast<long>(a.attr("ndim"));
  const long size = nb::cast<long>(a.attr("size"));
  if (ndim == 2 && nb::cast<long>(a.attr("shape")[1]) == 3)
    fail(ErrorKind::Usage, what +
                               ": one point (x, y, z) shared by the batch; per-view isocentres go in "
                               "isocenters= as an (N, 3) array");
  if (ndim != 1 || size != 3) fail(ErrorKind::Usage, what + ": expected three numbers (x, y, z), world LPS");
  a = np.attr("ascontiguousarray")(a);
  const auto c = nb::cast<Rows>(a);
  Vec3 out{c.data()[0], c.data()[1], c.data()[2]};
  for (double x : out)
    if (!std::isfinite(x) || std::fabs(x) > 1e9)
      fail(ErrorKind::Usage, what + ": must be finite (each component within 1e9)");
  return out;
}

std::vector<View> batch_views(const PoseArgs& a, const std::string& what) {
  struct Source {
    const char* name;
    const nb::object* value;
  };
  const Source sources[] = {{"views", &a.views},
                            {"rotations", &a.rotations},
                            {"quaternions", &a.quaternions},
                            {"rotvecs", &a.rotvecs},
                            {"poses", &a.poses}};
  std::vector<std::string> given;
  for (const Source& s : sources)
    if (!s.value->is_none()) given.push_back(s.name);
  if (given.size() != 1)
    fail(ErrorKind::Usage,
         what + ": give exactly one of views, rotations, quaternions, rotvecs or poses" +
             (given.empty() ? std::string(" (none was given)") : " (got " + given[0] + " and " + given[1] + ")"));
  if (!a.isocenter.is_none() && !a.isocenters.is_none())
    fail(ErrorKind::Usage, what + ": give isocenter (one for all views) or isocenters (one per view), not both");
  if (!a.poses.is_none() && (!a.isocenter.is_none() || !a.isocenters.is_none()))
    fail(ErrorKind::Usage, what + ": a pose's translation is its isocentre: give poses without isocenter(s)");
  const std::string name = what + ": " + given[0];
  std::vector<View> out;
  if (!a.views.is_none()) {
    out = angle_views(a.views, name);
  } else if (!a.poses.is_none()) {
    const nb::object p = float_rows(a.poses, name, {4, 4}, true, "(N, 4, 4): rigid poses");
    const auto rows = nb::cast<Rows>(p);
    for (std::size_t i = 0; i < rows_of(p); ++i) out.push_back(pose_view(rows.data() + 16 * i, indexed(name, i)));
  } else if (!a.rotations.is_none()) {
    const nb::object r = float_rows(a.rotations, name, {3, 3}, true, "(N, 3, 3): rotation matrices");
    const auto rows = nb::cast<Rows>(r);
    for (std::size_t i = 0; i < rows_of(r); ++i) out.push_back(rotation_view(rows.data() + 9 * i, indexed(name, i)));
  } else if (!a.quaternions.is_none()) {
    const nb::object q = float_rows(a.quaternions, name, {4}, true, "(N, 4): unit quaternions (w, x, y, z)");
    const auto rows = nb::cast<Rows>(q);
    for (std::size_t i = 0; i < rows_of(q); ++i) {
      const std::string at = indexed(name, i);
      out.push_back(rotation_view(quaternion_matrix(rows.data() + 4 * i, at).data(), at));
    }
  } else {
    const nb::object r = float_rows(a.rotvecs, name, {3}, true, "(N, 3): rotation vectors (axis * radians)");
    const auto rows = nb::cast<Rows>(r);
    for (std::size_t i = 0; i < rows_of(r); ++i) {
      const std::string at = indexed(name, i);
      out.push_back(rotation_view(rotvec_matrix(rows.data() + 3 * i, at).data(), at));
    }
  }
  if (!a.isocenters.is_none()) {
    const std::string iname = what + ": isocenters";
    const nb::object c = float_rows(a.isocenters, iname, {3}, true, "(N, 3): one (x, y, z) per view");
    if (rows_of(c) != out.size())
      fail(ErrorKind::Usage, iname + ": " + std::to_string(rows_of(c)) + " rows for " + std::to_string(out.size()) +
                                 " views (" + given[0] + ")");
    const auto rows = nb::cast<Rows>(c);
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double* x = rows.data() + 3 * i;
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(x[k]) || std::fabs(x[k]) > 1e9)
          fail(ErrorKind::Usage, indexed(iname, i) + ": must be finite (each component within 1e9)");
      out[i].isocenter = Vec3{x[0], x[1], x[2]};
    }
  } else if (!a.isocenter.is_none()) {
    const std::optional<Vec3> c = isocenter_of(a.isocenter, what + ": isocenter");
    for (View& v : out) v.isocenter = c;
  }
  return out;
}

std::optional<View> single_pose_view(const nb::object& rotation, const nb::object& quaternion, const nb::object& rotvec,
                                     const nb::object& pose, const nb::object& isocenter) {
  const nb::object* given[] = {&rotation, &quaternion, &rotvec, &pose};
  int count = 0;
  for (const nb::object* g : given) count += g->is_none() ? 0 : 1;
  if (count == 0) return std::nullopt;
  if (count > 1) fail(ErrorKind::Usage, "render: give one of rotation, quaternion, rotvec or pose");
  View v;
  if (!pose.is_none()) {
    if (!isocenter.is_none())
      fail(ErrorKind::Usage, "render: a pose's translation is its isocentre: give pose without isocenter");
    const nb::object p = float_rows(pose, "render: pose", {4, 4}, false, "(4, 4): a rigid pose");
    return pose_view(nb::cast<Rows>(p).data(), "render: pose");
  }
  if (!rotation.is_none()) {
    const nb::object r = float_rows(rotation, "render: rotation", {3, 3}, false, "(3, 3): a rotation matrix");
    v = rotation_view(nb::cast<Rows>(r).data(), "render: rotation");
  } else if (!quaternion.is_none()) {
    const nb::object q =
        float_rows(quaternion, "render: quaternion", {4}, false, "(4,): a unit quaternion (w, x, y, z)");
    v = rotation_view(quaternion_matrix(nb::cast<Rows>(q).data(), "render: quaternion").data(), "render: quaternion");
  } else {
    const nb::object r = float_rows(rotvec, "render: rotvec", {3}, false, "(3,): a rotation vector (axis * radians)");
    v = rotation_view(rotvec_matrix(nb::cast<Rows>(r).data(), "render: rotvec").data(), "render: rotvec");
  }
  v.isocenter = isocenter_of(isocenter, "render: isocenter");
  return v;
}

}  // namespace fwvr::py
