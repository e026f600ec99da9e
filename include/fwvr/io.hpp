#pragma once
// Volume and image file I/O. Every failure throws fwvr::Error with ErrorKind::Data
// (bad file/contents) or ErrorKind::Usage (bad option), naming the file and field.
#include <array>
#include <cstddef>
#include <optional>
#include <string>

#include "fwvr/export.hpp"
#include "fwvr/image.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

// Options a headerless .raw file needs (and that may override nothing else).
struct FWVR_API RawOptions {
  std::optional<std::array<std::size_t, 3>> dims;  // --dims X,Y,Z
  std::optional<std::string> type;                 // --type uint8|int8|uint16|int16|uint32|int32|float|double
  std::optional<std::array<double, 3>> spacing;    // --spacing SX,SY,SZ
  bool big_endian = false;                         // --endian big
  std::size_t header_bytes = 0;                    // bytes to skip at the start
  std::string series;                              // DICOM directory: --series UID (empty: the only one)
};

// Largest volume the readers accept (voxels); protects against absurd headers.
inline constexpr std::size_t kMaxVoxels = std::size_t(1) << 31;  // 2 Gi voxels (8 GiB as float)

// Loads .nrrd/.nhdr, .mhd/.mha, .nii/.nii.gz/.hdr (NIfTI), .npy or .raw (needs RawOptions), or a directory holding a
// DICOM CT series (fwvr/dicom.hpp; RawOptions::series picks one). Values converted to float.
// Rejects NaN/Inf voxels, zero or absurd dimensions, truncated or oversized data.
// Dispatch is by extension (case-insensitive): .nrrd/.nhdr, .mhd/.mha, .nii/.nii.gz/.hdr, .npy; .raw or .raw.gz
// (gzip by extension), or any other file when RawOptions gives dims/type. RawOptions set for a
// file with a header, or an unknown extension without them, is Error(Usage). Phantom specs
// ("phantom:...") are not handled here.
// Formats in detail:
//  - NRRD: NRRD0001..0005, dimension 3 only; types uint8..int64/uint64, float, double with all
//    NRRD synonyms; encodings raw, gzip/gz, ascii/text/txt; endian little/big (required for
//    multi-byte binary types); spacing from "space directions" (vector norms) or "spacings"
//    (NaN = unknown = 1); the transform from "space directions" (unit columns; orthogonal
//    only) and "space origin" (absent: the volume's centre at the world origin), converted
//    to LPS from "space" RAS / LAS (LPS and scanner-xyz / 3D-right-handed taken as they are);
//    "data file"/"datafile" relative to the header's directory (one file);
//    "line skip" (before decompression) and "byte skip" (after it; -1 = data ends a raw file).
//  - MetaImage: NDims 3, MET_UCHAR/CHAR/USHORT/SHORT/UINT/INT/LONG_LONG/ULONG_LONG/FLOAT/DOUBLE,
//    ElementNumberOfChannels 1, CompressedData (zlib or gzip stream), BinaryData False (ASCII),
//    BinaryDataByteOrderMSB/ElementByteOrderMSB, ElementSpacing (else ElementSize), HeaderSize,
//    the transform from TransformMatrix (9 numbers: the x, y, z axis directions in turn, as ITK
//    writes them) and Offset/Origin, converted to LPS from AnatomicalOrientation (the code
//    names where each axis points *from*, ITK-style: RAI = LPS; absent: LPS),
//    ElementDataFile LOCAL or one file relative to the header.
//  - .npy: versions 1.0/2.0/3.0, 3-D, dtypes [<>|=]{u1,i1,u2,i2,u4,i4,u8,i8,f4,f8}; shape
//    (nz, ny, nx) -> dims (nx, ny, nz); fortran_order True is transposed to x-fastest.
//  - NIfTI (.nii, .nii.gz, .hdr + .img[.gz]): NIfTI-1 and NIfTI-2 (and Analyze 7.5) through the
//    NIfTI C library (libnifti2); dims 4..7 must be 1; datatypes uint8..int64/uint64, float32,
//    float64; scl_slope/scl_inter applied (slope 0: none). The transform is the sform or the
//    qform by ITK's rule (docs/geometry.md "NIfTI"), converted from RAS to LPS; with neither
//    code set, none (centred). Without the library (nifti_supported() false) Error(Data).
//  - raw: header_bytes are skipped after decompression for .raw.gz.
// Every byte count must match the header exactly (truncated and oversized data are errors).
FWVR_API Volume load_volume_file(const std::string& path, const RawOptions& raw = {});

// The header of a volume file without its voxels (dims, spacing, stored_type, source; voxels
// empty), for planning memory before a load. Checks everything load_volume_file checks
// before reading data: the file (and a detached data file) is a regular file whose size
// matches what the header promises. Same dispatch and errors as load_volume_file.
FWVR_API Volume read_volume_header(const std::string& path, const RawOptions& raw = {});

// The z-planes [z_begin, z_end) of a volume file (a spectrum split's slab,
// SpectrumPartition::slab_input): dims, spacing and geometry are the whole volume's, `voxels`
// holds those planes only, and no more of the file is held at once than they take (plus a
// compressed file's bytes): raw data is read from its place, gzip/zlib data inflated in
// pieces (all of it, so its size and integrity are checked as load_volume_file checks them).
// A DICOM series directory has every file's header scanned and only the planes' slices
// decoded. ASCII NRRD, line-skipped data and Fortran-order .npy are read whole and the planes
// copied out. Same dispatch and errors as load_volume_file; Error(Usage) for planes
// outside 0..dims[2].
FWVR_API Volume read_volume_planes(const std::string& path, const RawOptions& raw, std::size_t z_begin,
                                   std::size_t z_end);

// Individual parsers, exposed for tests and fuzzing. `path` is used for messages and to
// resolve detached data files relative to the header's directory.
FWVR_API Volume read_nrrd(const std::string& path);
FWVR_API Volume read_metaimage(const std::string& path);
FWVR_API Volume read_npy_volume(const std::string& path);
FWVR_API Volume read_raw(const std::string& path, const RawOptions& raw);
FWVR_API Volume read_nrrd_header(const std::string& path);
FWVR_API Volume read_metaimage_header(const std::string& path);
FWVR_API Volume read_npy_header(const std::string& path);
FWVR_API Volume read_raw_header(const std::string& path, const RawOptions& raw);
FWVR_API Volume read_nifti(const std::string& path);
FWVR_API Volume read_nifti_header(const std::string& path);
// Whether this build reads NIfTI (built with libnifti2-dev).
FWVR_API bool nifti_supported();

// Header-only parsing from memory (no data read): used by the fuzz tests. Throws Error(Data).
struct FWVR_API HeaderInfo {
  std::array<std::size_t, 3> dims{0, 0, 0};
  std::array<double, 3> spacing{1, 1, 1};
  std::string type;
  bool big_endian = false;
  std::string encoding;         // raw | gzip | zlib
  std::string data_file;        // empty: attached
  std::size_t data_offset = 0;  // byte offset of attached data after the header
  // The index-to-world transform (Volume::origin/direction), LPS, when the header gives one.
  bool has_transform = false;
  std::array<double, 3> origin{0, 0, 0};
  Mat3 direction = kIdentity3;
};
FWVR_API HeaderInfo parse_nrrd_header(const std::string& text);
FWVR_API HeaderInfo parse_metaimage_header(const std::string& text);
FWVR_API HeaderInfo parse_npy_header(const std::string& bytes);

// Image output. Writes to a temporary file and renames, so a failure leaves no partial file.
FWVR_API void write_npy(const std::string& path, const Image& image);  // float32, shape (H, W)
FWVR_API void write_npy(const std::string& path,
                        const ImageRef& image);                        // the same without a copy on little-endian hosts
FWVR_API void write_pfm(const std::string& path, const Image& image);  // grey PFM (bottom row first, per the format)
// PNG windowed for display: [lo, hi] → [0, 255]; lo == hi means min/max of the image.
FWVR_API void write_png(const std::string& path, const Image& image, double lo = 0.0, double hi = 0.0);
FWVR_API void write_image(const std::string& path, const Image& image);  // by extension: .npy .pfm .png
FWVR_API Image read_npy_image(const std::string& path);                  // float32/float64 2-D .npy (tests)

// Writing a volume (tests, demos): NRRD with raw or gzip encoding, float32 little-endian.
FWVR_API void write_nrrd(const std::string& path, const Volume& volume, bool gzip = false);
// A views file: one 'theta phi' pair in degrees per line, '#' starts a comment, blank lines
// skipped. Bounded like every line-oriented input (at most `max_views` lines of 4096 bytes,
// a regular file), θ within [0, 180] and φ within ±1e6; Error(Data) naming "file:line".
struct FWVR_API ViewAngles {
  double theta_deg = 0, phi_deg = 0;
};
FWVR_API std::vector<ViewAngles> read_views_file(const std::string& path, std::size_t max_views = 100000);
// `text` to `path` atomically (a temporary file renamed over it): never a partial file.
FWVR_API void write_text_file(const std::string& path, const std::string& text);
// Error(Usage) naming `path` when it exists and is not a regular file (a directory, a device,
// a FIFO, a socket, or a symlink to one): no output replaces those. Every writer checks this;
// commands call it before their work too, so a refused output costs no rendering. A symlink
// to a regular file passes: writing replaces the link itself with the new file.
FWVR_API void check_output_file(const std::string& path);

}  // namespace fwvr
