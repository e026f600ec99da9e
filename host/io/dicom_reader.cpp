// DICOM input: with GDCM, the reader lives in a plugin (libfwvr_dicom.so, host/dicom/) that is
// loaded on the first DICOM read, so that processes reading other formats never load GDCM.
#include "fwvr/dicom.hpp"

#include <filesystem>
#include <string>
#include <vector>

#include "base/messages.hpp"
#include "fwvr/error.hpp"

#ifdef FWVR_HAVE_GDCM
#include <dlfcn.h>

#include <cstdlib>
#include <mutex>

#include "dicom/dicom_plugin.hpp"

using namespace fwvr::base;  // the readers' bounded reads, messages and parsers
#endif

namespace fwvr {

bool is_dicom_input(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec);
}

#ifndef FWVR_HAVE_GDCM

bool dicom_supported() { return false; }
std::vector<DicomSeriesInfo> list_dicom_series(const std::vector<std::string>& paths) {
  base::data_error(paths.empty() ? "" : paths[0], "DICOM input needs GDCM: install libgdcm-dev and rebuild fwvr");
}
Volume read_dicom_series(const std::vector<std::string>& paths, const std::string&, bool) {
  base::data_error(paths.empty() ? "" : paths[0], "DICOM input needs GDCM: install libgdcm-dev and rebuild fwvr");
}
Volume read_dicom_planes(const std::vector<std::string>& paths, const std::string& series, std::size_t, std::size_t) {
  return read_dicom_series(paths, series, false);
}

#else

namespace {

// The plugin's directory candidates, first found wins: FWVR_DICOM_PLUGIN (a file), the
// directory of the object holding this code (libfwvr.so, or an executable linking the
// library statically), and the build tree's (tests, benchmarks).
const detail::DicomPlugin& plugin() {
  static const detail::DicomPlugin* loaded = nullptr;
  static std::string failure;
  static std::once_flag once;
  std::call_once(once, [] {
    std::vector<std::string> candidates;
    if (const char* env = std::getenv("FWVR_DICOM_PLUGIN"); env && *env) candidates.emplace_back(env);
    Dl_info self{};
    if (dladdr(reinterpret_cast<void*>(&dicom_supported), &self) && self.dli_fname)
      candidates.push_back((std::filesystem::path(self.dli_fname).parent_path() / detail::kDicomPluginFile).string());
    candidates.push_back(std::string(FWVR_BUILD_PLUGIN_DIR) + "/" + detail::kDicomPluginFile);
    for (const std::string& c : candidates) {
      std::error_code ec;
      if (!std::filesystem::exists(c, ec)) continue;
      // RTLD_NODELETE: its code (and GDCM's statics) stay until exit, past any late caller.
      void* handle = dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
      if (!handle) {
        failure = dlerror();
        continue;
      }
      using Entry = const detail::DicomPlugin* (*)();
      auto entry = reinterpret_cast<Entry>(dlsym(handle, detail::kDicomPluginSymbol));
      const detail::DicomPlugin* table = entry ? entry() : nullptr;
      if (!table || table->version != detail::kDicomPluginVersion) {
        failure = c + ": not this library's DICOM plugin (version mismatch)";
        continue;
      }
      loaded = table;
      return;
    }
    if (failure.empty()) failure = std::string(detail::kDicomPluginFile) + " not found beside the library";
  });
  if (!loaded) fail(ErrorKind::Data, "DICOM input: cannot load the GDCM plugin: " + failure);
  return *loaded;
}

}  // namespace

bool dicom_supported() { return true; }

std::vector<DicomSeriesInfo> list_dicom_series(const std::vector<std::string>& paths) {
  return plugin().list_series(paths);
}

Volume read_dicom_series(const std::vector<std::string>& paths, const std::string& series_uid, bool header_only) {
  return plugin().read_series(paths, series_uid, header_only);
}

Volume read_dicom_planes(const std::vector<std::string>& paths, const std::string& series_uid, std::size_t z_begin,
                         std::size_t z_end) {
  return plugin().read_planes(paths, series_uid, z_begin, z_end);
}

#endif

}  // namespace fwvr
