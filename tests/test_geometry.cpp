// Patient geometry (issue 15): index-to-world transforms from the readers, world views folded
// into the index frame, named views, the isocentre, and DICOM CT series (tests write them
// from the CThead with tests/make_dicom_series.py, Debian's python3-pydicom).
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "fwvr/dicom.hpp"
#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

void check_vec(const Vec3& a, const Vec3& b, double tol = 1e-12) {
  for (int i = 0; i < 3; ++i) CHECK(std::fabs(a[std::size_t(i)] - b[std::size_t(i)]) <= tol);
}
Vec3 column(const Mat3& m, int c) { return {m[std::size_t(c)], m[std::size_t(3 + c)], m[std::size_t(6 + c)]}; }

// A 40³ blob phantom (centred identity): the FFT sizes the golden cases use.
const Phantom& blobs() {
  static const Phantom p = gaussians_phantom(40.0, 3);
  return p;
}
const Volume& blob_volume() {
  static const Volume v = sample_phantom(blobs(), {40, 40, 40}, {1, 1, 1});
  return v;
}

SpectrumOptions es4() {
  SpectrumOptions o;
  o.kernel = SpectrumKernel::es4;
  o.pad = 0.2;
  return o;
}

// `v` re-stored with index (a, b, c) = map(i, j, k) and the direction / origin that keep every
// voxel's world position: the same object, another storage.
template <class Map>
Volume restored(const Volume& v, const Map& map, const Mat3& direction) {
  Volume out = v;
  out.voxels.assign(v.count(), 0.0f);
  const std::size_t n = v.dims[0];  // a cube
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i) {
        const auto [a, b, c] = map(i, j, k, n);
        out.at(a, b, c) = v.at(i, j, k);
      }
  out.has_transform = true;
  out.direction = direction;
  // The world position of stored voxel (0, 0, 0): that of the original voxel mapped there.
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i) {
        const auto [a, b, c] = map(i, j, k, n);
        if (a == 0 && b == 0 && c == 0) out.origin = v.world_position(double(i), double(j), double(k));
      }
  return out;
}

struct Run {
  int code = -1;
  std::string err;
};
Run run_cli(const std::vector<std::string>& args) {
  iotest::TempDir capture;
  const pid_t pid = clitest::spawn_cli(args, capture.file("out"), capture.file("err"));
  int status = 0;
  waitpid(pid, &status, 0);
  Run r;
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  std::ifstream f(capture.file("err"));
  r.err.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return r;
}

// The generated series (once per test run), or empty when a prerequisite is missing.
std::string dicom_dir() {
  static iotest::TempDir dir;
  static int state = 0;  // 0 not tried, 1 ok, 2 unavailable
  if (state == 0) {
    state = 2;
    const std::string raw = test::data_file("ct_head_cthead_stanford_256x256x113_uint16le.raw.gz");
    if (dicom_supported() && test::have_data() && std::filesystem::exists("/usr/bin/python3")) {
      const std::string cmd = std::string("/usr/bin/python3 ") + FWVR_SOURCE_DIR + "/tests/make_dicom_series.py '" +
                              raw + "' '" + dir.path().string() + "'";
      if (std::system(cmd.c_str()) == 0) state = 1;
    }
  }
  return state == 1 ? dir.path().string() : std::string();
}

}  // namespace

TEST_CASE("named views are their documented theta, phi and patient directions", "[geometry]") {
  struct Named {
    const char* name;
    double theta, phi;
    Vec3 d, up;  // beam direction; image up = -v (LPS: +x left, +y posterior, +z superior)
  };
  for (const Named& n : {Named{"AP", 90, 90, {0, 1, 0}, {0, 0, 1}}, Named{"PA", 90, 270, {0, -1, 0}, {0, 0, 1}},
                         Named{"LL", 90, 0, {1, 0, 0}, {0, 0, 1}}, Named{"RL", 90, 180, {-1, 0, 0}, {0, 0, 1}},
                         Named{"SI", 180, 270, {0, 0, -1}, {0, -1, 0}}, Named{"IS", 0, 90, {0, 0, 1}, {0, -1, 0}}}) {
    INFO(n.name);
    const auto v = named_view(n.name);
    REQUIRE(v);
    const View ref = View::degrees(n.theta, n.phi);
    CHECK(v->theta == ref.theta);
    CHECK(v->phi == ref.phi);
    check_vec(v->direction(), n.d, 1e-12);
    const Vec3 row = v->v();
    check_vec({-row[0], -row[1], -row[2]}, n.up, 1e-12);
  }
  CHECK_FALSE(named_view("XY"));
}

TEST_CASE("NRRD and MetaImage headers give the transform in LPS", "[geometry][io]") {
  iotest::TempDir dir;
  const std::string payload(8 * 4, '\0');
  iotest::write_bytes(dir.file("ras.nrrd"),
                      "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nendian: little\nencoding: raw\n"
                      "space: right-anterior-superior\nspace directions: (0,-2,0) (1,0,0) (0,0,3)\n"
                      "space origin: (10,20,30)\n\n" +
                          payload);
  const Volume n = load_volume_file(dir.file("ras.nrrd"));
  CHECK(n.has_transform);
  check_vec(n.spacing, {2, 1, 3});
  check_vec(column(n.direction, 0), {0, 1, 0});  // RAS (0,-2,0) is LPS (0,2,0)
  check_vec(column(n.direction, 1), {-1, 0, 0});
  check_vec(column(n.direction, 2), {0, 0, 1});
  check_vec(n.origin, {-10, -20, 30});
  // Sheared axes are refused by name.
  iotest::write_bytes(dir.file("shear.nrrd"),
                      "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nendian: little\nencoding: raw\n"
                      "space directions: (1,0,0) (0.5,1,0) (0,0,1)\n\n" +
                          payload);
  try {
    load_volume_file(dir.file("shear.nrrd"));
    FAIL("sheared directions accepted");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Data);
    CHECK(std::string(e.what()).find("not orthogonal") != std::string::npos);
  }
  iotest::write_bytes(dir.file("m.mha"),
                      "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_FLOAT\n"
                      "TransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 1 2 3\nAnatomicalOrientation = RAI\n"
                      "ElementSpacing = 1 1 1\nElementDataFile = LOCAL\n" +
                          payload);
  const Volume m = load_volume_file(dir.file("m.mha"));
  check_vec(column(m.direction, 0), {0, 1, 0});
  check_vec(column(m.direction, 1), {-1, 0, 0});
  check_vec(m.origin, {1, 2, 3});
  // No transform in the file: the centred identity, as before.
  const Volume& b = blob_volume();
  CHECK_FALSE(b.has_transform);
  check_vec(b.world_centre(), {0, 0, 0});
  if (test::have_data()) {  // the CThead's slices run top-down: z = (0, 0, -2)
    const Volume h = read_volume_header(test::data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr"));
    check_vec(column(h.direction, 2), {0, 0, -1});
    check_vec(h.origin, {-127.5, -127.5, 112});
    check_vec(h.world_centre(), {0, 0, 0});
  }
}

TEST_CASE("a volume stored flipped or permuted with matching directions renders the same image", "[geometry][fvr]") {
  const Volume& base = blob_volume();
  // Rotation: stored x = old z, stored y = old y reversed, stored z = old x.
  const Volume turned = restored(
      base,
      [](std::size_t i, std::size_t j, std::size_t k, std::size_t n) {
        return std::array{k, n - 1 - j, i};
      },
      Mat3{0, 0, 1, 0, -1, 0, 1, 0, 0});
  // Reflection: x reversed (det D = -1).
  const Volume flipped = restored(
      base,
      [](std::size_t i, std::size_t j, std::size_t k, std::size_t n) {
        return std::array{n - 1 - i, j, k};
      },
      Mat3{-1, 0, 0, 0, 1, 0, 0, 0, 1});
  FvrRenderer ref(test::device(), base, es4()), a(test::device(), turned, es4()), b(test::device(), flipped, es4());
  const ImageGeometry g{48, 48, 1.0};
  // Float rounding of two different 3-D FFTs and slice tables: ~1e-6; 1e-5 is the bound.
  for (const View& w : {View::degrees(37, 61), View::degrees(120, 200), View::degrees(90, 45), View::degrees(0, 0)}) {
    const Image r = ref.render(w, g);
    CHECK(rel_l2(a.render(w, g), r) <= 1e-5);
    CHECK(rel_l2(b.render(w, g), r) <= 1e-5);
  }
  // The ray caster follows the same convention (its own world-to-index mapping).
  RayCaster rc0(test::device(), base, {}), rc1(test::device(), turned, {});
  const View w = View::degrees(37, 61);
  CHECK(rel_l2(rc1.render(w, g), rc0.render(w, g)) <= 1e-5);
}

TEST_CASE("an origin shift with a fixed isocentre shifts the image by the projected offset", "[geometry][fvr]") {
  const Volume& base = blob_volume();
  const ImageGeometry g{48, 48, 1.0};
  View w = View::degrees(60, 30);
  w.isocenter = Vec3{0, 0, 0};
  auto shifted = [&](const Vec3& delta) {
    Volume v = base;
    v.has_transform = true;
    const Vec3 o = base.world_origin();
    v.origin = {o[0] + delta[0], o[1] + delta[1], o[2] + delta[2]};
    return v;
  };
  FvrRenderer fvr0(test::device(), base, es4());
  const Image img0 = fvr0.render(w, g);
  SECTION("sub-pixel: against the analytic projection about the isocentre moved by -delta") {
    const Vec3 delta{0.37, -1.21, 2.6};
    FvrRenderer fvr(test::device(), shifted(delta), es4());
    View moved = w;
    moved.isocenter = Vec3{-delta[0], -delta[1], -delta[2]};
    const double e0 = rel_l2(img0, blobs().project(w, g));
    const double e = rel_l2(fvr.render(w, g), blobs().project(moved, g));
    WARN("rel L2 vs analytic: unshifted " << e0 << ", shifted " << e);
    // The shift is an exact phase ramp: the error stays the kernel's (es4, pad 0.2: ~1e-3).
    CHECK(e <= 1.5 * e0 + 1e-6);
    RayCaster rc(test::device(), shifted(delta), {});
    CHECK(rel_l2(rc.render(w, g), blobs().project(moved, g)) <= 2e-2);  // trilinear sampling's error
  }
  SECTION("whole pixels: the same image moved by (3, -2) pixels") {
    const Vec3 u = w.u(), v = w.v();
    const Vec3 delta{3 * u[0] - 2 * v[0], 3 * u[1] - 2 * v[1], 3 * u[2] - 2 * v[2]};
    FvrRenderer fvr(test::device(), shifted(delta), es4());
    const Image img = fvr.render(w, g);
    // Pixel (r, c) sees the object at (c - 3, r + 2) of the unshifted image.
    double num = 0, den = 0;
    for (int r = 4; r < g.height - 4; ++r)
      for (int c = 4; c < g.width - 4; ++c) {
        const double d = double(img.at(r, c)) - img0.at(r + 2, c - 3);
        num += d * d;
        den += double(img0.at(r + 2, c - 3)) * img0.at(r + 2, c - 3);
      }
    CHECK(std::sqrt(num / den) <= 1e-5);
  }
}

TEST_CASE("DICOM series made from the CThead load with the NRRD's voxels and images", "[geometry][dicom]") {
  const std::string dir = dicom_dir();
  if (dir.empty()) {
    WARN("skipped: needs GDCM, ../shared/data and /usr/bin/python3 with pydicom");
    return;
  }
  const Volume full = load_volume_file(test::data_file("ct_head_cthead_stanford_256x256x113_uint16le.nhdr"));
  // The script's subsample: voxel (i, j, k) = CThead (4i, 4j, 24 + k), same directions.
  Volume sub;
  sub.dims = {64, 64, 64};
  sub.spacing = {4, 4, 2};
  sub.has_transform = true;
  sub.direction = full.direction;
  sub.origin = full.world_position(0, 0, 24);
  sub.voxels.resize(sub.count());
  for (std::size_t k = 0; k < 64; ++k)
    for (std::size_t j = 0; j < 64; ++j)
      for (std::size_t i = 0; i < 64; ++i) sub.at(i, j, k) = full.at(4 * i, 4 * j, 24 + k);
  const Volume plain = load_volume_file(dir + "/plain");
  const Volume hu = read_dicom_series({dir + "/hu"});
  const Volume negx = load_volume_file(dir + "/negx");
  REQUIRE(plain.dims == sub.dims);
  REQUIRE(negx.dims == sub.dims);
  check_vec(plain.spacing, {4, 4, 2});
  // Slices sorted along the normal +z: stored order reversed.
  check_vec(column(plain.direction, 2), {0, 0, 1});
  check_vec(column(negx.direction, 0), {-1, 0, 0});
  check_vec(column(negx.direction, 2), {0, 0, -1});
  std::size_t bad_plain = 0, bad_hu = 0, bad_negx = 0;
  for (std::size_t k = 0; k < 64; ++k)
    for (std::size_t j = 0; j < 64; ++j)
      for (std::size_t i = 0; i < 64; ++i) {
        bad_plain += plain.at(i, j, k) != sub.at(i, j, 63 - k);
        bad_hu += hu.at(i, j, k) != sub.at(i, j, 63 - k);  // stored value + 1024, intercept -1024
        bad_negx += negx.at(i, j, k) != sub.at(63 - i, j, k);
      }
  CHECK(bad_plain == 0);
  CHECK(bad_hu == 0);
  CHECK(bad_negx == 0);
  check_vec(plain.world_position(0, 0, 63), sub.world_position(0, 0, 0), 1e-9);
  check_vec(negx.world_position(0, 0, 0), sub.world_position(63, 0, 0), 1e-9);
  FvrRenderer r0(test::device(), sub, es4()), r1(test::device(), plain, es4()), r2(test::device(), negx, es4()),
      r3(test::device(), hu, es4());
  const ImageGeometry g = r0.default_geometry();
  for (const View& w : {*named_view("AP"), *named_view("LL"), View::degrees(70, 20)}) {
    const Image ref = r0.render(w, g);
    CHECK(rel_l2(r1.render(w, g), ref) <= 1e-5);  // another storage: float rounding only
    CHECK(rel_l2(r2.render(w, g), ref) <= 1e-5);
    CHECK(rel_l2(r3.render(w, g), r1.render(w, g)) == 0.0);  // the same voxels, the same storage
  }
}

TEST_CASE("a DICOM series read slab-wise gives the whole read's planes", "[geometry][dicom][planes]") {
  const std::string dir = dicom_dir();
  if (dir.empty()) {
    WARN("skipped: needs GDCM, ../shared/data and /usr/bin/python3 with pydicom");
    return;
  }
  for (const char* series : {"/plain", "/negx", "/hu"}) {
    const Volume whole = read_dicom_series({dir + series});
    const std::size_t plane = whole.dims[0] * whole.dims[1];
    for (auto [b, e] : std::vector<std::pair<std::size_t, std::size_t>>{{0, 21}, {21, 43}, {43, 64}, {10, 10}}) {
      INFO(series << " planes " << b << ".." << e);
      const Volume part = read_volume_planes(dir + series, {}, b, e);  // a directory: the series
      CHECK(part.dims == whole.dims);
      CHECK(part.origin == whole.origin);
      CHECK(part.direction == whole.direction);
      REQUIRE(part.voxels.size() == (e - b) * plane);
      CHECK(std::equal(part.voxels.begin(), part.voxels.end(), whole.voxels.begin() + std::ptrdiff_t(b * plane)));
    }
  }
  CHECK_THROWS_WITH(read_dicom_planes({dir + "/plain"}, "", 60, 65), Catch::Contains("planes 60..65"));
  // A bad series is refused from its headers whichever planes are asked for.
  CHECK_THROWS_WITH(read_dicom_planes({dir + "/gap"}, "", 0, 1), Catch::Contains("non-uniform slice spacing"));
}

TEST_CASE("bad DICOM series are refused with one line", "[geometry][dicom][cli]") {
  const std::string dir = dicom_dir();
  if (dir.empty()) {
    WARN("skipped: needs GDCM, ../shared/data and /usr/bin/python3 with pydicom");
    return;
  }
  iotest::TempDir out;
  struct Bad {
    const char* series;
    const char* names;
  };
  for (const Bad& b : {Bad{"gap", "non-uniform slice spacing: gap 2.5 mm"}, Bad{"missing", "missing slices"},
                       Bad{"sizes", "mixes image sizes"}, Bad{"orient", "mixes image orientations"},
                       Bad{"tilt", "gantry tilt"}, Bad{"mr", "modality 'MR'"}, Bad{"multi", "multi-frame"}}) {
    INFO(b.series);
    const Run r = run_cli({"render", dir + "/" + b.series, "--view", "AP", "-o", out.file("x.npy")});
    INFO(r.err);
    CHECK(r.code == 3);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.err.find(b.names) != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(out.file("x.npy")));
  }
  // Two series and none chosen: exit 2, both listed; --series picks one.
  const auto all = list_dicom_series({dir + "/two"});
  REQUIRE(all.size() == 2);
  const Run r = run_cli({"render", dir + "/two", "--view", "AP", "-o", out.file("x.npy")});
  CHECK(r.code == 2);
  CHECK(r.err.find(all[0].uid) != std::string::npos);
  CHECK(r.err.find(all[1].uid) != std::string::npos);
  CHECK(run_cli({"info", dir + "/two", "--series", all[1].uid}).code == 0);
  // VOLUME may be a list of files: one series' files (here the first 8 of plain), in any order.
  std::vector<std::string> args{"render"};
  for (int k = 7; k >= 0; --k) args.push_back(dir + "/plain/slice00" + std::to_string(k) + ".dcm");
  for (const char* a : {"--view", "LL", "-o"}) args.emplace_back(a);
  args.push_back(out.file("list.npy"));
  const Run listed = run_cli(args);
  INFO(listed.err);
  CHECK(listed.code == 0);
  CHECK(read_npy_image(out.file("list.npy")).width > 0);
}

TEST_CASE("the view stack takes a flipped volume by re-storing it along the world axes", "[geometry][dicom][cli]") {
  const std::string dir = dicom_dir();
  if (dir.empty()) {
    WARN("skipped: needs GDCM, ../shared/data and /usr/bin/python3 with pydicom");
    return;
  }
  // negx (x and z flipped against the world) re-stored is plain voxel for voxel: the same images.
  iotest::TempDir out;
  for (const char* s : {"plain", "negx"}) {
    const Run r = run_cli({"render",   dir + "/" + s,
                           "--method", "interp",
                           "--levels", "2",
                           "--dtheta", "30",
                           "--dphi",   "45",
                           "--size",   "48",
                           "--theta",  "63",
                           "--phi",    "34",
                           "--interp", "es4",
                           "--pad",    "0.2",
                           "-o",       out.file(std::string(s) + ".npy")});
    INFO(r.err);
    REQUIRE(r.code == 0);
  }
  const Image a = read_npy_image(out.file("plain.npy")), b = read_npy_image(out.file("negx.npy"));
  CHECK(a.pixels == b.pixels);
}
