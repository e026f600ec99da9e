#pragma once
// DICOM CT series through GDCM (Debian libgdcm-dev). A series is the set of single-frame CT
// images sharing a SeriesInstanceUID in the given directories / files; it becomes one Volume:
// slices sorted by position along the normal n = row × column direction (IOP), voxels in HU
// (RescaleSlope/Intercept applied), origin = IPP of the first slice, D = (row, column, n),
// spacing = (PixelSpacing column, row, slice gap). Refused with Error(Data), one line each:
// non-uniform slice spacing beyond 1 % (the gap named), missing or duplicate slices, mixed
// sizes or orientations, gantry tilt (positions not along n, or a sheared IOP), non-CT
// modality, multi-frame objects, non-greyscale pixels.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "fwvr/export.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

struct FWVR_API DicomSeriesInfo {
  std::string uid;          // SeriesInstanceUID
  std::string description;  // SeriesDescription (may be empty)
  std::string modality;     // CT, MR, ...
  std::size_t slices = 0;   // files in the series
  std::size_t columns = 0, rows = 0;
  std::vector<std::string> files;
};

// True when the library was built with GDCM (else every DICOM call is Error(Data) saying so).
FWVR_API bool dicom_supported();
// True when `path` is a directory (a DICOM series is read from it).
FWVR_API bool is_dicom_input(const std::string& path);
// The series in `paths` (directories, not recursive, and/or files); files that are not
// DICOM are skipped. Error(Data) when none is found.
FWVR_API std::vector<DicomSeriesInfo> list_dicom_series(const std::vector<std::string>& paths);
// One series as a volume (empty `series_uid`: the only one; several: Error(Usage) listing
// them). `header_only`: dims, spacing, transform and stored type without the pixels.
FWVR_API Volume read_dicom_series(const std::vector<std::string>& paths, const std::string& series_uid = "",
                                  bool header_only = false);
// The same series' slices [z_begin, z_end) of the sorted order only (a spectrum split's slab,
// fwvr::read_volume_planes): every file's header is scanned, as the geometry checks need, but
// only those slices are decoded; dims and geometry are the whole series'.
FWVR_API Volume read_dicom_planes(const std::vector<std::string>& paths, const std::string& series_uid,
                                  std::size_t z_begin, std::size_t z_end);

}  // namespace fwvr
