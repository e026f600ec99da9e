// Algorithm 3: the (θ, φ) stack, its file, the interpolation kernel and the pole.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <sys/wait.h>
#include <fstream>

#include "fwvr/error.hpp"
#include "fwvr/fwvr.hpp"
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
  Fixture(double dtheta, double dphi, int pole_refine = 1)
      : volume(make_volume()),
        renderer(test::device(), volume, {}, WaveletOptions{"bspline4", 2}),
        geometry(renderer.default_geometry()),
        stack(ViewStack::build(renderer, volume, geometry, {dtheta, dphi, pole_refine})) {}
};

Fixture& fixture() {
  static Fixture f(15, 20);
  return f;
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
  auto& impl = f.renderer.internals();
  cl_mem c = impl.current_->pyramid.approx[f.renderer.levels()].get();
  const int n = f.stack.info().coef_size;
  std::vector<std::complex<float>> out(std::size_t(n) * n);
  auto& state = impl.fvr_.internals().state_;
  REQUIRE(clEnqueueReadBuffer(state.queue.get(), c, CL_TRUE, 0, out.size() * 8, out.data(), 0, nullptr, nullptr) == CL_SUCCESS);
  return out;
}

Image mirror(const Image& im) {
  Image out(im.width, im.height);
  for (int r = 0; r < im.height; ++r)
    for (int c = 0; c < im.width; ++c) out.at(r, c) = im.at(r, im.width - 1 - c);
  return out;
}

std::string temp_path(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

}  // namespace

TEST_CASE("interp: at grid nodes the interpolated coefficients equal direct FWVR", "[interp]") {
  auto& f = fixture();
  const auto& info = f.stack.info();
  REQUIRE(info.ntheta == 7);
  REQUIRE(info.nphi == 18);
  REQUIRE(info.coef_size * (1 << info.levels) == info.slice_size);
  for (auto [i, j] : {std::pair{0, 0}, {2, 5}, {6, 17}, {6, 0}, {3, 9}}) {
    View view{i * info.dtheta(), j * info.dphi()};
    auto ref = direct(f, view);
    INFO("node " << i << ", " << j);
    CHECK(rel_diff(f.stack.node(i, j), ref) <= 1e-6);
    CHECK(rel_diff(f.stack.coefficients(view, ViewScheme::bilinear), ref) <= 1e-5);
    CHECK(rel_diff(f.stack.coefficients(view, ViewScheme::cubic), ref) <= 1e-5);
  }
  // Images at a node: Algorithm 3 = Algorithm 2 at level M, native and full size.
  View node{2 * info.dtheta(), 5 * info.dphi()};
  f.renderer.start(node, f.geometry);
  Image exact_full = f.renderer.image(f.renderer.levels(), false), exact_native = f.renderer.image(f.renderer.levels(), true);
  CHECK(rel_l2(f.stack.render(node, false), exact_full) <= 1e-5);
  CHECK(rel_l2(f.stack.render(node, true), exact_native) <= 1e-5);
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
    // θ = 90°: the ring and its mirror (θ > 90° goes through image(π−θ, φ+π)). Direct
    // FWVR itself is not mirror-symmetric at level M (the reflection about (W−1)/2 does not
    // map the level-M sample grid onto itself unless 2^M divides W−1), so the jump across
    // 90° can be at most that asymmetry of the exact images, which the nodes reproduce.
    for (double p : {0.0, 40.0, 200.0}) {
      Image below = f.stack.render(View::degrees(90 - 1e-6, p), false, scheme);
      Image above = f.stack.render(View::degrees(90 + 1e-6, p), false, scheme);
      f.renderer.start(View::degrees(90, p), f.geometry);
      Image d0 = f.renderer.image(f.renderer.levels(), false);
      f.renderer.start(View::degrees(90, std::fmod(p + 180, 360)), f.geometry);
      Image d1 = mirror(f.renderer.image(f.renderer.levels(), false));
      INFO("phi " << p << ": rel jump across 90° " << rel_l2(above, below) << ", direct FWVR's own asymmetry " << rel_l2(d1, d0));
      CHECK(rel_l2(above, below) <= 1.05 * rel_l2(d1, d0) + 1e-4);
      if (p == 40.0) CHECK(rel_l2(above, d1) <= 1e-5);  // a node: exact on both sides
    }
  }
}

TEST_CASE("interp: mirrored views equal their mirror images", "[interp]") {
  auto& f = fixture();
  for (ViewScheme scheme : {ViewScheme::bilinear, ViewScheme::cubic, ViewScheme::aligned})
    for (auto [t, p] : {std::pair{30.0, 25.0}, {80.0, 300.0}, {5.0, 133.0}}) {
      Image a = f.stack.render(View::degrees(t, p), false, scheme);
      Image b = f.stack.render(View::degrees(180 - t, std::fmod(p + 180, 360)), false, scheme);
      INFO(view_scheme_name(scheme) << " θ " << t << " φ " << p << ": " << rel_l2(b, mirror(a)));
      CHECK(rel_l2(b, mirror(a)) <= 1e-6);
      // Native images mirror in the coefficient domain: close, not exact (see above).
      Image an = f.stack.render(View::degrees(t, p), true, scheme);
      Image bn = f.stack.render(View::degrees(180 - t, std::fmod(p + 180, 360)), true, scheme);
      CHECK(bn.width == an.width);
    }
  // A view beyond 90°: against the mirrored exact image it is as good as its mirror view.
  View v = View::degrees(120, 47);
  f.renderer.start(View::degrees(60, 227), f.geometry);
  Image exact_below = f.renderer.image(f.renderer.levels(), false);
  Image below = f.stack.render(View::degrees(60, 227), false);
  CHECK(rel_l2(f.stack.render(v, false), mirror(exact_below)) == Approx(rel_l2(below, exact_below)).epsilon(1e-4));
  f.renderer.start(v, f.geometry);
  Image exact = f.renderer.image(f.renderer.levels(), false);
  WARN("θ = 120°: interp vs direct FWVR " << rel_l2(f.stack.render(v, false), exact) << "; direct FWVR vs its own mirror "
                                          << rel_l2(mirror(exact_below), exact) << "; interp at 60° vs direct " << rel_l2(below, exact_below));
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

TEST_CASE("interp: the CLI precomputes, renders from a stack and refuses bad stacks with exit code 3", "[interp][cli]") {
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
  CHECK(run(cli + " render" + vol + " --method interp --dtheta 30 --dphi 30 --native --theta 10 --phi 17 -o " + out) == 0);
  // Mismatched settings, truncated file.
  CHECK(run(cli + " render phantom:shepp-logan:32 --levels 1 --method interp --stack " + stack + " --theta 10 --phi 17 -o " + out) == 3);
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
      WARN("K = " << refine << " " << view_scheme_name(scheme) << " (" << f.stack.info().nodes << " nodes): rel L2 vs direct FWVR, θ = 90°: "
                  << equator << ", θ = 0: " << pole0 << "; mid-cell θ = 90° − Δθ/2: " << equator_mid << ", θ = Δθ/2: " << pole_mid);
      if (refine >= 2 && scheme != ViewScheme::aligned) {
        CHECK(pole0 <= equator);
        CHECK(pole_mid <= equator_mid);
      }
    }
  }
}
