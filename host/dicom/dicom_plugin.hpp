#pragma once
// The interface between libfwvr and its DICOM plugin (libfwvr_dicom.so, host/dicom/
// gdcm_series.cpp): libfwvr dlopen()s the plugin the first time a DICOM series is read and
// calls fwvr_dicom_plugin() for this table. Both sides come from one build (the plugin is
// never mixed with another libfwvr), so the functions take and return C++ types and throw
// fwvr::Error; the version guards against a stale plugin file beside a newer library.
#include <cstddef>
#include <string>
#include <vector>

#include "fwvr/dicom.hpp"
#include "fwvr/volume.hpp"

#define FWVR_DICOM_PLUGIN_EXPORT __attribute__((visibility("default")))

namespace fwvr::detail {

inline constexpr int kDicomPluginVersion = 1;

struct DicomPlugin {
  int version;
  std::vector<DicomSeriesInfo> (*list_series)(const std::vector<std::string>& paths);
  Volume (*read_series)(const std::vector<std::string>& paths, const std::string& series_uid, bool header_only);
  Volume (*read_planes)(const std::vector<std::string>& paths, const std::string& series_uid, std::size_t z_begin,
                        std::size_t z_end);
};

// The plugin's file name, and the symbol libfwvr looks up in it.
inline constexpr const char* kDicomPluginFile = "libfwvr_dicom.so";
inline constexpr const char* kDicomPluginSymbol = "fwvr_dicom_plugin";

}  // namespace fwvr::detail
