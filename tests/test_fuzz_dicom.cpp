// The DICOM reader (libfwvr_dicom.so over GDCM) under hostile files: forged fields of an
// otherwise valid CT slice, each refused as Error(Data) naming the file and the field, and
// mutation fuzzing of whole series, where every read must return a volume or throw
// fwvr::Error (GDCM aborting, or allocating what a length claims, kills the test binary).
// The slices are written byte by byte (dicom_bytes.hpp), so their pixels are known exactly.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "dicom_bytes.hpp"
#include "fwvr/dicom.hpp"
#include "fwvr/error.hpp"
#include "test_io_helpers.hpp"

namespace fs = std::filesystem;
using dicomtest::File;
using dicomtest::Slice;
using dicomtest::tag;

namespace {

constexpr std::uint32_t kPrivate = tag(0x0009, 0x1001);

int fuzz_scale() {
  const char* env = std::getenv("FWVR_FUZZ_SCALE");
  const int n = env ? std::atoi(env) : 1;
  return n >= 1 ? n : 1;
}

// The outcome of reading `dir` as a series: "" for a volume, else the Error's message; an
// Error of another kind than Data, or any other exception, fails the test.
std::string read_outcome(const std::string& dir, bool header_only) {
  try {
    const fwvr::Volume v = fwvr::read_dicom_series({dir}, "", header_only);
    if (!header_only) CHECK(v.voxels.size() == v.count());
    return "";
  } catch (const fwvr::Error& e) {
    CHECK(e.kind() == fwvr::ErrorKind::Data);
    return e.what();
  }
}

struct Forgery {
  std::string name;
  dicomtest::SliceEdit edit;
  dicomtest::FilePatch patch;
  std::vector<std::string> says;
};

dicomtest::Element private_element(const std::string& vr, std::size_t bytes) {
  return {kPrivate, vr, std::string(bytes, 'x')};
}

// A sequence nested `depth` levels deep (undefined lengths throughout), in private tags.
std::string nested(int depth) {
  if (depth == 0) return "";
  const std::string inner = dicomtest::le16(0x0009) + dicomtest::le16(0x1001) + "SQ" + std::string(2, '\0') +
                            dicomtest::le32(0xFFFFFFFF) + nested(depth - 1) + dicomtest::le16(0xFFFE) +
                            dicomtest::le16(0xE0DD) + dicomtest::le32(0);
  return dicomtest::le16(0xFFFE) + dicomtest::le16(0xE000) + dicomtest::le32(0xFFFFFFFF) + inner +
         dicomtest::le16(0xFFFE) + dicomtest::le16(0xE00D) + dicomtest::le32(0);
}

std::vector<Forgery> forgeries() {
  auto us = [](std::uint32_t t, std::uint16_t v) {
    return [=](int k, File& f) {
      if (k == 1) f.set16(f.header_at.at(t) + 8, v);
    };
  };
  auto bits = [](std::uint16_t allocated, std::uint16_t stored, std::uint16_t high) {
    return [=](int k, Slice& s) {
      if (k != 1) return;
      s.bits_allocated = allocated;
      s.bits_stored = stored;
      s.high_bit = high;
    };
  };
  auto cut = [](std::size_t bytes) {
    return [=](int k, File& f) {
      if (k == 1) f.bytes.resize(bytes);
    };
  };
  auto length = [](std::uint32_t t, std::uint32_t v) {
    return [=](int k, File& f) {
      if (k == 1) f.set_length(t, v);
    };
  };
  auto with = [](dicomtest::Element e) {
    return [=](int k, Slice& s) {
      if (k == 1) s.extra.push_back(e);
    };
  };
  const std::uint32_t kBitsAllocated = tag(0x0028, 0x0100), kRows = tag(0x0028, 0x0010), kColumns = tag(0x0028, 0x0011),
                      kPixels = tag(0x7FE0, 0x0010);
  return {
      {"BitsAllocated 12 over 16-bit data", bits(12, 12, 11), {}, {"BitsAllocated (0028,0100) 12"}},
      {"BitsAllocated 32 over 16-bit data", bits(32, 16, 15), {}, {"PixelData (7FE0,0010) holds 128 bytes", "256"}},
      {"BitsAllocated 64 over 16-bit data", bits(64, 16, 15), {}, {"BitsAllocated (0028,0100) 64"}},
      {"BitsAllocated 8 over 16-bit data", bits(8, 8, 7), {}, {"PixelData", "more than the 64"}},
      {"BitsAllocated 1", {}, us(kBitsAllocated, 1), {"BitsAllocated (0028,0100) 1"}},
      {"BitsStored above BitsAllocated", bits(16, 20, 19), {}, {"BitsStored (0028,0101) 20"}},
      {"HighBit outside the sample", bits(16, 16, 16), {}, {"HighBit (0028,0102) 16"}},
      {"PixelRepresentation 7", {}, us(tag(0x0028, 0x0103), 7), {"PixelRepresentation (0028,0103) 7"}},
      {"Rows 0", {}, us(kRows, 0), {"Rows (0028,0010)"}},
      {"Columns 65535", {}, us(kColumns, 65535), {"PixelData", "65535 columns"}},
      {"Rows of 4 bytes", {}, length(kRows, 4), {"(0028,0010)"}},
      {"slice cut to 300 bytes", {}, cut(300), {"truncated"}},
      {"slice cut inside its pixel data (60 %)",
       {},
       [=](int k, File& f) {
         if (k == 1) f.bytes.resize(f.header_at.at(kPixels) + 12 + 128 * 6 / 10);
       },
       {"(7FE0,0010)", "claims 128 bytes, but only 76 remain"}},
      {"slice cut inside an element header",
       {},
       [=](int k, File& f) {
         if (k == 1) f.bytes.resize(f.header_at.at(kRows) + 5);
       },
       {"runs past the end of the file"}},
      {"private element claiming 0xFFFFFFF0 bytes",
       with(private_element("OB", 4)),
       length(kPrivate, 0xFFFFFFF0u),
       {"(0009,1001)", "claims 4294967280 bytes"}},
      {"private OB of undefined length",
       with(private_element("OB", 4)),
       length(kPrivate, 0xFFFFFFFFu),
       {"(0009,1001)", "undefined length"}},
      {"private UN of undefined length holding no items",
       with(private_element("UN", 16)),
       length(kPrivate, 0xFFFFFFFFu),
       {"(0009,1001)", "where an item belongs"}},
      {"Modality claiming 65535 bytes", {}, length(tag(0x0008, 0x0060), 0xFFFF), {"(0008,0060)", "claims 65535"}},
      {"pixel data of undefined length",
       {},
       length(kPixels, 0xFFFFFFFFu),
       {"encapsulated pixel data", "where a fragment belongs"}},
      {"sequences nested 40 deep",
       with({kPrivate, "SQ", ""}),
       [](int k, File& f) {
         if (k != 1) return;
         const std::size_t at = f.header_at.at(kPrivate);
         f.bytes.erase(at, 12);
         const std::string seq = dicomtest::le16(0x0009) + dicomtest::le16(0x1001) + "SQ" + std::string(2, '\0') +
                                 dicomtest::le32(0xFFFFFFFF) + nested(40) + dicomtest::le16(0xFFFE) +
                                 dicomtest::le16(0xE0DD) + dicomtest::le32(0);
         f.bytes.insert(at, seq);
       },
       {"nests deeper than 16"}},
      {"VR bytes overwritten",
       {},
       [=](int k, File& f) {
         if (k == 1) f.bytes.replace(f.header_at.at(kRows) + 4, 2, "\x01\x02");
       },
       {"(0028,0010)", "no value representation"}},
      {"deflated transfer syntax",
       {},
       [](int k, File& f) {
         if (k != 1) return;
         // "1.2.840.10008.1.2.1" -> "1.2.840.10008.1.2.1.99" changes the length: rebuild.
         const std::size_t at = f.header_at.at(tag(0x0002, 0x0010));
         f.bytes.replace(at + 8, 20, std::string("1.2.840.10008.1.2.1.99", 22));
         f.set16(at + 6, 22);
       },
       {"deflated"}},
      {"JPEG transfer syntax over uncompressed pixels",
       {},
       [](int k, File& f) {
         if (k != 1) return;
         const std::size_t at = f.header_at.at(tag(0x0002, 0x0010));
         f.bytes.replace(at + 8, 20, std::string("1.2.840.10008.1.2.4.50", 22));
         f.set16(at + 6, 22);
       },
       {"compressed transfer syntax"}},
      {"NumberOfFrames 'abc'", with({tag(0x0028, 0x0008), "IS", "abc"}), {}, {"NumberOfFrames", "abc"}},
  };
}

}  // namespace

TEST_CASE("DICOM slices written byte by byte load with their pixels", "[dicom][fuzz]") {
  if (!fwvr::dicom_supported()) {
    WARN("skipped: built without GDCM");
    return;
  }
  iotest::TempDir dir;
  dicomtest::write_series(dir.path().string(), 3);
  const fwvr::Volume v = fwvr::read_dicom_series({dir.path().string()});
  REQUIRE(v.dims == std::array<std::size_t, 3>{8, 8, 3});
  CHECK(v.spacing == std::array<double, 3>{0.75, 0.5, 1.0});
  for (std::size_t z = 0; z < 3; ++z)
    for (std::size_t y = 0; y < 8; ++y)
      for (std::size_t x = 0; x < 8; ++x) CHECK(v.voxels[x + 8 * (y + 8 * z)] == float((x + 3 * y + z) * 7));
}

TEST_CASE("forged DICOM fields are refused naming the file and the field", "[dicom][abuse]") {
  if (!fwvr::dicom_supported()) {
    WARN("skipped: built without GDCM");
    return;
  }
  for (const Forgery& f : forgeries()) {
    iotest::TempDir dir;
    dicomtest::write_series(dir.path().string(), 3, f.edit, f.patch);
    for (const bool header_only : {false, true}) {
      const std::string what = read_outcome(dir.path().string(), header_only);
      INFO(f.name << (header_only ? " (header only)" : "") << ": " << what);
      CHECK(what.find("slice001.dcm") != std::string::npos);
      for (const std::string& s : f.says) CHECK(what.find(s) != std::string::npos);
      CHECK(what.find('\n') == std::string::npos);
    }
    INFO(f.name << " (list)");
    CHECK_THROWS_AS(fwvr::list_dicom_series({dir.path().string()}), fwvr::Error);
  }
}

TEST_CASE("fuzz the DICOM reader on mutated series", "[dicom][fuzz]") {
  if (!fwvr::dicom_supported()) {
    WARN("skipped: built without GDCM");
    return;
  }
  iotest::TempDir dir;
  const std::string d = dir.path().string();
  const std::vector<File> seeds = dicomtest::write_series(d, 3);
  REQUIRE(read_outcome(d, false).empty());
  std::mt19937 rng(20261225u);
  auto pick = [&](std::size_t n) {
    return n == 0 ? std::size_t(0) : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  const std::uint32_t lengths[] = {0,      1,       2,          3,           7,           0xFF,       0x100,
                                   0xFFFF, 0x10000, 0x7FFFFFFF, 0xFFFFFFF0u, 0xFFFFFFFEu, 0xFFFFFFFFu};
  const std::uint16_t shorts[] = {0, 1, 7, 8, 12, 15, 16, 17, 31, 32, 64, 0x7FFF, 0xFFFF};
  const int iterations = 500 * fuzz_scale();
  const auto t0 = std::chrono::steady_clock::now();
  const double budget_s = 60.0 * fuzz_scale();  // the time box: a slow machine runs fewer
  std::size_t ran = 0, volumes = 0, errors = 0;
  bool boxed = false;  // the time box ended the run (valgrind runs the [fuzz] tests, ~50x slower)
  for (int i = 0; i < iterations; ++i) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > budget_s) {
      boxed = true;
      break;
    }
    const std::size_t k = pick(seeds.size());
    File f = seeds[k];
    for (std::size_t m = 0, n = 1 + pick(3); m < n; ++m) {
      std::vector<std::size_t> heads;
      for (const auto& [t, at] : f.header_at)
        if (at + 12 <= f.bytes.size()) heads.push_back(at);
      switch (pick(7)) {
        case 0:  // a length field replaced
        {
          const auto it = std::next(f.header_at.begin(), std::ptrdiff_t(pick(f.header_at.size())));
          if (it->second + 12 <= f.bytes.size()) f.set_length(it->first, lengths[pick(std::size(lengths))]);
        } break;
        case 1: {  // a US value of the pixel module replaced
          const std::uint32_t t = tag(
              0x0028, std::uint16_t(std::vector<int>{0x0002, 0x0010, 0x0011, 0x0100, 0x0101, 0x0102, 0x0103}[pick(7)]));
          if (f.header_at.at(t) + 10 <= f.bytes.size()) f.set16(f.header_at.at(t) + 8, shorts[pick(std::size(shorts))]);
          break;
        }
        case 2:  // truncation
          f.bytes.resize(pick(f.bytes.size() + 1));
          break;
        case 3:  // bit flips
          for (std::size_t b = 0, nb = 1 + pick(8); b < nb && !f.bytes.empty(); ++b)
            f.bytes[pick(f.bytes.size())] ^= char(1u << pick(8));
          break;
        case 4: {  // random bytes inserted
          std::string ins;
          for (std::size_t b = 0, nb = 1 + pick(12); b < nb; ++b) ins += char(pick(256));
          f.bytes.insert(pick(f.bytes.size() + 1), ins);
          break;
        }
        case 5:  // a range deleted
          if (!f.bytes.empty()) {
            const std::size_t at = pick(f.bytes.size());
            f.bytes.erase(at, 1 + pick(std::min<std::size_t>(24, f.bytes.size() - at)));
          }
          break;
        default:  // a header byte garbled (tags, VRs)
          if (!heads.empty()) f.bytes[heads[pick(heads.size())] + pick(8)] = char(pick(256));
          break;
      }
    }
    char name[32];
    std::snprintf(name, sizeof name, "/slice%03zu.dcm", k);
    f.write(d + name);
    // FWVR_FUZZ_LAST=FILE keeps the mutant being read there: what a crash leaves to reproduce.
    if (const char* keep = std::getenv("FWVR_FUZZ_LAST")) f.write(keep);
    for (const bool header_only : {true, false}) {
      try {
        const fwvr::Volume v = fwvr::read_dicom_series({d}, "", header_only);
        if (!header_only) REQUIRE(v.voxels.size() == v.count());
        ++volumes;
      } catch (const fwvr::Error&) {
        ++errors;
      }  // anything else escapes and fails the test case with its message
    }
    seeds[k].write(d + name);
    ++ran;
  }
  INFO(ran << " mutants, " << volumes << " reads gave a volume, " << errors << " an error");
  CHECK((ran == std::size_t(iterations) || (boxed && ran >= 20)));
  CHECK(errors > 0);   // the mutations reach the error paths
  CHECK(volumes > 0);  // ... and many stay readable
}
