// Success paths of the CLI commands and options that had none: every case runs FWVR_CLI as a
// subprocess and asserts the values it writes, against the library in this process with the
// same settings (the CLI must be that library, wired to its flags) and against independent
// facts (exact projections, the planner's own numbers, pixel shifts, byte orders).
// Library and CLI run the same kernels and FFT plans (FFTW_ESTIMATE in both), so images agree
// to float rounding: 1e-6 relative L2 unless stated.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "fwvr/accuracy.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/render.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"
#include "test_support.hpp"

using namespace clitest;
using iotest::TempDir;
namespace fs = std::filesystem;

namespace {

const char* const kPhantom = "phantom:gaussians:32";

fwvr::Image exact_projection(const std::string& spec, const fwvr::View& view, const fwvr::ImageGeometry& g) {
  fwvr::Phantom phantom;
  fwvr::Volume volume;
  REQUIRE(fwvr::parse_phantom_spec(spec, phantom, volume));
  return phantom.project(view, g);
}

fwvr::ImageGeometry geometry_of(const fwvr::Image& image, double pixel) { return {image.width, image.height, pixel}; }

// The first number after `key` in `text` (e.g. "predicted rel. L2 4.69725e-05").
double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) FAIL("'" << key << "' not in:\n" << text);
  std::istringstream in(text.substr(at + key.size()));
  double x = std::nan("");
  in >> x;
  return x;
}

// A small int16 volume as raw bytes in either byte order (an off-centre blob, so views differ).
struct RawVolume {
  std::size_t nx = 12, ny = 10, nz = 8;
  std::vector<std::int16_t> values;
  RawVolume() {
    for (std::size_t k = 0; k < nz; ++k)
      for (std::size_t j = 0; j < ny; ++j)
        for (std::size_t i = 0; i < nx; ++i) {
          const double dx = double(i) - 4.0, dy = double(j) - 5.5, dz = double(k) - 3.0;
          values.push_back(std::int16_t(std::lround(3000 * std::exp(-(dx * dx + dy * dy + dz * dz) / 6.0) - 7)));
        }
  }
  std::string bytes(bool big_endian) const {
    std::string out;
    for (std::int16_t v : values) {
      const auto u = std::uint16_t(v);
      const char lo = char(u & 0xff), hi = char(u >> 8);
      out += big_endian ? std::string{hi, lo} : std::string{lo, hi};
    }
    return out;
  }
  fwvr::Volume volume() const {
    fwvr::Volume v;
    v.dims = {nx, ny, nz};
    v.spacing = {1.0, 1.2, 1.5};
    for (std::int16_t x : values) v.voxels.push_back(float(x));
    return v;
  }
  std::vector<std::string> args(const std::string& path) const {
    return {path, "--dims", "12,10,8", "--type", "int16", "--spacing", "1,1.2,1.5", "--values", "none"};
  }
};

std::vector<std::string> cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

TEST_CASE("cli: progressive writes every level, each the library's FWVR image of that level", "[cli]") {
  TempDir dir;
  const std::string prefix = dir.file("p");
  const Result r = run_cli({"progressive", kPhantom, "--theta", "30", "--phi", "40", "-o", prefix, "--levels", "2",
                            "--kernel", "es4", "--pad", "0.2", "--json"});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  const auto report = nlohmann::json::parse(r.out);
  REQUIRE(report["levels"].size() == 3);
  fwvr::SpectrumOptions o;
  o.kernel = fwvr::SpectrumKernel::es4;
  o.pad = 0.2;
  const fwvr::Volume volume = fwvr::test::phantom_volume(kPhantom);
  fwvr::FwvrRenderer fwvr(fwvr::test::device(), volume, o, fwvr::WaveletOptions{"bspline4", 2});
  const fwvr::ImageGeometry g = fwvr.default_geometry();
  const fwvr::View view = fwvr::View::degrees(30, 40);
  fwvr.start(view, g);
  double previous = 1e9;
  const fwvr::Image level0 = fwvr.image(0);
  for (int i = 0; i < 3; ++i) {
    const int level = 2 - i;
    INFO("level " << level);
    CHECK(report["levels"][std::size_t(i)]["level"] == level);
    const fwvr::Image got = fwvr::read_npy_image(prefix + "_L" + std::to_string(level) + ".npy");
    REQUIRE(got.width == g.width);
    CHECK(fwvr::rel_l2(got, fwvr.image(level)) <= 1e-6);
    // Coarser levels are approximations of level 0, each closer than the one before.
    const double to_level0 = fwvr::rel_l2(got, level0);
    CHECK(to_level0 < previous);
    previous = to_level0;
    const GreyPng png = read_grey_png(prefix + "_L" + std::to_string(level) + ".png");
    CHECK(png.width == g.width);
    CHECK(png.height == g.height);
  }
  CHECK(previous <= 1e-6);                                                   // level 0 is level 0
  CHECK(fwvr::rel_l2(level0, exact_projection(kPhantom, view, g)) <= 2e-3);  // es4 at pad 0.2: ~1e-3
  const GreyPng montage = read_grey_png(prefix + "_montage.png");
  CHECK(montage.width >= 3 * g.width);  // the three levels side by side
}

TEST_CASE("cli: info --tol prints the planner's kernel, padding and predicted error", "[cli]") {
  const Result r = run_cli({"info", kPhantom, "--tol", "1e-4"});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  const fwvr::Volume volume = fwvr::test::phantom_volume(kPhantom);
  fwvr::SpectrumOptions o;
  o.tolerance = 1e-4;
  o.plan_kernel = o.plan_pad = true;
  const fwvr::AccuracyPlan plan = fwvr::plan_accuracy(
      volume, o, fwvr::default_image_geometry(volume.dims, volume.spacing), fwvr::test::device().info());
  REQUIRE(plan.meets);
  const std::string kernel = fwvr::spectrum_kernel_name(plan.options.kernel);
  CHECK(r.out.find("--tol 0.0001: " + kernel + " ") != std::string::npos);
  const double predicted = number_after(r.out, "predicted rel. L2 ");
  CHECK(predicted == Approx(plan.predicted_error).epsilon(1e-5));  // printed to 6 digits
  CHECK(predicted <= 1e-4);
  CHECK(number_after(r.out, "rounding ") == Approx(plan.rounding_error).epsilon(1e-5));
  const std::string padded =
      std::to_string(plan.padded[0]) + " x " + std::to_string(plan.padded[1]) + " x " + std::to_string(plan.padded[2]);
  CHECK(r.out.find("padded FFT  " + padded + " (") != std::string::npos);
  // A looser tolerance plans a cheaper setting whose prediction is still within it.
  const Result loose = run_cli({"info", kPhantom, "--tol", "1e-2"});
  REQUIRE(loose.code == 0);
  const double loose_predicted = number_after(loose.out, "predicted rel. L2 ");
  CHECK(loose_predicted <= 1e-2);
  CHECK(loose_predicted > predicted);
}

TEST_CASE("cli: render --method raycast --cubic is the library's Catmull-Rom ray caster", "[cli][raycast]") {
  TempDir dir;
  const fwvr::Volume volume = fwvr::test::phantom_volume(kPhantom);
  const fwvr::View view = fwvr::View::degrees(30, 40);
  std::vector<fwvr::Image> got;
  for (bool cubic : {false, true}) {
    const std::string out = dir.file(cubic ? "cubic.npy" : "linear.npy");
    std::vector<std::string> args{"render", kPhantom, "--theta", "30", "--phi", "40", "--method", "raycast", "-o", out};
    if (cubic) args.push_back("--cubic");
    const Result r = run_cli(args);
    INFO(r.describe());
    REQUIRE(r.code == 0);
    got.push_back(fwvr::read_npy_image(out));
    fwvr::RayCaster rc(fwvr::test::device(), volume, fwvr::RaycastOptions{0, cubic});
    INFO((cubic ? "cubic" : "trilinear"));
    CHECK(fwvr::rel_l2(got.back(), rc.render(view, geometry_of(got.back(), 1.0))) <= 1e-6);
  }
  const fwvr::Image exact = exact_projection(kPhantom, view, geometry_of(got[0], 1.0));
  const double linear = fwvr::rel_l2(got[0], exact), cubic = fwvr::rel_l2(got[1], exact);
  INFO("ray cast vs exact: trilinear " << linear << ", Catmull-Rom " << cubic);
  CHECK(cubic < linear);  // the flag changes the sampling, for the better on a smooth volume
}

TEST_CASE("cli: --no-prefilter renders the plain B-spline, the prefilter is what makes it interpolate", "[cli]") {
  TempDir dir;
  const fwvr::Volume volume = fwvr::test::phantom_volume(kPhantom);
  const fwvr::View view = fwvr::View::degrees(30, 40);
  std::vector<fwvr::Image> got;
  for (bool prefilter : {true, false}) {
    const std::string out = dir.file(prefilter ? "pre.npy" : "plain.npy");
    std::vector<std::string> args{"render",   kPhantom, "--theta", "30",          "--phi", "40", "--kernel",
                                  "bspline3", "--pad",  "0.2",     "--no-deapod", "-o",    out};
    if (!prefilter) args.push_back("--no-prefilter");
    const Result r = run_cli(args);
    INFO(r.describe());
    REQUIRE(r.code == 0);
    got.push_back(fwvr::read_npy_image(out));
    fwvr::SpectrumOptions o;
    o.kernel = fwvr::SpectrumKernel::bspline3;
    o.pad = 0.2;
    o.deapodize = false;
    o.prefilter = prefilter;
    fwvr::FvrRenderer fvr(fwvr::test::device(), volume, o);
    INFO((prefilter ? "prefiltered" : "plain"));
    CHECK(fwvr::rel_l2(got.back(), fvr.render(view, fvr.default_geometry())) <= 1e-6);
  }
  const fwvr::Image exact = exact_projection(kPhantom, view, geometry_of(got[0], 1.0));
  const double pre = fwvr::rel_l2(got[0], exact), plain = fwvr::rel_l2(got[1], exact);
  INFO("vs exact: prefiltered " << pre << ", plain B-spline " << plain);
  CHECK(plain > 2 * pre);  // without the prefilter the spline smooths (blurs) the spectrum
}

// Tagged [cli], not [io]: scripts/check-memory.sh runs [io] under valgrind, CPU-only tests.
TEST_CASE("cli: --endian big reads the same voxels as little, --origin moves the world, not the image", "[cli]") {
  TempDir dir;
  const RawVolume raw;
  iotest::write_bytes(dir.file("le.raw"), raw.bytes(false));
  iotest::write_bytes(dir.file("be.raw"), raw.bytes(true));
  const std::vector<std::string> view{"--theta", "30", "--phi", "40", "--kernel", "es4", "--pad", "0.2"};
  auto render = [&](const std::string& file, std::vector<std::string> more, const std::string& out) {
    const Result r = run_cli(cat(cat(cat({"render"}, raw.args(dir.file(file))), view), cat(more, {"-o", out})));
    INFO(r.describe());
    REQUIRE(r.code == 0);
    return fwvr::read_npy_image(out);
  };
  const fwvr::Image le = render("le.raw", {"--endian", "little"}, dir.file("le.npy"));
  const fwvr::Image be = render("be.raw", {"--endian", "big"}, dir.file("be.npy"));
  CHECK(iotest::read_bytes(dir.file("le.npy")) == iotest::read_bytes(dir.file("be.npy")));
  // Both are the library's image of the voxels decoded here.
  fwvr::SpectrumOptions o;
  o.kernel = fwvr::SpectrumKernel::es4;
  o.pad = 0.2;
  const fwvr::Volume volume = raw.volume();
  fwvr::FvrRenderer fvr(fwvr::test::device(), volume, o);
  CHECK(fwvr::rel_l2(le, fvr.render(fwvr::View::degrees(30, 40), geometry_of(le, 1.0))) <= 1e-6);
  // Read with the wrong byte order, the values are others (info's range says so).
  const Result wrong = run_cli(cat(cat({"info"}, raw.args(dir.file("be.raw"))), {"--stats", "--endian", "little"}));
  const Result right = run_cli(cat(cat({"info"}, raw.args(dir.file("be.raw"))), {"--stats", "--endian", "big"}));
  REQUIRE(right.code == 0);
  REQUIRE(wrong.code == 0);
  const auto [lo, hi] = std::minmax_element(raw.values.begin(), raw.values.end());
  auto range = [](const std::string& out) {  // "values      LO .. HI (after value map 'none')"
    const auto at = out.find("values      ");
    const std::string line = at == std::string::npos ? "" : out.substr(at, out.find('\n', at) - at);
    return std::pair<double, double>{number_after(line, "values      "), number_after(line, " .. ")};
  };
  INFO(right.out);
  CHECK(range(right.out) == std::pair<double, double>{double(*lo), double(*hi)});
  CHECK(range(wrong.out) != std::pair<double, double>{double(*lo), double(*hi)});

  // --origin: info reports it and the centre it implies; the default isocentre is that centre,
  // so the image does not move; an isocentre 2 pixels along u moves it by 2 columns.
  const Result info = run_cli(cat(cat({"info"}, raw.args(dir.file("le.raw"))), {"--origin", "10,20,30"}));
  INFO(info.describe());
  REQUIRE(info.code == 0);
  CHECK(info.out.find("origin      (10, 20, 30)") != std::string::npos);
  const double centre[3] = {10 + 5.5 * 1.0, 20 + 4.5 * 1.2, 30 + 3.5 * 1.5};  // o + (N−1)/2·s
  std::ostringstream c;
  c << "centre      (" << centre[0] << ", " << centre[1] << ", " << centre[2] << ")";
  CHECK(info.out.find(c.str()) != std::string::npos);
  const fwvr::Image moved = render("le.raw", {"--origin", "10,20,30"}, dir.file("origin.npy"));
  CHECK(fwvr::rel_l2(moved, le) <= 1e-6);
  const fwvr::Vec3 u = fwvr::View::degrees(30, 40).u();
  std::ostringstream iso;
  iso.precision(17);
  iso << centre[0] + 2 * u[0] << "," << centre[1] + 2 * u[1] << "," << centre[2] + 2 * u[2];
  const fwvr::Image shifted = render("le.raw", {"--origin", "10,20,30", "--isocenter", iso.str()}, dir.file("s.npy"));
  REQUIRE(shifted.width == le.width);
  double num = 0, den = 0;
  for (int r = 0; r < le.height; ++r)
    for (int col = 0; col + 2 < le.width; ++col) {
      const double d = double(shifted.at(r, col)) - le.at(r, col + 2);  // pixel c now sees what c + 2 saw
      num += d * d;
      den += double(le.at(r, col + 2)) * le.at(r, col + 2);
    }
  CHECK(std::sqrt(num / den) <= 1e-5);  // an exact phase ramp: float rounding only
  CHECK(fwvr::rel_l2(shifted, le) >= 1e-2);
}

TEST_CASE("cli: orbit writes interpolated frames, then refinement at rest, timings.json and a contact sheet",
          "[cli][interp]") {
  TempDir dir;
  iotest::write_bytes(dir.file("path.txt"), "90 0\n90 30\n90 60\n");
  const std::string out = dir.file("orbit");
  const Result r = run_cli({"orbit", kPhantom, "-o", out, "--path", dir.file("path.txt"), "--dtheta", "90", "--dphi",
                            "90", "--levels", "2", "--kernel", "es4", "--pad", "0.2"});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  const auto timings = nlohmann::json::parse(iotest::read_bytes(out + "/timings.json"));
  const auto& frames = timings["frames"];
  REQUIRE(frames.size() == 3 + 3);  // three path frames, then levels 2, 1, 0 at the stop
  const double phis[] = {0, 30, 60, 60, 60, 60};
  for (std::size_t i = 0; i < 6; ++i) {
    INFO("frame " << i);
    CHECK(frames[i]["index"] == i);
    CHECK(frames[i]["kind"] == (i < 3 ? "interpolated" : "refinement"));
    CHECK(frames[i]["level"] == (i < 3 ? 2 : int(5 - i)));
    CHECK(frames[i]["theta_deg"].get<double>() == Approx(90).margin(1e-9));  // degrees via radians
    CHECK(frames[i]["phi_deg"].get<double>() == Approx(phis[i]).margin(1e-9));
    CHECK(frames[i]["ms"].get<double>() > 0);
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%04zu", i);
    CHECK(fs::exists(out + name + ".png"));
    CHECK(fs::exists(out + name + ".npy"));
  }
  // Values: the stack's nodes lie at φ = 0, 90, ... on the θ = 90° ring (4 azimuths), so
  // frame 0 is direct FWVR at level 2, frame 1 the blend 2/3·I(φ = 0) + 1/3·I(φ = 90) of the
  // direct level-2 images (bilinear, images linear in the coefficients), and the last frame
  // the level-0 image: FVR itself.
  fwvr::SpectrumOptions o;
  o.kernel = fwvr::SpectrumKernel::es4;
  o.pad = 0.2;
  const fwvr::Volume volume = fwvr::test::phantom_volume(kPhantom);
  fwvr::FwvrRenderer fwvr(fwvr::test::device(), volume, o, fwvr::WaveletOptions{"bspline4", 2});
  const fwvr::ImageGeometry g = fwvr.default_geometry();
  auto direct = [&](double phi, int level) {
    fwvr.start(fwvr::View::degrees(90, phi), g);
    return fwvr.image(level);
  };
  const fwvr::Image a = direct(0, 2), b = direct(90, 2);
  CHECK(fwvr::rel_l2(fwvr::read_npy_image(out + "/frame_0000.npy"), a) <= 1e-5);
  // Each full-size image is cleared outside its own view's shadow of the box (at φ = 30° the
  // cube's shadow is wider than at 0° and 90°): the blend holds where none was cleared.
  const fwvr::Image f1 = fwvr::read_npy_image(out + "/frame_0001.npy");
  REQUIRE(f1.pixels.size() == a.pixels.size());
  double num = 0, den = 0, off_node = 0;
  std::size_t compared = 0;
  for (std::size_t k = 0; k < a.pixels.size(); ++k) {
    if (a.pixels[k] == 0.0f || b.pixels[k] == 0.0f || f1.pixels[k] == 0.0f) continue;
    const double blend = 2.0 / 3 * a.pixels[k] + 1.0 / 3 * b.pixels[k];
    num += (f1.pixels[k] - blend) * (f1.pixels[k] - blend);
    off_node += (f1.pixels[k] - a.pixels[k]) * (f1.pixels[k] - a.pixels[k]);
    den += blend * blend;
    ++compared;
  }
  INFO(compared << " of " << a.pixels.size() << " pixels in every shadow");
  CHECK(compared >= a.pixels.size() / 4);
  CHECK(std::sqrt(num / den) <= 1e-5);
  CHECK(std::sqrt(off_node / den) >= 1e-2);  // not a node's image
  fwvr::FvrRenderer fvr(fwvr::test::device(), volume, o);
  CHECK(fwvr::rel_l2(fwvr::read_npy_image(out + "/frame_0005.npy"), fvr.render(fwvr::View::degrees(90, 60), g)) <=
        1e-5);
  const GreyPng sheet = read_grey_png(out + "/contact_sheet.png");
  CHECK(sheet.width >= 2 * g.width);
  CHECK(sheet.height >= g.height);
}

TEST_CASE("cli: demo renders the phantoms at its four views within --tol of their exact projections", "[cli]") {
  // Without the heads (--data an empty directory) the demo renders the two 128³ phantoms. Its
  // PNGs are the library's images of the planned setting windowed as write_png does (±1 grey
  // level: float rounding can flip a rounding), and its printed errors are those of the images.
  TempDir dir;
  const std::string out = dir.file("demo"), no_heads = dir.file("no-heads");
  fs::create_directories(no_heads);
  const Result r = run_cli({"demo", "-o", out, "--data", no_heads, "--tol", "1e-2"});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(out)) pngs += e.path().extension() == ".png";
  CHECK(pngs == 8);  // 2 phantoms × 4 views, no head
  const std::pair<double, double> views[] = {{90, 0}, {90, 90}, {0, 0}, {60, 30}};
  for (const char* name : {"gaussians", "shepp-logan"}) {
    const std::string spec = std::string("phantom:") + name + ":128";
    fwvr::Phantom phantom;
    fwvr::Volume volume;
    REQUIRE(fwvr::parse_phantom_spec(spec, phantom, volume));
    fwvr::SpectrumOptions o;
    o.tolerance = 1e-2;
    o.plan_kernel = o.plan_pad = true;
    o.expected_views = 4;
    const fwvr::AccuracyPlan plan = fwvr::plan_accuracy(volume, o, {}, fwvr::test::device().info());
    CHECK(r.out.find(spec + ": --tol 0.01 plans " + fwvr::spectrum_kernel_name(plan.options.kernel) + ", padded " +
                     std::to_string(plan.padded[0]) + "x" + std::to_string(plan.padded[1]) + "x" +
                     std::to_string(plan.padded[2])) != std::string::npos);
    fwvr::FvrRenderer fvr(fwvr::test::device(), volume, o);
    const fwvr::ImageGeometry g = fvr.default_geometry();
    for (auto [t, p] : views) {
      char file[64];
      std::snprintf(file, sizeof file, "%s_t%03.0f_p%03.0f.png", name, t, p);
      INFO(file);
      // "<file>: <ms> ms, rel_l2 vs exact projection <error>"
      std::smatch m;
      const std::regex line(std::string(file) + ": ([0-9.e+-]+) ms, rel_l2 vs exact projection ([0-9.e+-]+)");
      REQUIRE(std::regex_search(r.out, m, line));
      CHECK(std::stod(m[1]) > 0);
      const double error = std::stod(m[2]);
      const fwvr::View view = fwvr::View::degrees(t, p);
      const fwvr::Image image = fvr.render(view, g);
      CHECK(error == Approx(fwvr::rel_l2(image, phantom.project(view, g))).epsilon(1e-4));
      if (std::string(name) == "gaussians") CHECK(error <= 1e-2);  // smooth: FVR's own error, within --tol
      if (!(t == 60 && p == 30)) continue;                         // one PNG per phantom read back
      const GreyPng png = read_grey_png(out + "/" + file);
      REQUIRE(png.width == g.width);
      REQUIRE(png.height == g.height);
      const std::string mine = dir.file(std::string("mine_") + file);
      fwvr::write_png(mine, image);
      const GreyPng ref = read_grey_png(mine);
      int worst = 0;
      for (std::size_t k = 0; k < png.pixels.size(); ++k)
        worst = std::max(worst, std::abs(int(png.pixels[k]) - ref.pixels[k]));
      CHECK(worst <= 1);
    }
  }
}
