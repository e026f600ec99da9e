// Algorithm 3: the (θ, φ) stack, its file, the interpolation kernel and the pole.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "render/fwvr_impl.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Fixture {
  Volume volume;
  FwvrRenderer renderer;
  ImageGeometry geometry;
  ViewStack stack;
  static Volume make_volume() {
    Phantom phantom;
    Volume v;
    REQUIRE(parse_phantom_spec("phantom:shepp-logan:32", phantom, v));
    return v;
  }
  // width > 0 overrides the default image width (56 for this phantom).
  Fixture(double dtheta, double dphi, int pole_refine = 1, bool hemisphere = false, int width = 0)
      : volume(make_volume()),
        renderer(test::device(), volume, {}, WaveletOptions{"bspline4", 2}),
        geometry(with_width(renderer.default_geometry(), width)),
        stack(ViewStack::build(renderer, volume, geometry, {dtheta, dphi, pole_refine, hemisphere})) {}
  static ImageGeometry with_width(ImageGeometry g, int width) {
    if (width > 0) g.width = width;
    return g;
  }
};

// The whole-sphere stack on the default geometry (W = 56: direct FWVR at level 2 is not
// mirror symmetric there, since 4 does not divide W − 1).
Fixture& fixture() {
  static Fixture f(15, 20);
  return f;
}
// The paper's hemisphere layout (θ ≤ 90°, mirrored beyond) on the default geometry.
Fixture& hemisphere_fixture() {
  static Fixture f(15, 20, 1, true);
  return f;
}
// W = 53: 2^M = 4 divides W − 1, so direct FWVR is mirror symmetric (tested below); the
// slice grid stays 56, so no new FFT sizes. Whole sphere and the paper's hemisphere.
constexpr int kSymmetricWidth = 53;
Fixture& symmetric_fixture(bool hemisphere) {
  static Fixture whole(15, 20, 1, false, kSymmetricWidth), half(15, 20, 1, true, kSymmetricWidth);
  return hemisphere ? half : whole;
}

Image direct_image(Fixture& f, const View& view, bool native = false) {
  f.renderer.start(view, f.geometry);
  return f.renderer.image(f.renderer.levels(), native);
}

double rel_diff(const std::vector<std::complex<float>>& a, const std::vector<std::complex<float>>& b) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += std::norm(std::complex<double>(a[i]) - std::complex<double>(b[i]));
    den += std::norm(std::complex<double>(b[i]));
  }
  return std::sqrt(num / den);
}

std::vector<std::complex<float>> direct(Fixture& f, const View& view) {
  f.renderer.start(view, f.geometry);
  auto& impl = fwvr::detail::impl_of(f.renderer);
  cl_mem c = impl.pyramid().approx[std::size_t(f.renderer.levels())].get();
  const int n = f.stack.info().coef_size;
  std::vector<std::complex<float>> out(std::size_t(n) * n);
  auto& state = impl.state();
  REQUIRE(clEnqueueReadBuffer(state.queue.get(), c, CL_TRUE, 0, out.size() * 8, out.data(), 0, nullptr, nullptr) ==
          CL_SUCCESS);
  return out;
}

Image mirror(const Image& im) {
  Image out(im.width, im.height);
  for (int r = 0; r < im.height; ++r)
    for (int c = 0; c < im.width; ++c) out.at(r, c) = im.at(r, im.width - 1 - c);
  return out;
}

double norm2(const Image& im) {
  double s = 0;
  for (float v : im.pixels) s += double(v) * v;
  return std::sqrt(s);
}

std::string temp_path(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

}  // namespace

TEST_CASE("interp: at grid nodes the interpolated coefficients equal direct FWVR", "[interp]") {
  auto& f = fixture();
  const auto& info = f.stack.info();
  REQUIRE(info.ntheta == 13);  // θ = 0, 15°, …, 180°
  REQUIRE(info.nphi == 18);
  REQUIRE(info.coef_size * (1 << info.levels) == info.slice_size);
  // Rings beyond 90° (i > 6) come from the mirror partner's flipped level-0 slice: they must
  // equal direct FWVR as well. Float32 rounding of the two paths (slice extraction vs flip,
  // each followed by the same FWD) differs by ~1e-7 relative; 1e-5 leaves margin.
  for (auto [i, j] : {std::pair{0, 0}, {2, 5}, {6, 17}, {6, 0}, {3, 9}, {8, 3}, {12, 0}, {12, 7}, {10, 11}}) {
    View view{i * info.dtheta(), j * info.dphi()};
    auto ref = direct(f, view);
    INFO("node " << i << ", " << j);
    CHECK(rel_diff(f.stack.node(i, j), ref) <= 1e-5);
    CHECK(rel_diff(f.stack.coefficients(view, ViewScheme::bilinear), ref) <= 1e-5);
    CHECK(rel_diff(f.stack.coefficients(view, ViewScheme::cubic), ref) <= 1e-5);
  }
  // An odd azimuth count (Δφ = 40°: 9) has no partner at φ + π: those rings are rendered
  // directly, and must match as well.
  {
    Fixture odd(30, 40);
    REQUIRE(odd.stack.info().nphi == 9);
    for (auto [i, j] : {std::pair{1, 2}, {5, 4}, {6, 8}}) {
      INFO("odd grid node " << i << ", " << j);
      CHECK(rel_diff(odd.stack.node(i, j),
                     direct(odd, View{i * odd.stack.info().dtheta(), j * odd.stack.info().dphi()})) <= 1e-5);
    }
  }
  // Images at a node: Algorithm 3 = Algorithm 2 at level M, native and full size, on both
  // sides of 90°.
  for (View node : {View{2 * info.dtheta(), 5 * info.dphi()}, View{9 * info.dtheta(), 13 * info.dphi()}}) {
    f.renderer.start(node, f.geometry);
    Image exact_full = f.renderer.image(f.renderer.levels(), false),
          exact_native = f.renderer.image(f.renderer.levels(), true);
    CHECK(rel_l2(f.stack.render(node, false), exact_full) <= 1e-5);
    CHECK(rel_l2(f.stack.render(node, true), exact_native) <= 1e-5);
  }
}

TEST_CASE("interp: direct FWVR at level M is mirror symmetric only when 2^M divides W - 1", "[interp]") {
  // Why the stack holds the whole sphere: DESIGN.md's identity image(π−θ, φ+π) =
  // mirror(image(θ, φ)) holds for line integrals (level 0) but at level M only when the
  // reflection c → W−1−c maps the level-M sample grid (multiples of 2^M) onto itself.
  auto& f = fixture();
  auto& s = symmetric_fixture(false);
  const int M = f.renderer.levels();
  auto asymmetry = [M](Fixture& x, int level) {
    x.renderer.start(View::degrees(60, 30), x.geometry);
    Image a = x.renderer.image(level, false);
    x.renderer.start(View::degrees(120, 210), x.geometry);
    return rel_l2(x.renderer.image(level, false), mirror(a));
  };
  REQUIRE((f.geometry.width - 1) % (1 << M) != 0);
  REQUIRE((s.geometry.width - 1) % (1 << M) == 0);
  CHECK(asymmetry(f, 0) <= 1e-5);  // float32 rounding (measured ~2e-7)
  CHECK(asymmetry(s, 0) <= 1e-5);
  CHECK(asymmetry(s, M) <= 1e-5);
  CHECK(asymmetry(f, M) >= 1e-2);  // measured 6 %: far above rounding
}

TEST_CASE("interp: continuous across cell edges, φ = 0/360° and θ = 90°", "[interp]") {
  auto& f = fixture();
  const double eps = 1e-5;
  for (ViewScheme scheme : {ViewScheme::bilinear, ViewScheme::cubic}) {
    INFO(view_scheme_name(scheme));
    // Cell edges in φ and θ.
    for (auto [t, p] : {std::pair{50.0, 40.0}, {45.0, 47.0}, {15.0, 100.0}}) {
      auto a = f.stack.coefficients(View::degrees(t - eps, p - eps), scheme);
      auto b = f.stack.coefficients(View::degrees(t + eps, p + eps), scheme);
      CHECK(rel_diff(a, b) <= 1e-4);
    }
    // φ wraps around.
    auto a = f.stack.coefficients(View{60 * kDeg, 2 * 3.14159265358979323846 - 1e-7}, scheme);
    auto b = f.stack.coefficients(View{60 * kDeg, 1e-7}, scheme);
    CHECK(rel_diff(a, b) <= 1e-4);
    auto c = f.stack.coefficients(View{70 * kDeg, 2 * 3.14159265358979323846 - 0.2}, scheme);
    auto d = f.stack.coefficients(View{70 * kDeg, -0.2 + 2 * 3.14159265358979323846}, scheme);
    CHECK(rel_diff(c, d) <= 1e-6);
    // θ = 90° is an interior ring of the whole-sphere stack: no jump, coefficients and
    // full-size images (the 1e-6° step changes a weight by ~1e-7).
    for (double p : {0.0, 40.0, 200.0, 47.0}) {
      CHECK(rel_diff(f.stack.coefficients(View::degrees(90 - 1e-6, p), scheme),
                     f.stack.coefficients(View::degrees(90 + 1e-6, p), scheme)) <= 1e-5);
      CHECK(rel_l2(f.stack.render(View::degrees(90 - 1e-6, p), false, scheme),
                   f.stack.render(View::degrees(90 + 1e-6, p), false, scheme)) <= 1e-5);
    }
  }
}

TEST_CASE("interp: the paper's hemisphere stack jumps at 90° by direct FWVR's own asymmetry", "[interp]") {
  auto& f = hemisphere_fixture();
  REQUIRE(f.stack.info().ntheta == 7);
  REQUIRE(f.stack.info().hemisphere);
  for (ViewScheme scheme : {ViewScheme::bilinear, ViewScheme::cubic}) {
    INFO(view_scheme_name(scheme));
    // θ > 90° goes through image(π−θ, φ+π); direct FWVR itself is not mirror symmetric at
    // level M here (W − 1 = 55), so the jump across 90° is at most that asymmetry.
    for (double p : {0.0, 40.0, 200.0}) {
      Image below = f.stack.render(View::degrees(90 - 1e-6, p), false, scheme);
      Image above = f.stack.render(View::degrees(90 + 1e-6, p), false, scheme);
      f.renderer.start(View::degrees(90, p), f.geometry);
      Image d0 = f.renderer.image(f.renderer.levels(), false);
      f.renderer.start(View::degrees(90, std::fmod(p + 180, 360)), f.geometry);
      Image d1 = mirror(f.renderer.image(f.renderer.levels(), false));
      INFO("phi " << p << ": rel jump across 90° " << rel_l2(above, below) << ", direct FWVR's own asymmetry "
                  << rel_l2(d1, d0));
      CHECK(rel_l2(above, below) <= 1.05 * rel_l2(d1, d0) + 1e-4);
      if (p == 40.0) CHECK(rel_l2(above, d1) <= 1e-5);  // a node: exact on both sides
      // Where direct FWVR is symmetric (W = 53) the hemisphere stack is continuous too.
      auto& s = symmetric_fixture(true);
      CHECK(rel_l2(s.stack.render(View::degrees(90 - 1e-6, p), false, scheme),
                   s.stack.render(View::degrees(90 + 1e-6, p), false, scheme)) <= 1e-5);
    }
  }
}

TEST_CASE("interp: mirrored views equal their mirror images", "[interp]") {
  // Where direct FWVR is mirror symmetric (W = 53), every scheme on either layout must
  // keep the identity, native and full size: the grid (Nθ rings symmetric about 90°, Nφ
  // even) maps each view's nodes and weights onto its mirror view's. 1e-5: float32 rounding.
  const std::vector<std::pair<double, double>> views{{30.0, 25.0}, {80.0, 300.0}, {5.0, 133.0}, {97.0, 11.0}};
  for (bool hemisphere : {false, true}) {
    auto& f = symmetric_fixture(hemisphere);
    for (ViewScheme scheme : {ViewScheme::bilinear, ViewScheme::cubic, ViewScheme::aligned})
      for (auto [t, p] : views) {
        const View a_view = View::degrees(t, p), b_view = View::degrees(180 - t, std::fmod(p + 180, 360));
        Image a = f.stack.render(a_view, false, scheme), b = f.stack.render(b_view, false, scheme);
        INFO((hemisphere ? "hemisphere " : "sphere ") << view_scheme_name(scheme) << " θ " << t << " φ " << p);
        CHECK(rel_l2(b, mirror(a)) <= 1e-5);
        if (scheme == ViewScheme::aligned) continue;  // its in-plane rotation resamples: full size only
        Image an = f.stack.render(a_view, true, scheme), bn = f.stack.render(b_view, true, scheme);
        REQUIRE(bn.width == an.width);
        CHECK(rel_l2(bn, mirror(an)) <= 1e-5);
      }
  }
  // On the default geometry (not symmetric) the whole-sphere stack follows direct FWVR
  // instead: bilinear, b − mirror(a) = Σ w_q (N'_q − mirror N_q) over the cell's four node
  // pairs (weights ≥ 0, sum 1), so by the triangle inequality it is at most the largest
  // asymmetry of those nodes' own images (+ rounding).
  auto& f = fixture();
  const auto& info = f.stack.info();
  for (auto [t, p] : views) {
    Image a = f.stack.render(View::degrees(t, p), false),
          b = f.stack.render(View::degrees(180 - t, std::fmod(p + 180, 360)), false);
    const int i = int(std::floor(t * kDeg / info.dtheta())), j = int(std::floor(p * kDeg / info.dphi()));
    double worst = 0;
    for (int di : {0, 1})
      for (int dj : {0, 1}) {
        View n{(i + di) * info.dtheta(), (j + dj) * info.dphi()};
        View m{3.14159265358979323846 - n.theta, std::fmod(n.phi + 3.14159265358979323846, 2 * 3.14159265358979323846)};
        Image na = f.stack.render(n, false), nb = f.stack.render(m, false);
        worst = std::max(worst, rel_l2(nb, mirror(na)) * norm2(nb));
      }
    INFO("θ " << t << " φ " << p);
    CHECK(rel_l2(b, mirror(a)) * norm2(b) <= worst * (1 + 1e-4) + 1e-5 * norm2(b));
  }
}

TEST_CASE("interp: beyond 90° the whole-sphere stack matches direct FWVR as well as below", "[interp]") {
  // The hemisphere stack's mirrored half carries direct FWVR's asymmetry on top of the
  // interpolation error; the whole sphere interpolates direct nodes on both sides.
  auto& f = fixture();
  auto& half = hemisphere_fixture();
  double sphere_above = 0, sphere_below = 0, half_above = 0;
  for (auto [t, p] : {std::pair{60.0, 227.0}, {52.0, 31.0}, {22.0, 301.0}}) {
    const View below = View::degrees(t, p), above = View::degrees(180 - t, std::fmod(p + 180, 360));
    Image eb = direct_image(f, below), ea = direct_image(f, above);
    sphere_below += rel_l2(f.stack.render(below, false), eb);
    sphere_above += rel_l2(f.stack.render(above, false), ea);
    half_above += rel_l2(half.stack.render(above, false), ea);
  }
  WARN("mean rel L2 vs direct FWVR: whole sphere θ < 90° " << sphere_below / 3 << ", θ > 90° " << sphere_above / 3
                                                           << "; hemisphere (mirrored) θ > 90° " << half_above / 3);
  // The two halves see the same interpolation problem with differently placed level-M
  // grids: require the same order of error, and strictly better than mirroring.
  CHECK(sphere_above <= 2 * sphere_below);
  CHECK(sphere_above < half_above);
}

TEST_CASE("interp: a saved and loaded stack gives identical images; bad files are refused", "[interp]") {
  auto& f = fixture();
  const std::string path = temp_path("fwvr_test_interp.fwvs");
  f.stack.save(path);
  ViewStack loaded = ViewStack::load(f.renderer, f.volume, path);
  CHECK(loaded.info().bytes == f.stack.info().bytes);
  for (auto [t, p] : {std::pair{37.0, 11.0}, {120.0, 250.0}}) {
    Image a = f.stack.render(View::degrees(t, p), false), b = loaded.render(View::degrees(t, p), false);
    CHECK(a.pixels == b.pixels);
  }
  // Another geometry is refused.
  ImageGeometry other = f.geometry;
  other.width += 2;
  CHECK_THROWS_AS(loaded.render(View::degrees(10, 10), other, false), Error);

  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto refused = [&](const std::string& content, const char* what) {
    const std::string bad = temp_path("fwvr_test_interp_bad.fwvs");
    std::ofstream(bad, std::ios::binary) << content;
    try {
      ViewStack::load(f.renderer, f.volume, bad);
      FAIL(what << ": accepted");
    } catch (const Error& e) {
      INFO(what << ": " << e.what());
      CHECK(e.kind() == ErrorKind::Data);
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(refused(bytes.substr(0, bytes.size() - 100), "truncated").find("truncated") != std::string::npos);
  CHECK(refused(bytes.substr(0, 40), "truncated header").find("truncated") != std::string::npos);
  std::string altered = bytes;
  altered[altered.size() / 2] ^= 0x10;
  CHECK(refused(altered, "altered").find("crc32") != std::string::npos);
  std::string magic = bytes;
  magic[0] = 'X';
  CHECK(refused(magic, "magic").find("magic") != std::string::npos);
  std::string version = bytes;
  version[8] = 7;
  CHECK(refused(version, "version").find("version") != std::string::npos);

  // Another volume / other settings.
  Volume other_volume = f.volume;
  other_volume.voxels[other_volume.voxels.size() / 2] += 1.0f;
  try {
    ViewStack::load(f.renderer, other_volume, path);
    FAIL("other volume accepted");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Data);
    CHECK(std::string(e.what()).find("fingerprint") != std::string::npos);
  }
  FwvrRenderer haar(test::device(), f.volume, {}, WaveletOptions{"haar", 2});
  try {
    ViewStack::load(haar, f.volume, path);
    FAIL("other wavelet accepted");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Data);
    CHECK(std::string(e.what()).find("wavelet") != std::string::npos);
  }
  std::filesystem::remove(path);
}

TEST_CASE("interp: the CLI precomputes, renders from a stack and refuses bad stacks with exit code 3",
          "[interp][cli]") {
  const std::string cli = FWVR_CLI;
  const std::string stack = temp_path("fwvr_test_cli.fwvs"), out = temp_path("fwvr_test_cli_interp.npy");
  auto run = [](const std::string& cmd) {
    int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
    return WEXITSTATUS(rc);
  };
  const std::string vol = " phantom:shepp-logan:32 --levels 2";
  REQUIRE(run(cli + " precompute" + vol + " -o " + stack + " --dtheta 30 --dphi 30") == 0);
  CHECK(run(cli + " render" + vol + " --method interp --stack " + stack + " --theta 100 --phi 17 -o " + out) == 0);
  Image im = read_npy_image(out);
  CHECK(im.width > 0);
  CHECK(run(cli + " render" + vol + " --method interp --dtheta 30 --dphi 30 --native --theta 10 --phi 17 -o " + out) ==
        0);
  // Mismatched settings, truncated file.
  CHECK(run(cli + " render phantom:shepp-logan:32 --levels 1 --method interp --stack " + stack +
            " --theta 10 --phi 17 -o " + out) == 3);
  std::filesystem::resize_file(stack, std::filesystem::file_size(stack) - 8);
  CHECK(run(cli + " render" + vol + " --method interp --stack " + stack + " --theta 10 --phi 17 -o " + out) == 3);
  std::filesystem::remove(stack);
  std::filesystem::remove(out);
}

TEST_CASE("interp: near the pole the error is no worse than at the equator", "[interp][pole]") {
  // Rel L2 against direct FWVR (level M, full size), averaged over azimuths inside a cell.
  auto mean_error = [](Fixture& f, double theta, ViewScheme scheme) {
    const double dp = f.stack.info().dphi() / kDeg;
    double sum = 0;
    int n = 0;
    for (double frac : {0.25, 0.5, 0.75}) {
      View v = View::degrees(theta, 40 + frac * dp);
      f.renderer.start(v, f.geometry);
      Image exact = f.renderer.image(f.renderer.levels(), false);
      sum += rel_l2(f.stack.render(v, false, scheme), exact);
      ++n;
    }
    return sum / n;
  };
  // The paper's regular grid: at θ < Δθ every azimuth neighbour is a copy rotated in plane
  // by about Δφ, and blending them is measurably worse than at the equator (WARN only).
  // With latitude-adaptive azimuths (K = 2, 3) the in-plane step is ≤ Δφ/K: required to be
  // no worse near the pole than at the equator, on the ring (θ = 0 vs 90°) and mid-cell
  // (θ = Δθ/2 vs 90° − Δθ/2).
  for (int refine : {1, 2, 3}) {
    Fixture f(15, 20, refine);
    const double dt = f.stack.info().dtheta() / kDeg;
    for (ViewScheme scheme : {ViewScheme::bilinear, ViewScheme::cubic, ViewScheme::aligned}) {
      if (scheme == ViewScheme::aligned && refine != 1) continue;
      double equator = mean_error(f, 90, scheme), equator_mid = mean_error(f, 90 - 0.5 * dt, scheme);
      double pole0 = mean_error(f, 0, scheme), pole_mid = mean_error(f, 0.5 * dt, scheme);
      // The whole-sphere stack has a second pole, at θ = 180° (its rings mirror the first's).
      double south0 = mean_error(f, 180, scheme), south_mid = mean_error(f, 180 - 0.5 * dt, scheme);
      WARN("K = " << refine << " " << view_scheme_name(scheme) << " (" << f.stack.info().nodes
                  << " nodes): rel L2 vs direct FWVR, θ = 90°: " << equator << ", θ = 0: " << pole0
                  << ", 180°: " << south0 << "; mid-cell θ = 90° − Δθ/2: " << equator_mid << ", θ = Δθ/2: " << pole_mid
                  << ", 180° − Δθ/2: " << south_mid);
      if (refine >= 2 && scheme != ViewScheme::aligned) {
        CHECK(pole0 <= equator);
        CHECK(pole_mid <= equator_mid);
        CHECK(south0 <= equator);
        CHECK(south_mid <= equator_mid);
      }
    }
  }
}
