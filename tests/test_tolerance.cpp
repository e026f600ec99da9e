// The accuracy planner's contract: a render planned for SpectrumOptions::tolerance ε meets
// it. Volumes from smooth to all-Nyquist (smooth and sharp Gaussian blobs, Shepp–Logan,
// uniform white noise, both CT heads), odd and even sizes, spacings 1:1:1 to 1:1:4, ε from
// 1e-2 to 1e-6, several views each; the measured relative L2 error must be ≤ ε in at least
// 99 % of the (volume, view, ε) cases and ≤ 2ε in all of them. References, all independent
// of the planner: analytic projections of band-limited phantoms (any view); voxel sums for
// axis views (exact for the sampled volume; band-limited between the samples along z, as in
// test_fvr_ct); for oblique views of the rest, es8 at pad 1.0 where the model puts that
// setting 100× below ε.
#include <catch2/catch.hpp>

#include <cmath>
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

// A CT head averaged over 2×2×`fz` voxels: the real anatomy and its cut faces (the neck
// ends in the last slice) at a fraction of the cost. The lateral reference needs sz ≥ sy
// (the slice grid then resolves the z band), hence fz = 2 for the InVesalius head.
Volume half_head(const char* file, std::size_t fz) {
  Volume full = load_volume_file(test::data_file(file));
  apply_value_mapping(full, ValueMapping{});
  Volume v;
  v.dims = {full.dims[0] / 2, full.dims[1] / 2, full.dims[2] / fz};
  v.spacing = {full.spacing[0] * 2, full.spacing[1] * 2, full.spacing[2] * double(fz)};
  v.voxels.assign(v.count(), 0.0f);
  for (std::size_t k = 0; k < v.dims[2]; ++k)
    for (std::size_t j = 0; j < v.dims[1]; ++j)
      for (std::size_t i = 0; i < v.dims[0]; ++i) {
        float s = 0;
        for (std::size_t c = 0; c < fz; ++c)
          for (int b = 0; b < 2; ++b)
            for (int a = 0; a < 2; ++a) s += full.at(2 * i + a, 2 * j + b, fz * k + c);
        v.voxels[i + v.dims[0] * (j + v.dims[1] * k)] = s / float(4 * fz);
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
  if (test::have_data()) {
    sampled("CThead, 2x2x1 averaged", half_head("ct_head_cthead_stanford_256x256x113_uint16le.nhdr", 1));
    sampled("InVesalius head, 2x2x2 averaged", half_head("ct_head_invesalius_0051_256x256x108_int16le.nhdr", 2));
  }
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

}  // namespace

TEST_CASE("renders planned for a tolerance meet it on volumes from smooth to white noise", "[tolerance]") {
  const double tolerances[] = {1e-2, 1e-3, 1e-4, 1e-5, 1e-6};
  const View oblique[] = {View::degrees(37, 21), View::degrees(71, 133), View::degrees(12, 250)};
  int total = 0, within = 0, within2 = 0;
  std::ostringstream worst;
  double worst_ratio = 0;
  auto record = [&](const std::string& what, double eps, double e) {
    ++total;
    within += e <= eps;
    within2 += e <= 2 * eps;
    if (e / eps > worst_ratio) {
      worst_ratio = e / eps;
      worst.str("");
      worst << what << " eps " << eps << ": " << e;
    }
    if (e > eps) WARN(what << " eps " << eps << ": measured " << e << " > eps");
  };
  for (Case& c : cases()) {
    const Volume& v = c.volume;
    SpectrumOptions ref_options;
    ref_options.kernel = SpectrumKernel::es8;
    ref_options.pad = 1.0;
    const ImageGeometry dg = default_image_geometry(v.dims, v.spacing);
    // The sampled references, made once per volume.
    std::unique_ptr<FvrRenderer> ref;
    double ref_error = 0;
    std::vector<Image> oblique_ref;
    std::pair<ImageGeometry, Image> axial, lateral;
    if (!c.analytic) {
      ref = std::make_unique<FvrRenderer>(test::device(), v, ref_options);
      ref_error = plan_accuracy(v, ref_options, dg, test::device().info()).predicted_error;
      for (const View& w : oblique) oblique_ref.push_back(ref->render(w, dg));
      axial = axial_sums(v);
      lateral = lateral_sums(v, *ref);
    }
    for (double eps : tolerances) {
      SpectrumOptions o;
      o.tolerance = eps;
      o.plan_kernel = o.plan_pad = true;
      const AccuracyPlan plan = plan_accuracy(v, o, dg, test::device().info());
      REQUIRE(plan.problem.empty());
      REQUIRE(plan.meets);
      FvrRenderer fvr(test::device(), v, plan.options);
      const std::string what = c.name + " (" + spectrum_kernel_name(plan.options.kernel) + ", padded " +
                               std::to_string(plan.padded[0]) + "x" + std::to_string(plan.padded[1]) + "x" +
                               std::to_string(plan.padded[2]) + ")";
      if (c.analytic) {
        for (const View& w : {oblique[0], oblique[1], oblique[2], View::degrees(90, 0)})
          record(what + " analytic", eps, rel_l2(fvr.render(w, dg), c.phantom.project(w, dg)));
        continue;
      }
      record(what + " theta 0 vs voxel sums", eps, rel_l2(fvr.render(View::degrees(0, 0), axial.first), axial.second));
      record(what + " theta 90 vs voxel sums", eps,
             rel_l2(fvr.render(View::degrees(90, 0), lateral.first), lateral.second));
      if (ref_error * 100 <= eps)
        for (std::size_t i = 0; i < oblique_ref.size(); ++i)
          record(what + " oblique vs es8 pad 1", eps, rel_l2(fvr.render(oblique[i], dg), oblique_ref[i]));
    }
  }
  WARN(total << " cases: " << within << " within eps, " << within2 << " within 2 eps; worst " << worst.str());
  CHECK(total >= 100);
  CHECK(within >= 0.99 * total);
  CHECK(within2 == total);
}

TEST_CASE("a tolerance out of range is a usage error; one out of reach names the best error", "[tolerance]") {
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
