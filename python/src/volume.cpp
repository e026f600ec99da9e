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

std::string shortest(double x) { return nb::cast<std::string>(nb::repr(nb::float_(x))); }

// Applies values= and records the rule that chose it: 'auto' is the library's rule
// (automatic_value_map: a least voxel below -500 means Hounsfield units), resolved here so the
// plan can say which way it went and why.
void map_values(PyVolume& v, const std::string& values) {
  ValueMapping mapping = parse_value_mapping(values);
  std::string rule;
  if (mapping.map == ValueMap::automatic) {
    const float* x = v.volume.data();
    float lo = v.volume.size() ? x[0] : 0.0f;
    for (std::size_t i = 1; i < v.volume.size(); ++i) lo = x[i] < lo ? x[i] : lo;
    mapping.map = automatic_value_map(lo);
    rule = "auto: the least voxel is " + shortest(lo) +
           (mapping.map == ValueMap::hu_to_mu
                ? " (< -500), so the values were taken as Hounsfield units: mu = max(0, (HU+1000)/1000)"
                : " (>= -500), so the values were used as given (attenuations); values='hu' maps CT numbers");
  } else if (mapping.map == ValueMap::hu_to_mu) {
    rule = "hu: mu = max(0, (HU+1000)/1000)";
  } else if (mapping.map == ValueMap::window) {
    rule = values + ": clamped to [" + shortest(mapping.window_lo) + ", " + shortest(mapping.window_hi) +
           "], rescaled to [0, 1]";
  } else {
    rule = "none: used as given";
  }
  const ValueMap applied = apply_value_mapping(v.volume, mapping);
  v.value_map = applied == ValueMap::hu_to_mu ? "hu" : applied == ValueMap::window ? "window" : "none";
  v.value_rule = rule;
  if (!v.volume.external) v.owner = nb::none();  // the mapping made the library's own copy
}

// dtype= of a raw file (a NumPy dtype or its name) as RawOptions' type and byte order.
void raw_type_of(const nb::object& dtype, RawOptions& raw) {
  nb::module_ np = nb::module_::import_("numpy");
  nb::object d;
  try {
    d = np.attr("dtype")(dtype);
  } catch (nb::python_error&) {
    fail(ErrorKind::Usage, "load: dtype " + nb::cast<std::string>(nb::repr(dtype)) + " is not a NumPy dtype");
  }
  const std::string kind = nb::cast<std::string>(d.attr("kind"));
  const long size = nb::cast<long>(d.attr("itemsize"));
  std::string type;
  if (kind == "u" && size <= 4) type = "uint" + std::to_string(8 * size);
  if (kind == "i" && size <= 4) type = "int" + std::to_string(8 * size);
  if (kind == "f" && size == 4) type = "float";
  if (kind == "f" && size == 8) type = "double";
  if (type.empty())
    fail(ErrorKind::Usage, "load: dtype " + nb::cast<std::string>(d.attr("name")) +
                               " is not one raw files hold (uint8..uint32, int8..int32, float32, float64)");
  raw.type = type;
  // '>' big-endian; '=' native and '<' little (this library's hosts are little-endian); '|' one byte.
  raw.big_endian = nb::cast<std::string>(d.attr("byteorder")) == ">";
}

std::array<std::size_t, 3> dims_of(const nb::object& dims, const std::string& what) {
  if (nb::isinstance<nb::str>(dims) || !nb::hasattr(dims, "__len__") || nb::len(dims) != 3)
    fail(ErrorKind::Usage, what + ": dims must be three positive integers (Nx, Ny, Nz), x first");
  std::array<std::size_t, 3> out{};
  for (int a = 0; a < 3; ++a) {
    const long n = PyLong_AsLong(nb::handle(dims[a]).ptr());
    if (n == -1 && PyErr_Occurred()) {
      PyErr_Clear();
      fail(ErrorKind::Usage, what + ": dims must be three positive integers (Nx, Ny, Nz), x first");
    }
    if (n < 1)
      fail(ErrorKind::Usage, what + ": dims " + std::string("xyz").substr(a, 1) + " = " + std::to_string(n) +
                                 ": must be a positive integer");
    out[a] = std::size_t(n);
  }
  return out;
}

PyVolume* load(const std::string& path, const std::string& values, const nb::object& spacing, const nb::object& dims,
               const nb::object& dtype, std::size_t header_bytes) {
  RawOptions raw;
  if (!dims.is_none()) raw.dims = dims_of(dims, "load");
  if (!dtype.is_none()) raw_type_of(dtype, raw);
  if (raw.dims.has_value() != raw.type.has_value())
    fail(ErrorKind::Usage, "load: a raw file needs dims=(Nx, Ny, Nz) and dtype= together");
  if (header_bytes && !raw.dims) fail(ErrorKind::Usage, "load: header_bytes= is for raw files (with dims= and dtype=)");
  raw.header_bytes = header_bytes;
  if (raw.dims && !spacing.is_none()) raw.spacing = spacing_of(spacing);
  auto* out = new PyVolume;
  try {
    Phantom phantom;
    if (!parse_phantom_spec(path, phantom, out->volume)) {
      nb::gil_scoped_release release;
      out->volume = load_volume_file(path, raw);
    } else if (raw.dims) {
      fail(ErrorKind::Usage, "load: dims=/dtype= are for raw files, not phantom specs");
    }
    if (!spacing.is_none()) out->volume.spacing = spacing_of(spacing);
    map_values(*out, values);
  } catch (...) {
    delete out;
    throw;
  }
  return out;
}

// The voxels [z][y][x] float32 of an array given in `axes` order ('zyx' or 'xyz'), checked
// against dims=(Nx, Ny, Nz) when given.
nb::object ordered_voxels(const nb::handle& array, const std::string& axes, const nb::object& dims) {
  if (axes != "zyx" && axes != "xyz")
    fail(ErrorKind::Usage, "Volume: axes='" + axes +
                               "' is unknown: 'zyx' (array[z][y][x], NumPy/SimpleITK order) or "
                               "'xyz' (array[x][y][z], nibabel order)");
  nb::object a = as_float32(array);
  if (axes == "xyz") {
    nb::module_ np = nb::module_::import_("numpy");
    a = np.attr("ascontiguousarray")(a.attr("transpose")(2, 1, 0));
  }
  if (!dims.is_none()) {
    const std::array<std::size_t, 3> want = dims_of(dims, "Volume");
    const nb::tuple shape = nb::cast<nb::tuple>(a.attr("shape"));  // (Nz, Ny, Nx) now
    const std::array<std::size_t, 3> got{nb::cast<std::size_t>(shape[2]), nb::cast<std::size_t>(shape[1]),
                                         nb::cast<std::size_t>(shape[0])};
    if (got != want) {
      auto str = [](const std::array<std::size_t, 3>& d) {
        return "(" + std::to_string(d[0]) + ", " + std::to_string(d[1]) + ", " + std::to_string(d[2]) + ")";
      };
      const bool transposed = got[0] == want[2] && got[1] == want[1] && got[2] == want[0];
      fail(ErrorKind::Usage, "Volume: with axes='" + axes + "' the array's shape gives (Nx, Ny, Nz) = " + str(got) +
                                 ", but dims=" + str(want) + " was given" +
                                 (transposed ? (axes == "zyx" ? ": an [x][y][z] array (nibabel's) needs axes='xyz'"
                                                              : ": a [z][y][x] array needs axes='zyx'")
                                             : ""));
    }
  }
  return a;
}

}  // namespace

void bind_volume(nb::module_& m) {
  nb::class_<PyVolume>(
      m, "Volume",
      "A scalar volume on a regular grid: voxels indexed [z][y][x] (x fastest, C order, as\n"
      "SimpleITK.GetArrayFromImage gives them), spacing (sx, sy, sz) in world units per voxel (x, y, z\n"
      "order, as SimpleITK.GetSpacing). Without origin/direction the volume's centre is the world origin:\n"
      "voxel [k][j][i] sits at ((i-(Nx-1)/2)·sx, (j-(Ny-1)/2)·sy, (k-(Nz-1)/2)·sz) (docs/contract.md), world LPS.\n\n"
      "Volume(array, spacing=1.0, values='auto', origin=None, direction=None, axes='zyx', dims=None):\n"
      "  array   3-D array [z][y][x]. A C-contiguous native float32 array is used in place, NOT copied:\n"
      "          keep it unchanged while renderers are built from it. Any other real dtype or layout is\n"
      "          converted to C-contiguous float32 once, here.\n"
      "  spacing a number or (sx, sy, sz), positive and finite, else UsageError.\n"
      "  values  'auto' (default, as fwvr.load: data whose least value is below -500 is taken as HU and\n"
      "          mapped to mu = max(0, (HU+1000)/1000), anything else used as given), 'none', 'hu',\n"
      "          'window:LO,HI'; a mapping that changes values works on a copy. The rule applied is\n"
      "          .value_rule (and a Renderer's plan['values_rule']).\n"
      "  origin  (x, y, z): world position (LPS, world units) of voxel [0][0][0] (SimpleITK.GetOrigin).\n"
      "  direction 3x3, or 9 numbers row-major (SimpleITK.GetDirection): column c is index axis c's world\n"
      "          direction (c = x, y, z); orthonormal within 1e-6 (a reflection allowed), else UsageError.\n"
      "          With either given voxel [k][j][i] sits at origin + direction @ (i·sx, j·sy, k·sz); a\n"
      "          missing origin then keeps the volume's centre at the world origin, a missing direction is I.\n"
      "  axes    the array's index order: 'zyx' (array[z][y][x]: NumPy, SimpleITK.GetArrayFromImage) or\n"
      "          'xyz' (array[x][y][z]: nibabel's get_fdata(), copied to [z][y][x] here).\n"
      "  dims    (Nx, Ny, Nz), x first (SimpleITK.GetSize, a NIfTI header's dim[1:4]): when given, the\n"
      "          array's shape in `axes` order must match it, else UsageError (an [x][y][z] array passed\n"
      "          as [z][y][x] is caught here).\n"
      "NaN or Inf voxels raise DataError; a wrong ndim or dtype raises UsageError. A Volume pickles as its\n"
      "(mapped) voxels and geometry.")
      .def(
          "__init__",
          [](PyVolume* self, const nb::handle& array, const nb::object& spacing, const std::string& values,
             const nb::object& origin, const nb::object& direction, const std::string& axes, const nb::object& dims) {
            const std::array<double, 3> s = spacing_of(spacing);
            const auto given_origin = origin_of(origin);
            const auto given_direction = direction_of(direction);
            nb::object a = ordered_voxels(array, axes, dims);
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
          nb::arg("array"), nb::arg("spacing") = nb::none(), nb::arg("values") = "auto", nb::arg("origin") = nb::none(),
          nb::arg("direction") = nb::none(), nb::kw_only(), nb::arg("axes") = "zyx", nb::arg("dims") = nb::none())
      .def("__getstate__",
           [](nb::pointer_and_handle<PyVolume> self) {
             const PyVolume& p = *self.p;
             const Volume& v = p.volume;
             const std::size_t shape[3] = {v.dims[2], v.dims[1], v.dims[0]};
             // A copy: the pickle holds the voxels as they are now.
             nb::module_ np = nb::module_::import_("numpy");
             nb::object voxels = np.attr("array")(nb::ndarray<nb::numpy, const float>(v.data(), 3, shape, self.h));
             const Mat3& d = v.direction;
             return nb::make_tuple(1, voxels, nb::make_tuple(v.spacing[0], v.spacing[1], v.spacing[2]), v.has_transform,
                                   nb::make_tuple(v.origin[0], v.origin[1], v.origin[2]),
                                   nb::make_tuple(d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8]), v.source,
                                   v.stored_type, p.value_map, p.value_rule);
           })
      .def("__setstate__",
           [](PyVolume* self, const nb::tuple& t) {
             if (nb::len(t) != 10 || nb::cast<int>(t[0]) != 1)
               fail(ErrorKind::Usage, "Volume: a pickle of another fwvr version");
             nb::object a = as_float32(t[1]);
             Voxels voxels = nb::cast<Voxels>(a);
             PyVolume out;
             Volume& v = out.volume;
             v.dims = {voxels.shape(2), voxels.shape(1), voxels.shape(0)};
             for (int i = 0; i < 3; ++i) v.spacing[i] = nb::cast<double>(t[2][i]);
             v.has_transform = nb::cast<bool>(t[3]);
             for (int i = 0; i < 3; ++i) v.origin[i] = nb::cast<double>(t[4][i]);
             for (int i = 0; i < 9; ++i) v.direction[std::size_t(i)] = nb::cast<double>(t[5][i]);
             v.source = nb::cast<std::string>(t[6]);
             v.stored_type = nb::cast<std::string>(t[7]);
             v.external = voxels.data();
             out.owner = a;
             out.value_map = nb::cast<std::string>(t[8]);
             out.value_rule = nb::cast<std::string>(t[9]);
             new (self) PyVolume(std::move(out));
           })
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
          "value_rule", [](const PyVolume& v) { return v.value_rule; },
          "How value_map was chosen, in words (for values='auto': the least voxel and the rule).")
      .def_prop_ro(
          "_data_address", [](const PyVolume& v) { return reinterpret_cast<std::uintptr_t>(v.volume.data()); },
          "Address of the voxels the library reads (tests: no copy was made).")
      .def("__repr__", [](const PyVolume& v) {
        const Volume& x = v.volume;
        return "fwvr.Volume(shape=(" + std::to_string(x.dims[2]) + ", " + std::to_string(x.dims[1]) + ", " +
               std::to_string(x.dims[0]) + "), spacing=(" + std::to_string(x.spacing[0]) + ", " +
               std::to_string(x.spacing[1]) + ", " + std::to_string(x.spacing[2]) + "), source='" + x.source + "')";
      });

  m.def("load", &load, nb::arg("path"), nb::arg("values") = "auto", nb::arg("spacing") = nb::none(), nb::kw_only(),
        nb::arg("dims") = nb::none(), nb::arg("dtype") = nb::none(), nb::arg("header_bytes") = 0,
        nb::rv_policy::take_ownership,
        "Loads a volume file with the library's readers (the CLI's VOLUME): .nrrd/.nhdr, .mhd/.mha, .npy,\n"
        "NIfTI (.nii, .nii.gz, .hdr/.img: the sform or qform as ITK picks it, RAS turned to LPS),\n"
        "a DICOM CT series directory, or a phantom spec 'phantom:NAME[:N]' (shepp-logan, gaussians; extent N,\n"
        "spacing 1). The file's origin and direction (LPS) come with it (.origin, .direction).\n"
        "values: the CLI's --values, default 'auto' (data with min < -500 is taken as HU and mapped to\n"
        "mu = max(0, (HU+1000)/1000)), as fwvr.Volume; spacing overrides the file's (x, y, z).\n"
        "Raw files (.raw, .raw.gz, or any file without a header): dims=(Nx, Ny, Nz) x first, dtype= a NumPy\n"
        "dtype or name ('int16', '>u2', np.float32; '>' = big-endian), header_bytes= bytes to skip; voxels\n"
        "x fastest. Bad files raise DataError.");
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
