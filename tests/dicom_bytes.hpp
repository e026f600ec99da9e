#pragma once
// Small DICOM CT slices written byte by byte (explicit VR little endian, Part 10 with the
// 128-byte preamble), for the DICOM fuzz and abuse tests: each element's header offset is
// kept, so a test can forge one field (a length, BitsAllocated) of an otherwise valid file.
// tests/make_dicom_series.py writes the larger series made from the CThead with pydicom.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace dicomtest {

constexpr std::uint32_t tag(std::uint16_t g, std::uint16_t e) { return (std::uint32_t(g) << 16) | e; }

inline std::string le16(std::uint16_t v) { return std::string{char(v & 0xff), char(v >> 8)}; }
inline std::string le32(std::uint32_t v) {
  return std::string{char(v & 0xff), char((v >> 8) & 0xff), char((v >> 16) & 0xff), char(v >> 24)};
}

struct Element {
  std::uint32_t tag;
  std::string vr;
  std::string value;
};

struct File {
  std::string bytes;
  std::map<std::uint32_t, std::size_t> header_at;  // tag -> offset of its element header
  std::size_t length_at(std::uint32_t t) const {   // offset of the element's length field
    return header_at.at(t) + (long_length(t) ? 8 : 6);
  }
  bool long_length(std::uint32_t t) const {
    const std::string vr = bytes.substr(header_at.at(t) + 4, 2);
    return vr == "OB" || vr == "OW" || vr == "SQ" || vr == "UN" || vr == "UT" || vr == "OF";
  }
  // The element's length field set to v (cut to 16 bits for a short-length VR).
  void set_length(std::uint32_t t, std::uint32_t v) {
    if (long_length(t))
      set32(length_at(t), v);
    else
      set16(length_at(t), std::uint16_t(v));
  }
  void set32(std::size_t at, std::uint32_t v) { std::memcpy(bytes.data() + at, le32(v).data(), 4); }
  void set16(std::size_t at, std::uint16_t v) { std::memcpy(bytes.data() + at, le16(v).data(), 2); }
  void write(const std::string& path) const { std::ofstream(path, std::ios::binary) << bytes; }
};

inline void append(File& f, const Element& e) {
  std::string v = e.value;
  if (v.size() % 2) v += (e.vr == "UI" || e.vr == "OB") ? '\0' : ' ';
  f.header_at[e.tag] = f.bytes.size();
  f.bytes += le16(std::uint16_t(e.tag >> 16)) + le16(std::uint16_t(e.tag & 0xffff)) + e.vr;
  const bool long_vr = e.vr == "OB" || e.vr == "OW" || e.vr == "SQ" || e.vr == "UN" || e.vr == "UT" || e.vr == "OF";
  f.bytes += long_vr ? std::string(2, '\0') + le32(std::uint32_t(v.size())) : le16(std::uint16_t(v.size()));
  f.bytes += v;
}

struct Slice {
  std::uint16_t rows = 8, columns = 8;
  std::uint16_t bits_allocated = 16, bits_stored = 16, high_bit = 15, pixel_representation = 0;
  double z = 0;
  std::string series_uid = "1.2.826.0.1.3680043.10.1137.1";
  std::string modality = "CT";
  std::vector<Element> extra;  // more elements (private ones, sequences), sorted in by tag
  std::uint16_t seed = 0;      // the pixels: (x + 3 y + seed) * 7
};

// One CT slice: pixels rows x columns of 16-bit values, at IPP (0, 0, z), IOP (1,0,0,0,1,0).
inline File ct_slice(const Slice& s) {
  File f;
  f.bytes.assign(128, '\0');
  f.bytes += "DICM";
  const std::string ts = "1.2.840.10008.1.2.1", sop = "1.2.840.10008.5.1.4.1.1.2",
                    inst = "1.2.826.0.1.3680043.10.1137.2." + std::to_string(int(s.z * 10 + 1000));
  File meta;
  append(meta, {tag(0x0002, 0x0001), "OB", std::string("\0\1", 2)});
  append(meta, {tag(0x0002, 0x0002), "UI", sop});
  append(meta, {tag(0x0002, 0x0003), "UI", inst});
  append(meta, {tag(0x0002, 0x0010), "UI", ts});
  append(meta, {tag(0x0002, 0x0012), "UI", "1.2.826.0.1.3680043.10.1137"});
  append(f, {tag(0x0002, 0x0000), "UL", le32(std::uint32_t(meta.bytes.size()))});
  for (const auto& [t, at] : meta.header_at) f.header_at[t] = at + f.bytes.size();
  f.bytes += meta.bytes;
  std::string pixels;
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.columns; ++x) pixels += le16(std::uint16_t((x + 3 * y + s.seed) * 7));
  char z[32];
  std::snprintf(z, sizeof z, "0\\0\\%g", s.z);
  std::vector<Element> els = {
      {tag(0x0008, 0x0016), "UI", sop},
      {tag(0x0008, 0x0018), "UI", inst},
      {tag(0x0008, 0x0060), "CS", s.modality},
      {tag(0x0020, 0x000D), "UI", "1.2.826.0.1.3680043.10.1137.3"},
      {tag(0x0020, 0x000E), "UI", s.series_uid},
      {tag(0x0020, 0x0013), "IS", std::to_string(int(s.z) + 1)},
      {tag(0x0020, 0x0032), "DS", z},
      {tag(0x0020, 0x0037), "DS", "1\\0\\0\\0\\1\\0"},
      {tag(0x0028, 0x0002), "US", le16(1)},
      {tag(0x0028, 0x0004), "CS", "MONOCHROME2"},
      {tag(0x0028, 0x0010), "US", le16(s.rows)},
      {tag(0x0028, 0x0011), "US", le16(s.columns)},
      {tag(0x0028, 0x0030), "DS", "0.5\\0.75"},
      {tag(0x0028, 0x0100), "US", le16(s.bits_allocated)},
      {tag(0x0028, 0x0101), "US", le16(s.bits_stored)},
      {tag(0x0028, 0x0102), "US", le16(s.high_bit)},
      {tag(0x0028, 0x0103), "US", le16(s.pixel_representation)},
      {tag(0x0028, 0x1052), "DS", "0"},
      {tag(0x0028, 0x1053), "DS", "1"},
      {tag(0x7FE0, 0x0010), "OW", pixels},
  };
  els.insert(els.end(), s.extra.begin(), s.extra.end());
  std::stable_sort(els.begin(), els.end(), [](const Element& a, const Element& b) { return a.tag < b.tag; });
  for (const Element& e : els) append(f, e);
  return f;
}

// A series of `n` slices 1 mm apart in `dir` (slice000.dcm, ...): slice k made from the
// default slice changed by `edit`, its bytes then changed by `patch`; returns the files.
using SliceEdit = std::function<void(int, Slice&)>;
using FilePatch = std::function<void(int, File&)>;
inline std::vector<File> write_series(const std::string& dir, int n, const SliceEdit& edit = {},
                                      const FilePatch& patch = {}) {
  std::vector<File> files;
  for (int k = 0; k < n; ++k) {
    Slice s;
    s.z = k;
    s.seed = std::uint16_t(k);
    if (edit) edit(k, s);
    File f = ct_slice(s);
    if (patch) patch(k, f);
    char name[32];
    std::snprintf(name, sizeof name, "/slice%03d.dcm", k);
    f.write(dir + name);
    files.push_back(std::move(f));
  }
  return files;
}

}  // namespace dicomtest
