// NIfTI input: files written by nibabel (tests/make_nifti_cases.py, Debian's python3-nibabel),
// an implementation independent of the NIfTI C library fwvr reads with, each beside the same
// volume as NRRD in LPS with the transform that must win (by ITK's rule, named per case).
#include <catch2/catch.hpp>

#include <sys/stat.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "nifti_bytes.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

struct Case {
  std::string name, file, winner;
};

// The generated cases (once per process), or empty with `missing` naming what is not there.
const std::vector<Case>& cases(std::string& dir_out, std::string& missing) {
  static iotest::TempDir dir;
  static std::vector<Case> list;
  static std::string why;
  static bool tried = false;
  if (!tried) {
    tried = true;
    if (!nifti_supported())
      why = "this build has no NIfTI input (install libnifti2-dev and reconfigure)";
    else if (std::system("/usr/bin/python3 -c 'import nibabel' > /dev/null 2>&1") != 0)
      why = "/usr/bin/python3 with nibabel is not installed (apt-get install python3-nibabel)";
    else {
      const std::string cmd = std::string("/usr/bin/python3 ") + FWVR_SOURCE_DIR + "/tests/make_nifti_cases.py '" +
                              dir.path().string() + "'";
      if (std::system(cmd.c_str()) != 0) FAIL("tests/make_nifti_cases.py failed");  // prerequisites there: a defect
      std::ifstream f(dir.file("cases.txt"));
      Case c;
      while (f >> c.name >> c.file >> c.winner) list.push_back(c);
      REQUIRE(list.size() >= 10);
    }
  }
  dir_out = dir.path().string();
  missing = why;
  return list;
}

Image render_cli(const std::string& volume, const std::string& out, double theta, double phi) {
  const auto r = clitest::run_cli({"render", volume, "--theta", std::to_string(theta), "--phi", std::to_string(phi),
                                   "--kernel", "es4", "--pad", "0.3", "-o", out});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  return read_npy_image(out);
}

}  // namespace

TEST_CASE("NIfTI: voxels, spacing and the winning transform in LPS equal nibabel's", "[io][nifti]") {
  std::string dir, missing;
  const auto& list = cases(dir, missing);
  if (!missing.empty()) FWVR_SKIP(missing);
  int read = 0;
  for (const Case& c : list) {
    if (c.winner == "error") continue;
    INFO(c.name << " (" << c.file << ", " << c.winner << " wins)");
    const Volume n = load_volume_file(dir + "/" + c.file);
    const Volume r = load_volume_file(dir + "/" + c.name + "_lps.nrrd");
    REQUIRE(n.dims == r.dims);
    REQUIRE(n.has_transform);
    for (int a = 0; a < 3; ++a) CHECK(n.spacing[a] == Approx(r.spacing[a]).epsilon(1e-6));
    // The direction and origin: nibabel's float64 reading of the same float32 fields.
    for (int e = 0; e < 9; ++e) CHECK(std::abs(n.direction[e] - r.direction[e]) <= 1e-6);
    for (int a = 0; a < 3; ++a) CHECK(std::abs(n.origin[a] - r.origin[a]) <= 1e-5 * (1 + std::abs(r.origin[a])));
    // Voxels: the stored values with scl_slope/scl_inter applied, exactly (small integers,
    // and the same float32/float64 values rounded to float).
    REQUIRE(n.voxels.size() == r.voxels.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < n.voxels.size(); ++i)
      if (std::abs(n.voxels[i] - r.voxels[i]) > 1e-6f * std::abs(r.voxels[i])) ++differ;
    CHECK(differ == 0);
    ++read;
  }
  CHECK(read == 8);
}

TEST_CASE("NIfTI: qform and sform cases render with the CLI as their LPS NRRD does", "[io][nifti][cli]") {
  std::string dir, missing;
  const auto& list = cases(dir, missing);
  if (!missing.empty()) FWVR_SKIP(missing);
  iotest::TempDir out;
  for (const Case& c : list) {
    if (c.winner == "error" || c.name == "singleton4d") continue;
    INFO(c.name << " (" << c.file << ", " << c.winner << " wins)");
    // One oblique view per case (the transform enters every view alike).
    const Image a = render_cli(dir + "/" + c.file, out.file(c.name + "_n.npy"), 63, 141);
    const Image b = render_cli(dir + "/" + c.name + "_lps.nrrd", out.file(c.name + "_r.npy"), 63, 141);
    REQUIRE(a.width == b.width);
    REQUIRE(a.height == b.height);
    // Same voxels, transforms equal to float rounding of the header fields: ≤ 1e-6.
    CHECK(rel_l2(a, b) <= 1e-6);
  }
}

TEST_CASE("NIfTI: the two forms really differ where the winner matters", "[io][nifti]") {
  std::string dir, missing;
  const auto& list = cases(dir, missing);
  if (!missing.empty()) FWVR_SKIP(missing);
  // both_scanner (sform code 1) and both_aligned (sform code 2 with a qform) hold the same two
  // transforms A (qform) and B (sform): one takes B, the other A, so each read's transform
  // tells which form won.
  const Volume scanner = load_volume_file(dir + "/both_scanner.nii.gz");
  const Volume aligned = load_volume_file(dir + "/both_aligned.nii");
  double diff = 0;
  for (int e = 0; e < 9; ++e) diff = std::max(diff, std::abs(scanner.direction[e] - aligned.direction[e]));
  CHECK(diff > 0.1);
  // The sform-only case's B equals both_scanner's.
  const Volume sform = load_volume_file(dir + "/sform_gz.nii.gz");
  for (int e = 0; e < 9; ++e) CHECK(std::abs(scanner.direction[e] - sform.direction[e]) <= 1e-6);
  // RAS-aligned data: LPS direction diag(-1, -1, 1), origin's x and y negated.
  const Volume ras = load_volume_file(dir + "/ras.nii");
  const Mat3 flip{-1, 0, 0, 0, -1, 0, 0, 0, 1};
  for (int e = 0; e < 9; ++e) CHECK(std::abs(ras.direction[e] - flip[e]) <= 1e-7);
  CHECK(ras.origin[0] == Approx(3.0));
  CHECK(ras.origin[1] == Approx(-5.0));
  CHECK(ras.origin[2] == Approx(8.0));
  CHECK(ras.spacing[0] == Approx(0.8));
  CHECK(ras.spacing[2] == Approx(1.7));
}

TEST_CASE("NIfTI: bad files are one clear line and exit 3", "[io][nifti][cli][abuse]") {
  std::string dir, missing;
  cases(dir, missing);
  if (!nifti_supported()) FWVR_SKIP("this build has no NIfTI input (install libnifti2-dev and reconfigure)");
  iotest::TempDir tmp;
  std::vector<std::int16_t> values(4 * 3 * 2);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = std::int16_t(i);
  const std::string good = niftitest::nifti1_int16(4, 3, 2, values);
  iotest::write_bytes(tmp.file("good.nii"), good);
  REQUIRE_NOTHROW(load_volume_file(tmp.file("good.nii")));
  iotest::write_bytes(tmp.file("short_data.nii"), good.substr(0, good.size() - 5));
  iotest::write_bytes(tmp.file("long_data.nii"), good + "xyz");
  iotest::write_bytes(tmp.file("short_header.nii"), good.substr(0, 200));
  iotest::write_bytes(tmp.file("empty.nii"), "");
  std::string magic = good;
  magic[345] = 'X';
  iotest::write_bytes(tmp.file("magic.nii"), magic);
  std::string dtype = good;
  dtype[70] = 32;  // DT_COMPLEX64
  dtype[72] = 64;
  iotest::write_bytes(tmp.file("complex.nii"), dtype);
  // gzip streams cut in the data and in the header (noise voxels: the stream is about as long
  // as the data, so half of it holds the header and part of the data).
  {
    std::vector<std::int16_t> noise(40 * 40 * 10);
    std::uint32_t x = 12345;
    for (auto& n : noise) n = std::int16_t((x = x * 1664525u + 1013904223u) >> 16);
    iotest::write_bytes(tmp.file("big.nii"), niftitest::nifti1_int16(40, 40, 10, noise));
    const std::string cmd = "gzip -c '" + tmp.file("big.nii") + "' > '" + tmp.file("full.nii.gz") + "'";
    REQUIRE(std::system(cmd.c_str()) == 0);
    REQUIRE_NOTHROW(load_volume_file(tmp.file("full.nii.gz")));
    const std::string gz = iotest::read_bytes(tmp.file("full.nii.gz"));
    REQUIRE(gz.size() > 20000);
    iotest::write_bytes(tmp.file("cut.nii.gz"), gz.substr(0, gz.size() / 2));
    iotest::write_bytes(tmp.file("cut_header.nii.gz"), gz.substr(0, 30));
  }
  REQUIRE(mkfifo(tmp.file("fifo.nii").c_str(), 0600) == 0);

  struct Bad {
    std::string path, says;
  };
  std::vector<Bad> bad{{tmp.file("short_data.nii"), "truncated NIfTI data"},
                       {tmp.file("long_data.nii"), "bytes after the"},
                       {tmp.file("short_header.nii"), "truncated NIfTI header"},
                       {tmp.file("empty.nii"), "truncated NIfTI header"},
                       {tmp.file("magic.nii"), "its magic is not"},
                       {tmp.file("complex.nii"), "datatype 32"},
                       {tmp.file("cut.nii.gz"), "truncated or unreadable NIfTI data"},
                       {tmp.file("cut_header.nii.gz"), "truncated NIfTI header"},
                       {tmp.file("fifo.nii"), "fifo.nii"},
                       {tmp.file("missing.nii"), "missing.nii"}};
  if (missing.empty()) {
    bad.push_back({dir + "/series4d.nii", "dim[4] is 3"});
    bad.push_back({dir + "/sheared.nii", "sheared"});
  }
  for (const Bad& b : bad) {
    INFO(b.path);
    CHECK_THROWS_AS(load_volume_file(b.path), Error);
    const auto r = clitest::run_cli({"render", b.path, "--theta", "90", "--phi", "0", "-o", tmp.file("x.npy")});
    INFO(r.describe());
    CHECK(r.code == 3);
    CHECK(r.err.find(b.says) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);  // one line: nothing from the library
    CHECK_FALSE(std::filesystem::exists(tmp.file("x.npy")));
  }
}

TEST_CASE("NIfTI: scl_slope and scl_inter scale the stored values", "[io][nifti]") {
  if (!nifti_supported()) FWVR_SKIP("this build has no NIfTI input (install libnifti2-dev and reconfigure)");
  iotest::TempDir tmp;
  std::vector<std::int16_t> values(3 * 2 * 2);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = std::int16_t(int(i) - 5);
  const float offset[3] = {10, -20, 30};
  iotest::write_bytes(tmp.file("s.nii"), niftitest::nifti1_int16(3, 2, 2, values, 0.5f, 2, 3, 2.5f, -7, offset));
  const Volume v = load_volume_file(tmp.file("s.nii"));
  REQUIRE(v.voxels.size() == values.size());
  for (std::size_t i = 0; i < values.size(); ++i) CHECK(v.voxels[i] == float(values[i]) * 2.5f - 7.0f);
  CHECK(v.stored_type == "int16");
  CHECK(v.spacing == std::array<double, 3>{0.5, 2, 3});
  // qform identity rotation in RAS, offset (10, -20, 30): LPS (-10, 20, 30), x and y flipped.
  CHECK(v.origin == std::array<double, 3>{-10, 20, 30});
  CHECK(v.direction == Mat3{-1, 0, 0, 0, -1, 0, 0, 0, 1});
  // slope 0: no scaling (NIfTI-1: scaling only for a non-zero slope).
  iotest::write_bytes(tmp.file("u.nii"), niftitest::nifti1_int16(3, 2, 2, values, 1, 1, 1, 0, 99));
  const Volume u = load_volume_file(tmp.file("u.nii"));
  for (std::size_t i = 0; i < values.size(); ++i) CHECK(u.voxels[i] == float(values[i]));
  // The header read and a slab: the same fields, the planes' voxels.
  const Volume h = read_volume_header(tmp.file("s.nii"));
  CHECK(h.voxels.empty());
  CHECK(h.dims == v.dims);
  CHECK(h.origin == v.origin);
  const Volume top = read_volume_planes(tmp.file("s.nii"), {}, 1, 2);
  REQUIRE(top.voxels.size() == 6);
  for (std::size_t i = 0; i < 6; ++i) CHECK(top.voxels[i] == v.voxels[6 + i]);
}

TEST_CASE("NIfTI: the CThead converted by nibabel renders as its NRRD", "[io][nifti][cli][realdata]") {
  if (!nifti_supported()) FWVR_SKIP("this build has no NIfTI input (install libnifti2-dev and reconfigure)");
  if (!test::have_data()) FWVR_SKIP(test::no_data_reason());
  if (std::system("/usr/bin/python3 -c 'import nibabel' > /dev/null 2>&1") != 0)
    FWVR_SKIP("/usr/bin/python3 with nibabel is not installed (apt-get install python3-nibabel)");
  iotest::TempDir tmp;
  const std::string nhdr = test::data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr");
  const std::string cmd = std::string("/usr/bin/python3 ") + FWVR_SOURCE_DIR + "/tests/make_nifti_cases.py '" +
                          tmp.path().string() + "' '" + nhdr + "'";
  REQUIRE(std::system(cmd.c_str()) == 0);
  // The NIfTI against the generated LPS NRRD and against the data's own header (both LPS).
  const Image n = render_cli(tmp.file("cthead.nii.gz"), tmp.file("n.npy"), 90, 90);  // AP
  const Image r = render_cli(tmp.file("cthead_lps.nrrd"), tmp.file("r.npy"), 90, 90);
  const Image o = render_cli(nhdr, tmp.file("o.npy"), 90, 90);
  CHECK(rel_l2(n, r) <= 1e-6);
  CHECK(rel_l2(n, o) <= 1e-6);
}
