// fwvr.Volume and fwvr.load: NumPy arrays [z][y][x] in (without a copy when they are
// C-contiguous float32), files through the library's readers.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>

#include "common.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/values.hpp"

namespace fwvr::py {
namespace {

using Voxels = nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

// spacing: one number (isotropic) or (sx, sy, sz), in x, y, z order (SimpleITK's GetSpacing()).
std::array<double, 3> spacing_of(const nb::object& spacing) {
  std::array<double, 3> s{1, 1, 1};
  if (spacing.is_none()) return s;
  if (nb::isinstance<nb::str>(spacing) || nb::isinstance<nb::bytes>(spacing))
    throw nb::type_error("Volume: spacing: expected a number or three numbers (sx, sy, sz), got a string");
  if (nb::isinstance<nb::float_>(spacing) || nb::isinstance<nb::int_>(spacing)) {
    s.fill(number(spacing, "Volume: spacing"));
  } else {
    if (!nb::hasattr(spacing, "__len__") || nb::len(spacing) != 3)
      fail(ErrorKind::Usage, "Volume: spacing must be a number or three numbers (sx, sy, sz)");
    for (int a = 0; a < 3; ++a) s[a] = number(spacing[a], "Volume: spacing");
  }
  for (int a = 0; a < 3; ++a)
    if (!(s[a] > 0) || !std::isfinite(s[a]))
      fail(ErrorKind::Usage, "Volume: spacing " + std::string("xyz").substr(a, 1) + " = " + std::to_string(s[a]) +
                                 ": must be a positive finite number (world units per voxel)");
  return s;
}

// origin: None or (x, y, z), world LPS, finite (the position of voxel [0][0][0]).
std::optional<std::array<double, 3>> origin_of(const nb::object& origin) {
  if (origin.is_none()) return std::nullopt;
  if (nb::isinstance<nb::str>(origin) || nb::isinstance<nb::bytes>(origin))
    throw nb::type_error("Volume: origin: expected three numbers (x, y, z), got a string");
  if (!nb::hasattr(origin, "__len__") || nb::len(origin) != 3)
    fail(ErrorKind::Usage, "Volume: origin must be three numbers (x, y, z), world LPS");
  std::array<double, 3> o{};
  for (int a = 0; a < 3; ++a) o[a] = number(origin[a], "Volume: origin");
  for (double x : o)
    if (!std::isfinite(x) || std::fabs(x) > 1e9)
      fail(ErrorKind::Usage, "Volume: origin must be finite (each component within 1e9)");
  return o;
}

// direction: None, a 3x3 matrix or 9 numbers row-major (SimpleITK's GetDirection()); column c is
// index axis c's (x, y, z) world direction. Orthonormal within 1e-6 (a reflection allowed): the
// renderers rotate views by its transpose, which is its inverse only then.
std::optional<Mat3> direction_of(const nb::object& direction) {
  if (direction.is_none()) return std::nullopt;
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a = np.attr("asarray")(direction, "dtype"_a = np.attr("float64"));
  if (nb::cast<long>(a.attr("size")) != 9)
    fail(ErrorKind::Usage, "Volume: direction must be a 3x3 matrix or 9 numbers row-major (columns = index axes)");
  a = np.attr("ascontiguousarray")(a.attr("reshape")(9));
  auto flat = nb::cast<nb::ndarray<const double, nb::ndim<1>, nb::c_contig>>(a);
  Mat3 m{};
  for (std::size_t i = 0; i < 9; ++i) m[i] = flat(i);
  for (int c = 0; c < 3; ++c)
    for (int d = 0; d < 3; ++d) {
      double dot = 0;
      for (int r = 0; r < 3; ++r) dot += m[std::size_t(3 * r + c)] * m[std::size_t(3 * r + d)];
      if (!(std::fabs(dot - (c == d ? 1.0 : 0.0)) <= 1e-6))
        fail(ErrorKind::Usage, "Volume: direction's columns must be orthonormal within 1e-6 (column " +
                                   std::to_string(c) + " . column " + std::to_string(d) + " = " + std::to_string(dot) +
                                   ")");
    }
  return m;
}

// Gives `v` the transform: a missing origin keeps the volume's centre at the world origin (as the
// CLI's --direction without --origin); neither given keeps has_transform false.
void set_transform(Volume& v, const std::optional<std::array<double, 3>>& origin, const std::optional<Mat3>& dir) {
  if (!origin && !dir) return;
  v.has_transform = true;
  v.direction = dir ? *dir : kIdentity3;
  v.origin = {0, 0, 0};
  const std::array<double, 3> c = v.world_centre();
  v.origin = origin ? *origin : std::array<double, 3>{-c[0], -c[1], -c[2]};
}

nb::object vec3_array(const std::array<double, 3>& x) {
  nb::module_ np = nb::module_::import_("numpy");
  return np.attr("array")(nb::make_tuple(x[0], x[1], x[2]), "dtype"_a = np.attr("float64"));
}

// The array as C-contiguous native float32 (itself when it is one, else one converted copy).
nb::object as_float32(const nb::handle& array) {
  nb::module_ np = nb::module_::import_("numpy");
  nb::object a = np.attr("asarray")(array);
  const std::string kind = nb::cast<std::string>(a.attr("dtype").attr("kind"));
  if (kind.size() != 1 || std::string("biuf").find(kind[0]) == std::string::npos)
    fail(ErrorKind::Usage, "Volume: dtype " + nb::cast<std::string>(a.attr("dtype").attr("name")) +
                               " is not a real number type (bool, int, uint or float)");
  const long ndim = nb::cast<long>(a.attr("ndim"));
  if (ndim != 3)
    fail(ErrorKind::Usage,
         "Volume: the array has " + std::to_string(ndim) + " dimensions; a volume is 3-D, indexed [z][y][x]");
  const nb::object f32 = np.attr("dtype")("float32");
  if (!a.attr("dtype").equal(f32) || !nb::cast<bool>(a.attr("flags").attr("c_contiguous")))
    a = np.attr("ascontiguousarray")(a, "dtype"_a = f32);
  return a;
}

// NaN or Inf anywhere would make every image NaN: refused as the file readers refuse them.
void require_finite_voxels(const float* v, std::size_t n) {
  std::size_t bad = 0, first = n;
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) {
      if (bad++ == 0) first = i;
    }
  if (bad)
    fail(ErrorKind::Data, "Volume: " + std::to_string(bad) + " of " + std::to_string(n) +
                              " voxels are NaN or Inf (the first at flat index " + std::to_string(first) + ")");
}

void map_values(PyVolume& v, const std::string& values) {
  const ValueMap applied = apply_value_mapping(v.volume, parse_value_mapping(values));
  v.value_map = applied == ValueMap::hu_to_mu ? "hu" : applied == ValueMap::window ? "window" : "none";
  if (!v.volume.external) v.owner = nb::none();  // the mapping made the library's own copy
}

PyVolume* load(const std::string& path, const std::string& values, const nb::object& spacing) {
  auto* out = new PyVolume;
  try {
    Phantom phantom;
    if (!parse_phantom_spec(path, phantom, out->volume)) {
      nb::gil_scoped_release release;
      out->volume = load_volume_file(path);
    }
    if (!spacing.is_none()) out->volume.spacing = spacing_of(spacing);
    map_values(*out, values);
  } catch (...) {
    delete out;
    throw;
  }
  return out;
}

}  // namespace

void bind_volume(nb::module_& m) {
  nb::class_<PyVolume>(
      m, "Volume",
      "A scalar volume on a regular grid: voxels indexed [z][y][x] (x fastest, C order, as\n"
      "SimpleITK.GetArrayFromImage gives them), spacing (sx, sy, sz) in world units per voxel (x, y, z\n"
      "order, as SimpleITK.GetSpacing). Without origin/direction the volume's centre is the world origin:\n"
      "voxel [k][j][i] sits at ((i-(Nx-1)/2)·sx, (j-(Ny-1)/2)·sy, (k-(Nz-1)/2)·sz) (docs/contract.md), world LPS.\n\n"
      "Volume(array, spacing=1.0, values='none', origin=None, direction=None):\n"
      "  array   3-D array [z][y][x]. A C-contiguous native float32 array is used in place, NOT copied:\n"
      "          keep it unchanged while renderers are built from it (they keep no reference after).\n"
      "          Any other real dtype or layout is converted to C-contiguous float32 once, here.\n"
      "  spacing a number or (sx, sy, sz), positive and finite, else UsageError.\n"
      "  values  'none' (as given), 'auto' (HU when min < -500), 'hu' (mu = max(0, (HU+1000)/1000)),\n"
      "          'window:LO,HI'; a mapping that changes values works on a copy.\n"
      "  origin  (x, y, z): world position (LPS, world units) of voxel [0][0][0] (SimpleITK.GetOrigin).\n"
      "  direction 3x3, or 9 numbers row-major (SimpleITK.GetDirection): column c is index axis c's world\n"
      "          direction (c = x, y, z); orthonormal within 1e-6 (a reflection allowed), else UsageError.\n"
      "          With either given voxel [k][j][i] sits at origin + direction @ (i·sx, j·sy, k·sz); a\n"
      "          missing origin then keeps the volume's centre at the world origin, a missing direction is I.\n"
      "NaN or Inf voxels raise DataError; a wrong ndim or dtype raises UsageError.")
      .def(
          "__init__",
          [](PyVolume* self, const nb::handle& array, const nb::object& spacing, const std::string& values,
             const nb::object& origin, const nb::object& direction) {
            const std::array<double, 3> s = spacing_of(spacing);
            const auto given_origin = origin_of(origin);
            const auto given_direction = direction_of(direction);
            nb::object a = as_float32(array);
            Voxels voxels = nb::cast<Voxels>(a);
            for (std::size_t d = 0; d < 3; ++d)
              if (voxels.shape(d) == 0) fail(ErrorKind::Usage, "Volume: the array has an empty axis");
            require_finite_voxels(voxels.data(), voxels.size());
            PyVolume out;
            Volume& v = out.volume;
            v.dims = {voxels.shape(2), voxels.shape(1), voxels.shape(0)};
            v.spacing = s;
            v.source = "array";
            v.stored_type = "float";
            v.external = voxels.data();
            out.owner = a;
            set_transform(v, given_origin, given_direction);
            map_values(out, values);
            new (self) PyVolume(std::move(out));  // only once nothing can fail
          },
          nb::arg("array"), nb::arg("spacing") = nb::none(), nb::arg("values") = "none", nb::arg("origin") = nb::none(),
          nb::arg("direction") = nb::none())
      .def_prop_ro(
          "array",
          [](nb::pointer_and_handle<PyVolume> self) {
            const PyVolume& v = *self.p;
            if (v.volume.external) return nb::borrow<nb::object>(v.owner);
            const std::size_t shape[3] = {v.volume.dims[2], v.volume.dims[1], v.volume.dims[0]};
            return nb::cast(nb::ndarray<nb::numpy, const float>(v.volume.data(), 3, shape, self.h));
          },
          "The voxels, float32 [z][y][x]: the array given (when used in place) or a read-only view of the "
          "library's copy.")
      .def_prop_ro(
          "spacing",
          [](const PyVolume& v) {
            return nb::make_tuple(v.volume.spacing[0], v.volume.spacing[1], v.volume.spacing[2]);
          },
          "(sx, sy, sz), world units per voxel, x first.")
      .def_prop_ro(
          "origin", [](const PyVolume& v) { return vec3_array(v.volume.world_origin()); },
          "float64 (3,): world position (LPS, world units) of voxel [0][0][0] (SimpleITK.GetOrigin order);\n"
          "without a transform the one that centres the volume on the world origin.")
      .def_prop_ro(
          "direction",
          [](const PyVolume& v) {
            const Mat3 d = v.volume.world_direction();
            nb::module_ np = nb::module_::import_("numpy");
            nb::list rows;
            for (int r = 0; r < 3; ++r) rows.append(nb::make_tuple(d[3 * r], d[3 * r + 1], d[3 * r + 2]));
            return np.attr("array")(rows, "dtype"_a = np.attr("float64"));
          },
          "float64 (3, 3): column c is index axis c's world direction (LPS); .ravel() is\n"
          "SimpleITK.GetDirection()'s order. The identity without a transform.")
      .def_prop_ro(
          "has_transform", [](const PyVolume& v) { return v.volume.has_transform; },
          "True when the file or the constructor gave an origin/direction (else the centred identity).")
      .def_prop_ro(
          "shape",
          [](const PyVolume& v) { return nb::make_tuple(v.volume.dims[2], v.volume.dims[1], v.volume.dims[0]); },
          "(Nz, Ny, Nx), the array's shape.")
      .def_prop_ro(
          "source", [](const PyVolume& v) { return v.volume.source; },
          "The file path or phantom spec ('array' for arrays).")
      .def_prop_ro(
          "stored_type", [](const PyVolume& v) { return v.volume.stored_type; },
          "The element type on disk (uint8, int16, float, ...).")
      .def_prop_ro(
          "value_map", [](const PyVolume& v) { return v.value_map; },
          "The value mapping applied: 'none', 'hu' or 'window'.")
      .def_prop_ro(
          "_data_address", [](const PyVolume& v) { return reinterpret_cast<std::uintptr_t>(v.volume.data()); },
          "Address of the voxels the library reads (tests: no copy was made).")
      .def("__repr__", [](const PyVolume& v) {
        const Volume& x = v.volume;
        return "fwvr.Volume(shape=(" + std::to_string(x.dims[2]) + ", " + std::to_string(x.dims[1]) + ", " +
               std::to_string(x.dims[0]) + "), spacing=(" + std::to_string(x.spacing[0]) + ", " +
               std::to_string(x.spacing[1]) + ", " + std::to_string(x.spacing[2]) + "), source='" + x.source + "')";
      });

  m.def("load", &load, nb::arg("path"), nb::arg("values") = "auto", nb::arg("spacing") = nb::none(),
        nb::rv_policy::take_ownership,
        "Loads a volume file with the library's readers (the CLI's VOLUME): .nrrd/.nhdr, .mhd/.mha, .npy,\n"
        "NIfTI (.nii, .nii.gz, .hdr/.img: the sform or qform as ITK picks it, RAS turned to LPS),\n"
        "a DICOM CT series directory, or a phantom spec 'phantom:NAME[:N]' (shepp-logan, gaussians; extent N,\n"
        "spacing 1). The file's origin and direction (LPS) come with it (.origin, .direction).\n"
        "values: the CLI's --values, default 'auto' (data with min < -500 is taken as HU and mapped to\n"
        "mu = max(0, (HU+1000)/1000)); spacing overrides the file's (x, y, z). Bad files raise DataError.");
  m.def(
      "phantom_projection",
      [](const std::string& spec, double theta, double phi, int width, int height, double pixel) {
        Phantom phantom;
        Volume volume;
        if (!parse_phantom_spec(spec, phantom, volume))
          fail(ErrorKind::Usage, "phantom_projection: '" + spec + "' is not a phantom spec phantom:NAME[:N]");
        const ImageGeometry g{width, height, pixel};
        Image image;
        {
          nb::gil_scoped_release release;
          image = phantom.project(View::degrees(theta, phi), g);
        }
        return image_array(std::move(image.pixels), std::size_t(height), std::size_t(width));
      },
      nb::arg("spec"), nb::arg("theta"), nb::arg("phi"), nb::arg("width"), nb::arg("height"), nb::arg("pixel"),
      "The exact (analytic) line-integral image of a phantom spec, float32 (H, W): the reference the\n"
      "renderers are tested against. Angles in degrees, pixel in world units (docs/contract.md pixel rays).");
}

}  // namespace fwvr::py
