// The spatial-domain ray caster against exact references.
#include <catch2/catch.hpp>

#include <random>

#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/render.hpp"
#include "fwvr/values.hpp"
#include "test_support.hpp"

using namespace fwvr;

TEST_CASE("ray casting a θ = 0 view through voxel centres equals sz·Σ_z V exactly", "[raycast]") {
  // Trilinear samples on a ray through voxel centres follow the piecewise-linear
  // interpolant of the column, whose integral is the trapezoid sum = Σ V·sz (the ramps to
  // zero outside the grid included). With the step sz/2 the sample grid's cells never
  // straddle a kink, so the midpoint rule is exact too: only float rounding remains.
  Volume v;
  v.dims = {20, 17, 11};
  v.spacing = {1.0, 1.0, 1.5};
  v.source = "random";
  v.voxels.resize(v.count());
  std::mt19937 rng(4);
  for (auto& x : v.voxels) x = float(rng() % 1000) / 1000.0f;
  RaycastOptions o;
  o.step = 0.75;
  RayCaster rc(test::device(), v, o);
  ImageGeometry g{int(v.dims[1]), int(v.dims[0]), 1.0};
  Image img = rc.render(View::degrees(0, 0), g);
  Image ref(g.width, g.height);
  for (std::size_t k = 0; k < v.dims[2]; ++k)
    for (std::size_t r = 0; r < v.dims[0]; ++r)
      for (std::size_t c = 0; c < v.dims[1]; ++c) ref.at(int(r), int(c)) += float(v.at(r, c, k) * v.spacing[2]);
  CHECK(rel_l2(img, ref) <= 1e-6);
}

TEST_CASE("ray casting Gaussian blobs approaches their analytic projection", "[raycast]") {
  // σ ≥ 3 voxels: trilinear interpolation errs by ≈ s²/(8σ²)·f ≈ 1.4 % at a blob's peak
  // (less on average); Catmull–Rom is O(s⁴/σ⁴) ≈ 0.1 %. Steps of s/2 add < 1e-4.
  Phantom p = gaussians_phantom(64.0, 3);
  for (auto& gs : p.gaussians) {
    gs.sigma = std::max(gs.sigma, 3.0);
    for (double& c : gs.centre) c = std::clamp(c, -32 + 6 * gs.sigma, 32 - 6 * gs.sigma);
  }
  Volume v = sample_phantom(p, {64, 64, 64}, {1, 1, 1});
  v.source = "gaussians";
  RayCaster linear(test::device(), v, {}), cubic(test::device(), v, {0, true});
  ImageGeometry g{111, 111, 1.0};
  for (View view : {View::degrees(63, 27), View::degrees(121, 300)}) {
    Image exact = p.project(view, g);
    double el = rel_l2(linear.render(view, g), exact), ec = rel_l2(cubic.render(view, g), exact);
    WARN("ray cast vs exact: trilinear " << el << ", Catmull-Rom " << ec);
    CHECK(el <= 1.4e-2);
    CHECK(ec <= 1e-3);
    CHECK(ec < el);
  }
}

TEST_CASE("FVR and the ray caster agree on a real CT head at oblique views", "[raycast][ct]") {
  if (!test::have_data()) FWVR_SKIP(test::no_data_reason());
  Volume v = load_volume_file(test::data_file("ct_head_invesalius_0051_256x256x108_int16le.nhdr"));
  apply_value_mapping(v, ValueMapping{});
  FvrRenderer fvr(test::device(), v, SpectrumOptions{});
  RayCaster rc(test::device(), v, {0, true});
  auto g = fvr.default_geometry();
  for (View view : {View::degrees(60, 30), View::degrees(120, 250)}) {
    double e = rel_l2(rc.render(view, g), fvr.render(view, g));
    WARN("InVesalius head, ray cast (Catmull-Rom) vs FVR (es4, pad 0.2): rel L2 " << e);
    // Two different continuous models of the same samples (band-limited vs cubic
    // convolution) differ at the head's sharp edges; a wrong convention (axis, sign,
    // centring, units) would give O(1).
    CHECK(e <= 3e-2);
  }
}
