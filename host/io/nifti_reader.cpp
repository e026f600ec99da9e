// NIfTI-1 / NIfTI-2 reader (.nii, .nii.gz, .hdr/.img pairs) through the NIfTI C library
// (Debian libnifti2-dev: its nifti2_io reads both versions, gzip through znzlib). The library
// parses the header and computes the qform and sform matrices; this file picks one by ITK's
// rule, converts it from NIfTI's RAS world to LPS, and turns the voxels into floats.
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "base/bounded_read.hpp"
#include "base/checked_math.hpp"
#include "base/geometry_util.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/plane_readers.hpp"
#include "io/voxel_convert.hpp"

#ifdef FWVR_HAVE_NIFTI
#include <zlib.h>

#include <cstring>

extern "C" {
#include <nifti2_io.h>
}
#endif

namespace fwvr {

bool nifti_supported() {
#ifdef FWVR_HAVE_NIFTI
  return true;
#else
  return false;
#endif
}

#ifndef FWVR_HAVE_NIFTI

namespace {
[[noreturn]] void no_nifti(const std::string& path) {
  base::data_error(path, "NIfTI input needs the NIfTI library: install libnifti2-dev and rebuild fwvr");
}
}  // namespace
Volume read_nifti(const std::string& path) { no_nifti(path); }
Volume read_nifti_header(const std::string& path) { no_nifti(path); }
Volume read_nifti_planes(const std::string& path, std::size_t, std::size_t) { no_nifti(path); }

#else

namespace {

using base::data_error;

struct NiftiFree {
  void operator()(nifti_image* nim) const { nifti_image_free(nim); }
};
using NiftiPtr = std::unique_ptr<nifti_image, NiftiFree>;

std::optional<io::VoxelType> voxel_type(int datatype) {
  switch (datatype) {
    case NIFTI_TYPE_UINT8:
      return io::VoxelType::UInt8;
    case NIFTI_TYPE_INT8:
      return io::VoxelType::Int8;
    case NIFTI_TYPE_UINT16:
      return io::VoxelType::UInt16;
    case NIFTI_TYPE_INT16:
      return io::VoxelType::Int16;
    case NIFTI_TYPE_UINT32:
      return io::VoxelType::UInt32;
    case NIFTI_TYPE_INT32:
      return io::VoxelType::Int32;
    case NIFTI_TYPE_UINT64:
      return io::VoxelType::UInt64;
    case NIFTI_TYPE_INT64:
      return io::VoxelType::Int64;
    case NIFTI_TYPE_FLOAT32:
      return io::VoxelType::Float;
    case NIFTI_TYPE_FLOAT64:
      return io::VoxelType::Double;
    default:
      return std::nullopt;
  }
}

bool gzipped(const std::string& path) { return base::has_suffix_ci(path, ".gz"); }

// The library reports failures on stderr at debug level 1 (its default); fwvr reports them as
// one Error line instead, so the library is kept quiet.
void quiet_library() {
  static std::once_flag once;
  std::call_once(once, [] { nifti_set_debug_level(0); });
}

// The library takes a 348-byte header without NIfTI's magic as Analyze 7.5, which has no
// transform: only a .hdr may be one, so a .nii whose magic is damaged is refused here instead
// of being read as a centred volume. zlib's gzread reads plain and gzipped files alike.
void check_magic(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) data_error(path, "cannot open");
  unsigned char h[348] = {};
  const int got = gzread(f, h, sizeof h);
  gzclose(f);
  if (got < 4) {
    if (gzipped(path))
      data_error(path, "truncated NIfTI header: " + std::to_string(std::max(got, 0)) +
                           " bytes after decompression, a NIfTI-1 header is 348 (NIfTI-2: 540)");
    return;  // (a plain file this short was refused by its size)
  }
  std::int32_t sizeof_hdr = 0;
  std::memcpy(&sizeof_hdr, h, 4);
  const std::int32_t swapped = std::int32_t(__builtin_bswap32(std::uint32_t(sizeof_hdr)));
  const bool v1 = sizeof_hdr == 348 || swapped == 348, v2 = sizeof_hdr == 540 || swapped == 540;
  auto is = [&](std::size_t at, char version) {
    return h[at] == 'n' && (h[at + 1] == '+' || h[at + 1] == 'i') && h[at + 2] == version && h[at + 3] == 0;
  };
  if ((v1 && got < 348) || (v2 && got < 8))
    data_error(path, "truncated NIfTI header: " + std::to_string(got) + " bytes" +
                         (gzipped(path) ? " after decompression" : "") + ", a NIfTI-1 header is 348 (NIfTI-2: 540)");
  if (v2 && is(4, '2')) return;
  if (v1 && is(344, '1')) return;
  if (v1 && base::has_suffix_ci(path, ".hdr")) return;  // Analyze 7.5
  if (v1 || v2) data_error(path, "not a NIfTI file: its magic is not \"n+1\" (NIfTI-1) or \"n+2\" (NIfTI-2)");
}

// The header through the library; every failure one Error(Data) line naming the file.
NiftiPtr open_header(const std::string& path) {
  quiet_library();
  const std::uint64_t size = base::regular_file_size(path);  // no FIFO, device or directory
  if (!gzipped(path) && size < 348)
    data_error(path, "truncated NIfTI header: the file has " + std::to_string(size) +
                         " bytes, a NIfTI-1 header alone is 348 (NIfTI-2: 540)");
  check_magic(path);
  NiftiPtr nim(nifti_image_read(path.c_str(), 0));
  if (!nim)
    data_error(path,
               "not a readable NIfTI-1/NIfTI-2 file: the header is missing, truncated or invalid "
               "(bad sizeof_hdr or magic, dimensions or datatype), or its image file is missing");
  if (nim->iname && path != nim->iname) base::regular_file_size(nim->iname);  // a .hdr's .img
  return nim;
}

// ITK's choice between the qform and the sform (itk::NiftiImageIO, ITK 5.x,
// SetImageIOOrientationFromNIfTI), for a grid that must be rigid:
//  - the sform is used when its code is > 0 and its 3×3 has orthogonal columns (no shear), and
//    either there is no qform (qform_code 0), or sform_code is 1 (NIFTI_XFORM_SCANNER_ANAT), or
//    it agrees with the qform (directions, spacings and offsets within 1e-4);
//  - else the qform when its code is > 0;
//  - else (both codes 0, e.g. Analyze 7.5) no transform: the volume is centred, as for files
//    without one (ITK puts voxel 0 at the origin instead);
//  - a sheared sform without a qform is refused.
// The spacing is pixdim (as ITK takes it), the direction the chosen matrix's unit columns.
enum class Form { none, qform, sform };

bool orthogonal_columns(const nifti_dmat44& m, double tol) {
  std::array<std::array<double, 3>, 3> c{};
  for (int j = 0; j < 3; ++j) {
    double len = 0;
    for (int i = 0; i < 3; ++i) len += m.m[i][j] * m.m[i][j];
    len = std::sqrt(len);
    if (!(len > 0) || !std::isfinite(len)) return false;
    for (int i = 0; i < 3; ++i) c[std::size_t(j)][std::size_t(i)] = m.m[i][j] / len;
  }
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      double dot = 0;
      for (int i = 0; i < 3; ++i) dot += c[std::size_t(a)][std::size_t(i)] * c[std::size_t(b)][std::size_t(i)];
      if (std::abs(dot) > tol) return false;
    }
  return true;
}

bool forms_agree(const nifti_dmat44& s, const nifti_dmat44& q, double tol) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      if (std::abs(s.m[i][j] - q.m[i][j]) > tol * std::max(1.0, std::abs(q.m[i][j]))) return false;
  return true;
}

Form choose_form(const nifti_image& nim) {
  const bool q = nim.qform_code > 0, s = nim.sform_code > 0;
  if (s && orthogonal_columns(nim.sto_xyz, 1e-4) &&
      (!q || nim.sform_code == NIFTI_XFORM_SCANNER_ANAT || forms_agree(nim.sto_xyz, nim.qto_xyz, 1e-4)))
    return Form::sform;
  if (q) return Form::qform;
  return Form::none;  // (a sheared sform without a qform is refused by the caller)
}

double pixdim(const std::string& path, double v, int axis) {
  if (!std::isfinite(v)) data_error(path, "pixdim[" + std::to_string(axis) + "] is not finite");
  v = std::abs(v);
  return v > 0 ? v : 1.0;  // 0: unknown, taken as 1 like every format without a spacing
}

// Header fields → Volume (no voxels): dims, spacing, type, transform.
Volume volume_of(const std::string& path, const nifti_image& nim, io::VoxelType& type) {
  if (nim.ndim < 3) data_error(path, "dim[0] is " + std::to_string(nim.ndim) + ": only 3-D volumes are supported");
  for (int d = 4; d <= 7 && d <= nim.dim[0]; ++d)
    if (nim.dim[d] > 1)
      data_error(path, "dim[" + std::to_string(d) + "] is " + std::to_string(nim.dim[d]) +
                           ": fwvr reads one 3-D volume (dim[4..7] must be 1); extract one volume first");
  const auto t = voxel_type(nim.datatype);
  if (!t)
    data_error(path, std::string("datatype ") + std::to_string(nim.datatype) + " (" +
                         nifti_datatype_to_string(nim.datatype) +
                         ") is not supported (expected a scalar integer or float32/float64 type)");
  type = *t;
  Volume v;
  v.source = path;
  v.stored_type = io::type_name(type);
  v.dims = {std::size_t(nim.nx), std::size_t(nim.ny), std::size_t(nim.nz)};
  if (nim.nx <= 0 || nim.ny <= 0 || nim.nz <= 0) data_error(path, "dim[1..3] must be > 0");
  base::checked_voxel_count(path, "dim", v.dims, io::type_size(type));
  v.spacing = {pixdim(path, nim.dx, 1), pixdim(path, nim.dy, 2), pixdim(path, nim.dz, 3)};

  const Form form = choose_form(nim);
  if (form == Form::none) {
    if (nim.sform_code > 0)
      data_error(path,
                 "the sform is sheared (its columns are not orthogonal) and there is no qform: "
                 "a sheared grid is not supported");
    return v;  // no transform: centred identity
  }
  const nifti_dmat44& m = form == Form::sform ? nim.sto_xyz : nim.qto_xyz;
  std::array<std::array<double, 3>, 3> cols{};
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t r = 0; r < 3; ++r) cols[c][r] = m.m[r][c];
  std::array<double, 3> len{};
  v.direction = base::unit_columns(cols, len, path, form == Form::sform ? "the sform" : "the qform");
  v.origin = {m.m[0][3], m.m[1][3], m.m[2][3]};
  for (double o : v.origin)
    if (!std::isfinite(o))
      data_error(path, form == Form::sform ? "the sform's offset is not finite" : "the qform's offset is not finite");
  base::flip_world_axes(v.origin, v.direction, true, true);  // NIfTI's RAS+ → LPS
  v.has_transform = true;
  return v;
}

// The data size a plain (uncompressed) file must have: the image bytes from vox_offset.
void check_plain_size(const std::string& path, const nifti_image& nim, std::size_t voxel_bytes) {
  const std::string image = nim.iname ? nim.iname : path;
  if (gzipped(image)) return;
  const std::uint64_t size = base::regular_file_size(image);
  const std::uint64_t offset = std::uint64_t(std::max<std::int64_t>(nim.iname_offset, 0));
  const std::uint64_t want = offset + voxel_bytes;
  if (size < want)
    data_error(image, "truncated NIfTI data: " + std::to_string(size) + " bytes, the header promises " +
                          std::to_string(want) + " (" + std::to_string(voxel_bytes) + " voxel bytes from offset " +
                          std::to_string(offset) + ")");
  if (size > want)
    data_error(image, "NIfTI file has " + std::to_string(size - want) + " bytes after the " +
                          std::to_string(voxel_bytes) + " voxel bytes the header promises");
}

Volume read_whole(const std::string& path, bool with_data) {
  NiftiPtr nim = open_header(path);
  io::VoxelType type{};
  Volume v = volume_of(path, *nim, type);
  const std::size_t count = v.count();
  const std::size_t bytes = count * io::type_size(type);
  check_plain_size(path, *nim, bytes);
  if (!with_data) return v;
  if (nifti_image_load(nim.get()) != 0 || !nim->data)
    data_error(path, "truncated or unreadable NIfTI data: fewer than the " + std::to_string(bytes) +
                         " voxel bytes the header promises" + (gzipped(path) ? " (or a damaged gzip stream)" : ""));
  // The library swapped the data to this host's byte order.
  v.voxels = io::convert_voxels(static_cast<const unsigned char*>(nim->data), count, type,
                                std::endian::native == std::endian::big, path, v.dims);
  // scl_slope/scl_inter: value = stored·slope + inter when slope is non-zero (NIfTI-1 §
  // "scl_slope"); 0 or NaN means no scaling, as nibabel reads it.
  const double slope = nim->scl_slope, inter = std::isnan(nim->scl_inter) ? 0.0 : nim->scl_inter;
  if (slope != 0 && !std::isnan(slope)) {
    if (!std::isfinite(slope) || !std::isfinite(inter)) data_error(path, "scl_slope/scl_inter are not finite");
    if (slope != 1 || inter != 0) {
      for (float& x : v.voxels) x = static_cast<float>(double(x) * slope + inter);
      io::check_finite_values(v.voxels, path, v.dims);
    }
  }
  return v;
}

}  // namespace

Volume read_nifti(const std::string& path) { return read_whole(path, true); }
Volume read_nifti_header(const std::string& path) { return read_whole(path, false); }

// NIfTI data is read whole (the library reads a file at once) and the planes copied out.
Volume read_nifti_planes(const std::string& path, std::size_t z_begin, std::size_t z_end) {
  Volume v = read_whole(path, false);
  base::check_plane_range(path, z_begin, z_end, v.dims[2]);
  Volume whole = read_whole(path, true);
  const std::size_t plane = v.dims[0] * v.dims[1];
  whole.voxels.erase(whole.voxels.begin() + std::ptrdiff_t(z_end * plane), whole.voxels.end());
  whole.voxels.erase(whole.voxels.begin(), whole.voxels.begin() + std::ptrdiff_t(z_begin * plane));
  whole.voxels.shrink_to_fit();
  return whole;
}

#endif

}  // namespace fwvr
