// libfwvr_dicom.so: DICOM CT series through GDCM, loaded by libfwvr only when a DICOM input is
// read (host/io/dicom_reader.cpp), so that no other process pays for loading GDCM and building
// its DICOM dictionaries (a quarter of the CLI's start-up). gdcm::Scanner reads the header
// tags of every file once, gdcm::ImageReader decodes each slice's pixels (any transfer syntax
// GDCM decodes). The geometry checks are ours: GDCM sorts nothing and refuses nothing here.
// The entry points (dicom_plugin.hpp) throw fwvr::Error like the rest of the library.
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmScanner.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>

#include "dicom/dicom_plugin.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "io/geometry_util.hpp"
#include "io/io_util.hpp"

namespace fwvr {
namespace {

const gdcm::Tag kSeriesUid(0x0020, 0x000e), kDescription(0x0008, 0x103e), kModality(0x0008, 0x0060),
    kPosition(0x0020, 0x0032), kOrientation(0x0020, 0x0037), kRows(0x0028, 0x0010), kColumns(0x0028, 0x0011),
    kPixelSpacing(0x0028, 0x0030), kFrames(0x0028, 0x0008), kSamples(0x0028, 0x0002), kPhotometric(0x0028, 0x0004);

std::string trimmed(const char* v) {
  if (!v) return {};
  std::string s(v);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

std::vector<double> numbers(const std::string& s) {  // "a\b\c"
  std::vector<double> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, '\\')) {
    try {
      out.push_back(std::stod(item));
    } catch (const std::exception&) {
      return {};
    }
  }
  return out;
}

std::string name(const std::string& path) { return std::filesystem::path(path).filename().string(); }

struct Scan {
  gdcm::Scanner scanner;
  std::vector<std::string> files;
  std::string where;  // for messages
};

void scan(const std::vector<std::string>& paths, Scan& s) {
  if (paths.empty()) fail(ErrorKind::Usage, "DICOM: no input given");
  s.where = paths.size() == 1 ? paths[0] : paths[0] + " (and " + std::to_string(paths.size() - 1) + " more)";
  for (const std::string& p : paths) {
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::string> in_dir;
      for (const auto& e : std::filesystem::directory_iterator(p, ec))
        if (e.is_regular_file(ec)) in_dir.push_back(e.path().string());
      std::sort(in_dir.begin(), in_dir.end());
      s.files.insert(s.files.end(), in_dir.begin(), in_dir.end());
    } else {
      io::regular_file_size(p);  // a regular file, else one clear Error(Data)
      s.files.push_back(p);
    }
  }
  if (s.files.empty()) io::data_error(s.where, "a directory without files (a directory is read as a DICOM series)");
  for (const gdcm::Tag& t : {kSeriesUid, kDescription, kModality, kPosition, kOrientation, kRows, kColumns,
                             kPixelSpacing, kFrames, kSamples, kPhotometric})
    s.scanner.AddTag(t);
  if (!s.scanner.Scan(s.files)) io::data_error(s.where, "GDCM could not scan the files");
}

std::vector<DicomSeriesInfo> group(const Scan& s) {
  std::map<std::string, DicomSeriesInfo> by_uid;
  std::vector<std::string> order;
  for (const std::string& f : s.files) {
    if (!s.scanner.IsKey(f.c_str())) continue;  // not DICOM
    const std::string uid = trimmed(s.scanner.GetValue(f.c_str(), kSeriesUid));
    if (uid.empty()) continue;
    auto [it, fresh] = by_uid.try_emplace(uid);
    DicomSeriesInfo& info = it->second;
    if (fresh) {
      order.push_back(uid);
      info.uid = uid;
      info.description = trimmed(s.scanner.GetValue(f.c_str(), kDescription));
      info.modality = trimmed(s.scanner.GetValue(f.c_str(), kModality));
      info.columns = std::size_t(std::atol(trimmed(s.scanner.GetValue(f.c_str(), kColumns)).c_str()));
      info.rows = std::size_t(std::atol(trimmed(s.scanner.GetValue(f.c_str(), kRows)).c_str()));
    }
    info.files.push_back(f);
  }
  if (order.empty())
    io::data_error(s.where, "no DICOM image with a SeriesInstanceUID found (a directory is read as a DICOM series)");
  std::vector<DicomSeriesInfo> out;
  for (const auto& uid : order) {
    out.push_back(by_uid[uid]);
    out.back().slices = out.back().files.size();
  }
  return out;
}

std::string series_list(const std::vector<DicomSeriesInfo>& all) {
  std::string s;
  for (const auto& i : all)
    s += (s.empty() ? "" : "; ") + i.uid + " (" + std::to_string(i.slices) + " slices" +
         (i.description.empty() ? "" : ", " + i.description) + ")";
  return s;
}

struct Slice {
  std::string file;
  std::array<double, 3> position{};
  double along = 0;  // position · n
};

double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

std::string mm(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v << " mm";
  return o.str();
}

// Every check of the series' geometry; fills the volume's dims, spacing and transform and
// returns the slices in volume order.
std::vector<Slice> series_geometry(const Scan& s, const DicomSeriesInfo& info, Volume& vol) {
  const std::string& where = s.where;
  const std::string series = "series " + info.uid;
  if (info.modality != "CT")
    io::data_error(where, series + ": modality '" + info.modality + "' is not supported (CT only)");
  std::vector<double> iop;
  std::vector<double> spacing;
  std::vector<Slice> slices;
  for (const std::string& f : info.files) {
    auto get = [&](const gdcm::Tag& t) { return trimmed(s.scanner.GetValue(f.c_str(), t)); };
    const std::string frames = get(kFrames);
    if (!frames.empty() && std::atol(frames.c_str()) > 1)
      io::data_error(f, "multi-frame image (" + frames + " frames) is not supported (single-frame CT slices only)");
    const std::string samples = get(kSamples), photometric = get(kPhotometric);
    if ((!samples.empty() && samples != "1") || (photometric != "MONOCHROME2" && photometric != "MONOCHROME1"))
      io::data_error(f, "photometric interpretation '" + photometric + "' is not greyscale");
    const std::size_t cols = std::size_t(std::atol(get(kColumns).c_str())),
                      rows = std::size_t(std::atol(get(kRows).c_str()));
    if (cols != info.columns || rows != info.rows)
      io::data_error(f, series + " mixes image sizes: " + std::to_string(cols) + "x" + std::to_string(rows) + " and " +
                            std::to_string(info.columns) + "x" + std::to_string(info.rows));
    const std::vector<double> o = numbers(get(kOrientation)), p = numbers(get(kPosition)),
                              ps = numbers(get(kPixelSpacing));
    if (o.size() != 6) io::data_error(f, "missing or bad ImageOrientationPatient (0020,0037)");
    if (p.size() != 3) io::data_error(f, "missing or bad ImagePositionPatient (0020,0032)");
    if (ps.size() != 2 || !(ps[0] > 0) || !(ps[1] > 0)) io::data_error(f, "missing or bad PixelSpacing (0028,0030)");
    if (iop.empty()) {
      iop = o;
      spacing = ps;
    }
    for (int i = 0; i < 6; ++i)
      if (std::fabs(o[std::size_t(i)] - iop[std::size_t(i)]) > 1e-4)
        io::data_error(f, series + " mixes image orientations (ImageOrientationPatient differs between slices)");
    if (std::fabs(ps[0] - spacing[0]) > 1e-4 * spacing[0] || std::fabs(ps[1] - spacing[1]) > 1e-4 * spacing[1])
      io::data_error(f, series + " mixes pixel spacings");
    slices.push_back({f, {p[0], p[1], p[2]}, 0});
  }
  if (info.columns < 2 || info.rows < 2 || slices.size() < 2)
    io::data_error(where, series + ": " + std::to_string(slices.size()) + " slices of " + std::to_string(info.columns) +
                              "x" + std::to_string(info.rows) + " (need at least 2x2x2)");
  std::array<std::array<double, 3>, 3> axes{};
  axes[0] = {iop[0], iop[1], iop[2]};
  axes[1] = {iop[3], iop[4], iop[5]};
  axes[2] = {axes[0][1] * axes[1][2] - axes[0][2] * axes[1][1], axes[0][2] * axes[1][0] - axes[0][0] * axes[1][2],
             axes[0][0] * axes[1][1] - axes[0][1] * axes[1][0]};
  std::array<double, 3> len{};
  // A sheared IOP (row and column directions not orthogonal) is one form of gantry tilt.
  const Mat3 d = io::unit_columns(axes, len, where, series + ": ImageOrientationPatient (gantry tilt?)");
  const std::array<double, 3> n{d[2], d[5], d[8]};
  for (Slice& sl : slices) sl.along = dot(sl.position, n);
  std::sort(slices.begin(), slices.end(), [](const Slice& a, const Slice& b) { return a.along < b.along; });
  std::vector<double> gaps;
  for (std::size_t i = 1; i < slices.size(); ++i) gaps.push_back(slices[i].along - slices[i - 1].along);
  std::vector<double> sorted = gaps;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double gap = sorted[sorted.size() / 2];
  if (!(gap > 1e-6)) io::data_error(where, series + ": duplicate slice positions (median gap " + mm(gap) + ")");
  for (std::size_t i = 0; i < gaps.size(); ++i) {
    const Slice &a = slices[i], &b = slices[i + 1];
    const std::string between = " between " + name(a.file) + " and " + name(b.file);
    if (std::fabs(gaps[i] - gap) <= 0.01 * gap) continue;
    if (gaps[i] < 1e-6 * gap) io::data_error(b.file, series + ": duplicate slice position" + between);
    const double ratio = gaps[i] / gap;
    if (ratio > 1.5 && std::fabs(ratio - std::round(ratio)) < 0.01 * std::round(ratio))
      io::data_error(where, series + ": missing slices: gap " + mm(gaps[i]) + between + " is " +
                                std::to_string(int(std::round(ratio))) + " times the slice spacing " + mm(gap));
    io::data_error(where, series + ": non-uniform slice spacing: gap " + mm(gaps[i]) + between + " differs from " +
                              mm(gap) + " by more than 1%");
  }
  // Gantry tilt: consecutive positions step off the normal.
  for (std::size_t i = 1; i < slices.size(); ++i) {
    std::array<double, 3> step{};
    for (int r = 0; r < 3; ++r)
      step[std::size_t(r)] = slices[i].position[std::size_t(r)] - slices[0].position[std::size_t(r)];
    const double off = std::sqrt(std::max(0.0, dot(step, step) - std::pow(dot(step, n), 2)));
    if (off > 1e-3 * std::max(1.0, std::fabs(dot(step, n))))
      io::data_error(where, series + ": gantry tilt: slice positions step " + mm(off) + " off the slice normal at " +
                                name(slices[i].file) + " (tilted series are not supported)");
  }
  vol.dims = {info.columns, info.rows, slices.size()};
  // PixelSpacing is (between rows, between columns) = (along y, along x).
  vol.spacing = {spacing[1], spacing[0], gap};
  vol.has_transform = true;
  vol.direction = d;
  vol.origin = slices[0].position;
  vol.source = where;
  return slices;
}

template <class T>
void rescale(const char* raw, std::size_t n, double slope, double intercept, float* out) {
  for (std::size_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, raw + i * sizeof(T), sizeof(T));
    out[i] = float(double(v) * slope + intercept);
  }
}

// The pixels of slices [z_begin, z_end) (sorted order) into vol.voxels, those planes only.
void read_pixels(const std::vector<Slice>& slices, Volume& vol, std::size_t z_begin, std::size_t z_end) {
  const std::size_t plane = vol.dims[0] * vol.dims[1];
  vol.voxels.assign(plane * (z_end - z_begin), 0.0f);
  std::vector<char> buffer;
  for (std::size_t k = z_begin; k < z_end; ++k) {
    const std::string& f = slices[k].file;
    gdcm::ImageReader reader;
    reader.SetFileName(f.c_str());
    if (!reader.Read()) io::data_error(f, "GDCM cannot read this image (unsupported transfer syntax or corrupt)");
    const gdcm::Image& image = reader.GetImage();
    if (image.GetNumberOfDimensions() == 3 && image.GetDimension(2) > 1)
      io::data_error(f, "multi-frame image is not supported (single-frame CT slices only)");
    const gdcm::PixelFormat pf = image.GetPixelFormat();
    if (pf.GetSamplesPerPixel() != 1) io::data_error(f, "not a greyscale image");
    if (image.GetDimension(0) != vol.dims[0] || image.GetDimension(1) != vol.dims[1])
      io::data_error(f, "pixel data size differs from Rows/Columns");
    buffer.resize(image.GetBufferLength());
    if (!image.GetBuffer(buffer.data())) io::data_error(f, "GDCM could not decode the pixel data");
    float* out = vol.voxels.data() + (k - z_begin) * plane;
    const double slope = image.GetSlope(), icpt = image.GetIntercept();
    const bool sign = pf.GetPixelRepresentation() == 1;
    const std::size_t bits = pf.GetBitsAllocated();
    if (buffer.size() < plane * (bits / 8)) io::data_error(f, "pixel data is shorter than Rows x Columns");
    if (bits == 8) {
      sign ? rescale<std::int8_t>(buffer.data(), plane, slope, icpt, out)
           : rescale<std::uint8_t>(buffer.data(), plane, slope, icpt, out);
    } else if (bits == 16) {
      sign ? rescale<std::int16_t>(buffer.data(), plane, slope, icpt, out)
           : rescale<std::uint16_t>(buffer.data(), plane, slope, icpt, out);
    } else if (bits == 32) {
      sign ? rescale<std::int32_t>(buffer.data(), plane, slope, icpt, out)
           : rescale<std::uint32_t>(buffer.data(), plane, slope, icpt, out);
    } else {
      io::data_error(f, "BitsAllocated " + std::to_string(bits) + " is not supported (8, 16 or 32)");
    }
    if (k == z_begin) vol.stored_type = std::string(sign ? "int" : "uint") + std::to_string(bits);
  }
}

std::vector<DicomSeriesInfo> list_series(const std::vector<std::string>& paths) {
  Scan s;
  scan(paths, s);
  return group(s);
}

// The chosen series' geometry, its slices sorted (the header fields of `vol` filled).
std::vector<Slice> chosen_series(const std::vector<std::string>& paths, const std::string& series_uid, Volume& vol) {
  Scan s;
  scan(paths, s);
  const std::vector<DicomSeriesInfo> all = group(s);
  const DicomSeriesInfo* chosen = nullptr;
  if (series_uid.empty()) {
    if (all.size() > 1)
      fail(ErrorKind::Usage, s.where + ": " + std::to_string(all.size()) +
                                 " DICOM series, choose one with --series UID: " + series_list(all));
    chosen = &all[0];
  } else {
    for (const auto& i : all)
      if (i.uid == series_uid) chosen = &i;
    if (!chosen) fail(ErrorKind::Usage, s.where + ": no series " + series_uid + " (found: " + series_list(all) + ")");
  }
  std::vector<Slice> slices = series_geometry(s, *chosen, vol);
  vol.stored_type = "dicom";  // the pixels' own type once they are read
  return slices;
}

Volume read_series(const std::vector<std::string>& paths, const std::string& series_uid, bool header_only) {
  Volume vol;
  const std::vector<Slice> slices = chosen_series(paths, series_uid, vol);
  if (!header_only) read_pixels(slices, vol, 0, slices.size());
  return vol;
}

Volume read_planes(const std::vector<std::string>& paths, const std::string& series_uid, std::size_t z_begin,
                   std::size_t z_end) {
  Volume vol;
  const std::vector<Slice> slices = chosen_series(paths, series_uid, vol);  // every file's header
  io::check_plane_range(vol.source, z_begin, z_end, slices.size());
  read_pixels(slices, vol, z_begin, z_end);  // only these slices' files are decoded
  return vol;
}

}  // namespace
}  // namespace fwvr

extern "C" FWVR_DICOM_PLUGIN_EXPORT const fwvr::detail::DicomPlugin* fwvr_dicom_plugin() {
  static const fwvr::detail::DicomPlugin plugin{fwvr::detail::kDicomPluginVersion, &fwvr::list_series,
                                                &fwvr::read_series, &fwvr::read_planes};
  return &plugin;
}
