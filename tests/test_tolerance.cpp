// The accuracy planner's contract: a render planned for SpectrumOptions::tolerance ε meets
// it. Volumes from smooth to all-Nyquist (smooth and sharp Gaussian blobs, Shepp–Logan,
// uniform white noise, both CT heads averaged to ≤ 64³), odd and even sizes, spacings 1:1:1
// to 1:1:4, ε from 1e-2 to 1e-6, several views each; the measured relative L2 error must be
// ≤ ε in at least 99 % of the (volume, view, ε) cases and ≤ 2ε in all of them. References,
// all independent of the planner and of the FVR path (no FFT, slice kernel or deapodisation
// of the library):
//   - analytic projections of band-limited phantoms (any view);
//   - voxel sums for axis views (exact for the sampled volume; band-limited between the
//     samples along z, as in test_fvr_ct);
//   - for oblique views of sampled volumes, the image the band-limited model defines,
//     summed by brute force (model_image below): the volume's DTFT evaluated directly at
//     every point of the slice grid, then an exact inverse DFT onto the pixels.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>

#include "fwvr/accuracy.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "fwvr/values.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Case {
  std::string name;
  Volume volume;
  bool analytic = false;  // phantom is band-limited: its exact projection is the reference
  Phantom phantom;
};

// Blobs with σ ≥ `min_sigma` world units, pulled 6σ inside the smallest face.
Phantom blobs(double extent, unsigned seed, double min_sigma, double max_sigma) {
  Phantom p = gaussians_phantom(extent, seed);
  for (auto& g : p.gaussians) {
    g.sigma = std::clamp(g.sigma, min_sigma, max_sigma);
    for (double& c : g.centre) c = std::clamp(c, -extent / 2 + 6 * g.sigma, extent / 2 - 6 * g.sigma);
  }
  return p;
}

Volume noise(std::array<std::size_t, 3> dims, std::array<double, 3> spacing, unsigned seed) {
  Volume v;
  v.dims = dims;
  v.spacing = spacing;
  v.voxels.resize(v.count());
  std::mt19937 rng(seed);
  for (float& x : v.voxels) x = float((rng() >> 8) / 16777216.0);  // uniform [0, 1): all energy to Nyquist
  return v;
}

// A CT head averaged over 4×4×`fz` voxels (≤ 64³): the real anatomy and its cut faces (the
// neck ends in the last slice) at a size where the brute-force model image stays cheap. The
// lateral reference needs sz ≥ sy (the slice grid then resolves the z band), hence fz = 3
// for the InVesalius head (0.96 mm pixels, 1.5 mm slices).
Volume averaged_head(const char* file, std::size_t fxy, std::size_t fz) {
  Volume full = load_volume_file(test::data_file(file));
  apply_value_mapping(full, ValueMapping{});
  Volume v;
  v.dims = {full.dims[0] / fxy, full.dims[1] / fxy, full.dims[2] / fz};
  v.spacing = {full.spacing[0] * double(fxy), full.spacing[1] * double(fxy), full.spacing[2] * double(fz)};
  v.voxels.assign(v.count(), 0.0f);
  for (std::size_t k = 0; k < v.dims[2]; ++k)
    for (std::size_t j = 0; j < v.dims[1]; ++j)
      for (std::size_t i = 0; i < v.dims[0]; ++i) {
        double s = 0;
        for (std::size_t c = 0; c < fz; ++c)
          for (std::size_t b = 0; b < fxy; ++b)
            for (std::size_t a = 0; a < fxy; ++a) s += full.at(fxy * i + a, fxy * j + b, fz * k + c);
        v.voxels[i + v.dims[0] * (j + v.dims[1] * k)] = float(s / double(fxy * fxy * fz));
      }
  v.source = file;
  return v;
}

std::vector<Case> cases() {
  std::vector<Case> out;
  auto analytic = [&](std::string name, std::array<std::size_t, 3> dims, std::array<double, 3> spacing, unsigned seed) {
    double extent = 1e9, coarse = 0;
    for (int a = 0; a < 3; ++a) {
      extent = std::min(extent, double(dims[a]) * spacing[a]);
      coarse = std::max(coarse, spacing[a]);
    }
    // σ ≥ 2.5 samples of the coarsest axis: the sampled blobs alias by e^{-π²·2.5²/2} ≈ 4e-14.
    Case c{name, {}, true, blobs(extent - 1, seed, 2.5 * coarse, 1e9)};
    c.volume = sample_phantom(c.phantom, dims, spacing);
    out.push_back(std::move(c));
  };
  analytic("smooth blobs 40x36x33 1:1:1", {40, 36, 33}, {1, 1, 1}, 11);
  analytic("smooth blobs 84x80x35 1:1:2.5", {84, 80, 35}, {1, 1, 2.5}, 12);
  auto sampled = [&](std::string name, Volume v) {
    v.source = name;
    out.push_back(Case{name, std::move(v), false, {}});
  };
  sampled("sharp blobs 37x32x29 1:1:1", sample_phantom(blobs(28, 13, 0.7, 1.2), {37, 32, 29}, {1, 1, 1}));
  sampled("sharp blobs 36x30x10 1:1:4", sample_phantom(blobs(30, 14, 1.0, 1.5), {36, 30, 10}, {1, 1, 4}));
  {
    Phantom p;
    Volume v;
    parse_phantom_spec("phantom:shepp-logan:36", p, v);
    sampled("Shepp-Logan 36^3", std::move(v));
  }
  sampled("white noise 31x34x27 1:1:1", noise({31, 34, 27}, {1, 1, 1}, 5));
  sampled("white noise 28x24x13 1:1:4", noise({28, 24, 13}, {1, 1, 4}, 6));
  return out;
}

// The real heads (the caller skips when the data is absent).
std::vector<Case> head_cases() {
  std::vector<Case> out;
  out.push_back(Case{"CThead, 4x4x2 averaged (64x64x56)",
                     averaged_head("ct_head_cthead_stanford_256x256x113_uint16le.nhdr", 4, 2),
                     false,
                     {}});
  out.push_back(Case{"InVesalius head, 4x4x3 averaged (64x64x36)",
                     averaged_head("ct_head_invesalius_0051_256x256x108_int16le.nhdr", 4, 3),
                     false,
                     {}});
  return out;
}

// θ = 0: rays along +z through voxel centres (u = +y columns, v = +x rows, Δ = sx = sy).
std::pair<ImageGeometry, Image> axial_sums(const Volume& v) {
  ImageGeometry g{int(v.dims[1]), int(v.dims[0]), v.spacing[0]};
  Image ref(g.width, g.height);
  for (std::size_t k = 0; k < v.dims[2]; ++k)
    for (std::size_t r = 0; r < v.dims[0]; ++r)
      for (std::size_t c = 0; c < v.dims[1]; ++c) ref.at(int(r), int(c)) += float(v.at(r, c, k) * v.spacing[2]);
  return {g, ref};
}

// θ = 90°, φ = 0: rays along +x (u = +y columns on voxel centres, v = −z rows): the x-sums,
// band-limited along z on the slice grid's frequencies (test_fvr_ct derives the kernel),
// on rows inside the box's extent. Needs sz ≥ sy, so the slice grid covers the z band.
std::pair<ImageGeometry, Image> lateral_sums(const Volume& v, FvrRenderer& any) {
  const double dz = v.spacing[2], delta = v.spacing[1];
  REQUIRE(dz >= delta);
  const std::size_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
  const int height = 2 * int(std::floor(double(nz) * dz / (2 * delta) + 1e-9)) + 1;
  ImageGeometry g{int(ny), height, delta};
  std::vector<double> sums(nz * ny, 0.0);
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) sums[k * ny + j] += v.at(i, j, k) * v.spacing[0];
  const double dw = any.plan_info(g).frequency_step, band = 1.0 / (2.0 * dz);
  const int mmax = int(std::floor(band / dw + 1e-4));
  std::vector<double> ref(std::size_t(height) * ny, 0.0);
  for (int r = 0; r < height; ++r) {
    const double z = -(r - (height - 1) / 2.0) * delta;
    for (std::size_t k = 0; k < nz; ++k) {
      const double t = z - v.world(2, double(k));
      double kernel = 0;
      for (int m = -mmax; m <= mmax; ++m) {
        const double weight = std::fabs(std::fabs(m * dw) - band) < 1e-4 * dw ? 0.5 : 1.0;
        kernel += weight * std::cos(2 * kPi * m * dw * t);
      }
      kernel *= dz * dw;
      for (std::size_t j = 0; j < ny; ++j) ref[std::size_t(r) * ny + j] += sums[k * ny + j] * kernel;
    }
  }
  Image img(g.width, g.height);
  for (std::size_t i = 0; i < ref.size(); ++i) img.pixels[i] = float(ref[i]);
  return {g, img};
}

// The image the band-limited model defines for a sampled volume, by brute force. FVR's image
// is the inverse DFT of the central plane of the volume's DTFT, G(ω) = Σ_p V(p) e^{-2πi ω·p}
// (p the voxel positions), sampled on the slice grid ω = δω(m u + n v), |m|, |n| ≤ M/2 (both
// signs on the Nyquist row and column, as the slice kernel sums them), weighted by the
// volume's band (1 inside |ω_a| < 1/(2 s_a), ½ on its edge, 0 beyond) and by δω²·sx·sy·sz,
// with pixel (r, c) the ray at ((c − (W−1)/2)Δ, (r − (H−1)/2)Δ) in (u, v):
//   I(r, c) = Re Σ_{m,n} T(m, n) e^{2πi [m (c − (W−1)/2) + n (r − (H−1)/2)] / M}.
// G is summed directly over the voxels at every grid point (half of them: G(−ω) = conj G(ω)),
// and the inverse DFT is the plain separable double sum: no FFT, interpolation kernel or
// deapodisation, so the FVR path's own errors (aliasing, kernel, float rounding) are what a
// comparison measures. Rays that miss the volume's box (extent N·s) integrate nothing, and
// the renderer clears those pixels (mask_shadow): so does the reference, by a slab test of
// each pixel's ray. Pixels whose ray grazes the box within 1e-6 of its size could fairly go
// either way: `ambiguous` marks them, and the comparison leaves them out. Cost: (M+1)²/2·N³
// complex products, ~1e9 for a 64³ head (a few seconds on one core).
struct ModelImage {
  Image image;
  std::vector<char> ambiguous;
};

ModelImage model_image(const Volume& vol, const View& view, const ImageGeometry& g, int M) {
  const double dw = 1.0 / (M * g.pixel);
  const Vec3 u = view.u(), v = view.v();
  const int h = M / 2, nx = int(vol.dims[0]), ny = int(vol.dims[1]), nz = int(vol.dims[2]);
  const double scale = dw * dw * vol.spacing[0] * vol.spacing[1] * vol.spacing[2];
  std::vector<double> pos[3];
  for (int a = 0; a < 3; ++a)
    for (std::size_t i = 0; i < vol.dims[a]; ++i) pos[a].push_back(vol.world(a, double(i)));
  std::vector<double> voxels(vol.voxels.begin(), vol.voxels.end());
  // T(m, n) for n = 0..h, m = −h..h; T(−m, −n) = conj T(m, n).
  const int cols = 2 * h + 1;
  std::vector<std::complex<double>> T(std::size_t(cols) * cols);
  auto at = [&](int m, int n) -> std::complex<double>& { return T[std::size_t(n + h) * cols + std::size_t(m + h)]; };
#pragma omp parallel for schedule(dynamic, 1)
  for (int idx = 0; idx < cols * (h + 1); ++idx) {
    const int m = idx % cols - h, n = idx / cols;
    double band = 1;
    std::array<double, 3> w{};
    for (int a = 0; a < 3; ++a) {
      w[a] = dw * (m * u[a] + n * v[a]);
      const double d = std::fabs(w[a]) * vol.spacing[a] - 0.5;  // cycles per sample past the band edge
      band *= d > 1e-9 ? 0.0 : (d > -1e-9 ? 0.5 : 1.0);
    }
    std::complex<double> total = 0;
    if (band != 0) {
      std::vector<double> cx(nx), sx(nx);
      std::vector<std::complex<double>> ey(ny), ez(nz);
      for (int i = 0; i < nx; ++i)
        cx[i] = std::cos(2 * kPi * w[0] * pos[0][i]), sx[i] = -std::sin(2 * kPi * w[0] * pos[0][i]);
      for (int j = 0; j < ny; ++j) ey[j] = std::polar(1.0, -2 * kPi * w[1] * pos[1][j]);
      for (int k = 0; k < nz; ++k) ez[k] = std::polar(1.0, -2 * kPi * w[2] * pos[2][k]);
      for (int k = 0; k < nz; ++k) {
        std::complex<double> plane = 0;
        for (int j = 0; j < ny; ++j) {
          const double* row = voxels.data() + std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * k);
          double re = 0, im = 0;
          for (int i = 0; i < nx; ++i) re += row[i] * cx[i], im += row[i] * sx[i];
          plane += std::complex<double>(re, im) * ey[j];
        }
        total += plane * ez[k];
      }
    }
    at(m, n) = band * scale * total;
  }
  for (int n = 1; n <= h; ++n)
    for (int m = -h; m <= h; ++m) at(-m, -n) = std::conj(at(m, n));
  // The inverse DFT: over m for each column c, then over n for each row r.
  const double cw = (g.width - 1) / 2.0, ch = (g.height - 1) / 2.0;
  std::vector<std::complex<double>> U(std::size_t(cols) * g.width);
  for (int n = -h; n <= h; ++n)
    for (int c = 0; c < g.width; ++c) {
      std::complex<double> sum = 0;
      for (int m = -h; m <= h; ++m) sum += at(m, n) * std::polar(1.0, 2 * kPi * m * (c - cw) / M);
      U[std::size_t(n + h) * g.width + c] = sum;
    }
  ModelImage out{Image(g.width, g.height), std::vector<char>(std::size_t(g.width) * g.height, 0)};
  const double half[3] = {nx * vol.spacing[0] / 2, ny * vol.spacing[1] / 2, nz * vol.spacing[2] / 2};
  const double size = 2 * std::max({half[0], half[1], half[2]});
  const Vec3 d = view.direction();
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      double sum = 0;
      for (int n = -h; n <= h; ++n)
        sum += (U[std::size_t(n + h) * g.width + c] * std::polar(1.0, 2 * kPi * n * (r - ch) / M)).real();
      // The ray x + t·d: inside the box while every axis's slab holds it.
      const double xu = (c - cw) * g.pixel, xv = (r - ch) * g.pixel;
      double enter = -1e300, leave = 1e300, margin = 1e300;
      for (int a = 0; a < 3; ++a) {
        const double x = xu * u[a] + xv * v[a];
        if (std::fabs(d[a]) < 1e-12) {
          margin = std::min(margin, half[a] - std::fabs(x));
        } else {
          const double t0 = (-half[a] - x) / d[a], t1 = (half[a] - x) / d[a];
          enter = std::max(enter, std::min(t0, t1));
          leave = std::min(leave, std::max(t0, t1));
        }
      }
      margin = std::min(margin, leave - enter);
      const std::size_t i = std::size_t(r) * g.width + c;
      out.image.pixels[i] = margin > 0 ? float(sum) : 0.0f;
      out.ambiguous[i] = std::fabs(margin) < 1e-6 * size;
    }
  return out;
}

// Relative L2 error of `got` against the model image, the ambiguous pixels left out.
double rel_l2_model(const Image& got, const ModelImage& ref) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < got.pixels.size(); ++i) {
    if (ref.ambiguous[i]) continue;
    const double d = double(got.pixels[i]) - ref.image.pixels[i];
    num += d * d;
    den += double(ref.image.pixels[i]) * ref.image.pixels[i];
  }
  return std::sqrt(num / den);
}

struct Tally {
  int total = 0, within = 0, within2 = 0;
  int unreachable = 0;     // (volume, ε) the planner reports out of reach: no render, no case
  int accepted_unmet = 0;  // plans without a problem whose predicted error exceeds ε
  double worst_ratio = 0;
  std::string worst;
  void record(const std::string& what, double eps, double e) {
    ++total;
    within += e <= eps;
    within2 += e <= 2 * eps;
    if (e / eps > worst_ratio) {
      worst_ratio = e / eps;
      std::ostringstream w;
      w << what << " eps " << eps << ": " << e;
      worst = w.str();
    }
    if (e > eps) WARN(what << " eps " << eps << ": measured " << e << " > eps");
    // FWVR_TOLERANCE_REPORT=1: every case (the README's accuracy figures come from here).
    if (std::getenv("FWVR_TOLERANCE_REPORT")) std::printf("[tolerance] %s eps %g: %.3g\n", what.c_str(), eps, e);
  }
};

const double kTolerances[] = {1e-2, 1e-3, 1e-4, 1e-5, 1e-6};
const View kOblique[] = {View::degrees(37, 21), View::degrees(71, 133), View::degrees(12, 250)};

// Every case at every tolerance: planned, rendered, compared with its references.
void check_cases(std::vector<Case>& all, Tally& tally) {
  for (Case& c : all) {
    const Volume& v = c.volume;
    const ImageGeometry dg = default_image_geometry(v.dims, v.spacing);
    // The sampled references, made once per volume (the slice grid M is the renderers' own:
    // it follows from the volume's extent and the image, not from the planned setting).
    std::vector<ModelImage> oblique_ref;
    std::pair<ImageGeometry, Image> axial, lateral;
    if (!c.analytic) {
      FvrRenderer any(test::device(), v, SpectrumOptions{});
      const int M = int(std::lround(1.0 / (any.plan_info(dg).frequency_step * dg.pixel)));
      for (const View& w : kOblique) oblique_ref.push_back(model_image(v, w, dg, M));
      axial = axial_sums(v);
      lateral = lateral_sums(v, any);
    }
    for (double eps : kTolerances) {
      SpectrumOptions o;
      o.tolerance = eps;
      o.plan_kernel = o.plan_pad = true;
      const AccuracyPlan plan = plan_accuracy(v, o, dg, test::device().info());
      INFO(c.name << " eps " << eps << ": " << plan.problem);
      if (!plan.problem.empty()) {
        // Out of reach by the planner's own account (float32 rounding): it must say so (the
        // renderer refuses, the CLI exits 3) and name a best error above ε.
        CHECK_FALSE(plan.meets);
        CHECK(plan.best_error > eps);
        CHECK(plan.problem.find("best reachable predicted error") != std::string::npos);
        CHECK_THROWS_AS(FvrRenderer(test::device(), v, o), Error);
        ++tally.unreachable;
        continue;
      }
      // A plan the renderer accepts is held to ε, whatever its own prediction says.
      if (!plan.meets) {
        ++tally.accepted_unmet;
        WARN(c.name << " eps " << eps << ": planned and rendered, but predicted " << plan.predicted_error << " > eps");
      }
      FvrRenderer fvr(test::device(), v, plan.options);
      const std::string what = c.name + " (" + spectrum_kernel_name(plan.options.kernel) + ", padded " +
                               std::to_string(plan.padded[0]) + "x" + std::to_string(plan.padded[1]) + "x" +
                               std::to_string(plan.padded[2]) + ")";
      if (c.analytic) {
        for (const View& w : {kOblique[0], kOblique[1], kOblique[2], View::degrees(90, 0)})
          tally.record(what + " analytic", eps, rel_l2(fvr.render(w, dg), c.phantom.project(w, dg)));
        continue;
      }
      tally.record(what + " theta 0 vs voxel sums", eps,
                   rel_l2(fvr.render(View::degrees(0, 0), axial.first), axial.second));
      tally.record(what + " theta 90 vs voxel sums", eps,
                   rel_l2(fvr.render(View::degrees(90, 0), lateral.first), lateral.second));
      for (std::size_t i = 0; i < oblique_ref.size(); ++i)
        tally.record(what + " oblique vs the model's DTFT + inverse DFT", eps,
                     rel_l2_model(fvr.render(kOblique[i], dg), oblique_ref[i]));
    }
  }
}

}  // namespace

TEST_CASE("renders planned for a tolerance meet it on volumes from smooth to white noise", "[tolerance]") {
  // 2 analytic volumes × 5 ε × 4 views + 5 sampled volumes × 5 ε × (2 axis + 3 oblique) views.
  std::vector<Case> all = cases();
  Tally t;
  check_cases(all, t);
  WARN(t.total << " cases: " << t.within << " within eps, " << t.within2 << " within 2 eps; worst " << t.worst);
  CHECK(t.unreachable == 0);
  CHECK(t.total == 165);
  CHECK(t.within >= 0.99 * t.total);
  CHECK(t.within2 == t.total);
}

TEST_CASE("renders planned for a tolerance meet it on the real CT heads", "[tolerance][ct]") {
  if (!test::have_data()) FWVR_SKIP(test::no_data_reason());
  // 2 heads × 5 ε × (2 axis + 3 oblique) views, every one counted.
  std::vector<Case> heads = head_cases();
  Tally t;
  check_cases(heads, t);
  WARN(t.total << " cases: " << t.within << " within eps, " << t.within2 << " within 2 eps; worst " << t.worst);
  CHECK(t.unreachable == 0);
  CHECK(t.total == 50);
  CHECK(t.within >= 0.99 * t.total);
  CHECK(t.within2 == t.total);
}

TEST_CASE("a tolerance out of range is a usage error, one out of reach names the best error", "[tolerance]") {
  Phantom p;
  Volume v;
  REQUIRE(parse_phantom_spec("phantom:gaussians:24", p, v));
  for (double bad : {0.0, -1e-3, 1.0, 2.0, std::nan("")}) {
    SpectrumOptions o;
    o.tolerance = bad;
    o.plan_kernel = o.plan_pad = true;
    try {
      plan_accuracy(v, o, {}, test::device().info());
      FAIL("tolerance " << bad << " accepted");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK(std::string(e.what()).find("SpectrumOptions::tolerance") != std::string::npos);
    }
  }
  // float32 rounding alone is ≈ 5e-7 here: 1e-7 cannot be met by any kernel or padding.
  SpectrumOptions o;
  o.tolerance = 1e-7;
  o.plan_kernel = o.plan_pad = true;
  const AccuracyPlan plan = plan_accuracy(v, o, {}, test::device().info());
  CHECK_FALSE(plan.meets);
  CHECK(plan.best_error > 1e-7);
  CHECK(plan.problem.find("best reachable predicted error") != std::string::npos);
  CHECK_THROWS_AS(FvrRenderer(test::device(), v, o), Error);
  // An explicit setting is kept, and its predicted error reported.
  SpectrumOptions given;
  given.kernel = SpectrumKernel::bspline3;
  given.pad = 0.2;
  const AccuracyPlan fixed = plan_accuracy(v, given, {}, test::device().info());
  CHECK(fixed.problem.empty());
  CHECK(fixed.options.kernel == SpectrumKernel::bspline3);
  CHECK(fixed.predicted_error > 0);
}
