// SpectrumOptions::taper_planes: the raised-cosine continuation of a volume's cut faces.
// A slab that is non-zero on its z faces (cut by its own box), against voxel sums.
#include <catch2/catch.hpp>

#include <cmath>

#include "fwvr/metrics.hpp"
#include "fwvr/render.hpp"
#include "pipeline/taper.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

constexpr double kPi = 3.14159265358979323846;

// sin² bump over n voxels, exactly 0 on the first and last.
double bump(std::size_t i, std::size_t n) {
  if (i == 0 || i + 1 == n) return 0.0;
  const double b = std::sin(kPi * double(i) / double(n - 1));
  return b * b;
}

// Odd sizes: voxel centres fall on the pixel centres of odd images at Δ = s. Smooth and 0
// on the x and y faces; along z constant (both z faces cut), rising from 0 (only the last
// z face cut), or a bump (no face cut).
enum class Cut { none, last, both };
Volume slab(Cut cut) {
  Volume v;
  v.dims = {23, 23, 21};
  v.source = "slab";
  v.voxels.resize(v.count());
  for (std::size_t k = 0; k < v.dims[2]; ++k) {
    const double rise = std::sin(kPi / 2 * double(k) / double(v.dims[2] - 1));
    const double z = cut == Cut::both ? 1.0 : cut == Cut::last ? rise * rise : bump(k, v.dims[2]);
    for (std::size_t j = 0; j < v.dims[1]; ++j)
      for (std::size_t i = 0; i < v.dims[0]; ++i) v.at(i, j, k) = float(bump(i, v.dims[0]) * bump(j, v.dims[1]) * z);
  }
  return v;
}
Volume cut_slab() { return slab(Cut::both); }

// Smallest pixel of `img` (0 if none is negative) strictly inside |u| < half_u, |v| < half_v.
// θ = 90°, φ = 0 on rows through every voxel centre along -z and `extra` rows beyond each
// face: the voxel sums along x, 0 beyond the box.
Image lateral_sums(const Volume& v, const ImageGeometry& g) {
  Image ref(g.width, g.height);
  for (int r = 0; r < g.height; ++r) {
    const long k = long(v.dims[2] - 1) / 2 - long(r - (g.height - 1) / 2);  // z = -row offset
    if (k < 0 || k >= long(v.dims[2])) continue;
    for (std::size_t c = 0; c < v.dims[1]; ++c) {
      double s = 0;
      for (std::size_t i = 0; i < v.dims[0]; ++i) s += v.at(i, c, std::size_t(k));
      ref.at(r, int(c)) = float(s);
    }
  }
  return ref;
}

double min_inside(const Image& img, const ImageGeometry& g, double half_u, double half_v) {
  double m = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c)
      if (std::fabs(g.column_offset(c)) < half_u && std::fabs(g.row_offset(r)) < half_v)
        m = std::min(m, double(img.at(r, c)));
  return m;
}

}  // namespace

TEST_CASE("the taper continues only cut faces, with weights (1 + cos(pi m/(N+1)))/2", "[taper]") {
  const Volume v = cut_slab();
  const int n = 6;
  const detail::TaperedVolume t = detail::taper_cut_faces(v, n);
  CHECK(t.lo == std::array<std::size_t, 3>{0, 0, std::size_t(n)});
  CHECK(t.hi == std::array<std::size_t, 3>{0, 0, std::size_t(n)});
  REQUIRE(t.volume.dims == std::array<std::size_t, 3>{23, 23, 21 + 2 * std::size_t(n)});
  double weights = 0;
  for (int m = 1; m <= n; ++m) {
    const double w = 0.5 * (1 + std::cos(kPi * m / (n + 1)));
    weights += w;
    CHECK(t.volume.at(7, 11, std::size_t(n - m)) == Approx(v.at(7, 11, 0) * w).epsilon(1e-6));
    CHECK(t.volume.at(7, 11, std::size_t(n + 21 - 1 + m)) == Approx(v.at(7, 11, 20) * w).epsilon(1e-6));
  }
  CHECK(weights == Approx(n / 2.0).epsilon(1e-12));  // Σ cos(π m/(N+1)) = 0 by symmetry
  CHECK(t.volume.at(3, 4, std::size_t(n) + 5) == v.at(3, 4, 5));
  CHECK_THROWS_AS(detail::taper_cut_faces(v, -1), Error);
  CHECK_THROWS_AS(detail::taper_cut_faces(v, detail::kMaxTaperPlanes + 1), Error);
}

TEST_CASE("a volume with no cut face renders bit-identically with the taper on", "[taper]") {
  const Volume v = slab(Cut::none);
  CHECK_FALSE(detail::taper_cut_faces(v, 8).any());
  SpectrumOptions off, on;
  on.taper_planes = 8;
  FvrRenderer a(test::device(), v, off, FftBackend::fftw), b(test::device(), v, on, FftBackend::fftw);
  const View view = View::degrees(100, 90);
  CHECK(a.render(view, a.default_geometry()).pixels == b.render(view, a.default_geometry()).pixels);
}

TEST_CASE("the taper adds b·s·N/2 along the cut axis, keeps rays that miss it and damps the ringing", "[taper]") {
  const Volume v = cut_slab();
  const int n = 8;
  const std::size_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
  // es8 at pad 1.0: axis views match voxel sums to ≈ 1e-7 (test_fvr_ct's bound 1e-5 holds
  // with margin), so what is left is the taper's own effect.
  SpectrumOptions off, on;
  off.kernel = on.kernel = SpectrumKernel::es8;
  off.pad = on.pad = 1.0;
  on.taper_planes = n;
  FvrRenderer a(test::device(), v, off, FftBackend::fftw), b(test::device(), v, on, FftBackend::fftw);
  const double tol = 1e-5;

  SECTION("theta = 0: the voxel sum along z plus (N/2)·(b_first + b_last)") {
    const ImageGeometry g{int(ny), int(nx), 1.0};
    Image ref_off(g.width, g.height), ref_on(g.width, g.height);
    for (std::size_t r = 0; r < nx; ++r)
      for (std::size_t c = 0; c < ny; ++c) {
        double s = 0;
        for (std::size_t k = 0; k < nz; ++k) s += v.at(r, c, k);
        ref_off.at(int(r), int(c)) = float(s);
        ref_on.at(int(r), int(c)) = float(s + n / 2.0 * (v.at(r, c, 0) + v.at(r, c, nz - 1)));
      }
    CHECK(rel_l2(a.render(View::degrees(0, 0), g), ref_off) <= tol);
    CHECK(rel_l2(b.render(View::degrees(0, 0), g), ref_on) <= tol);
  }
  SECTION("theta = 90: rays perpendicular to z never cross the taper; its planes' rays stay 0") {
    // Rows step along -z through every voxel centre and N + 2 rows beyond each face.
    const ImageGeometry g{int(ny), int(nz) + 2 * (n + 2), 1.0};
    const Image ref = lateral_sums(v, g);
    const Image img = b.render(View::degrees(90, 0), g);
    CHECK(rel_l2(img, ref) <= tol);
    CHECK(rel_l2(a.render(View::degrees(90, 0), g), ref) <= tol);
    for (int r = 0; r < g.height; ++r)
      if (std::fabs(g.row_offset(r)) > nz / 2.0 + 1e-3)
        for (int c = 0; c < g.width; ++c) CHECK(img.at(r, c) == 0.0f);
  }
  SECTION("oblique views: the undershoot inside the shadow shrinks at least tenfold") {
    // The model is the band-limited interpolant of the samples; its undershoot at a cut is
    // the Gibbs ringing of the jump's spectrum truncated at the band edge. The taper replaces
    // the jump by the jump convolved with the raised cosine's derivative over L = N + 1 planes,
    // whose transform is |H(k)| = |cos(π k L)| / |4 k² L² − 1| (k in cycles per voxel): over
    // the outer half of the band, k ∈ [1/4, 1/2], |H| ≤ 1/(L²/4 − 1) = 1/19.25 for N = 8.
    // Tenfold leaves a factor 2 for the inner half of the band, which that bound does not
    // cover. Views where the untapered ringing stands ≥ 1e-5 of the peak above es8's
    // interpolation error (≈ 1e-8), so the ratio measures the ringing.
    for (double theta : {100.0, 135.0}) {
      const View view = View::degrees(theta, 90);
      const ImageGeometry g = a.default_geometry();
      const Image x = a.render(view, g), y = b.render(view, g);
      const double peak = test::max_abs(x);
      // The box's shadow at φ = 90°: |u| < nx/2 and |v| < (ny/2)|cos θ| + (nz/2) sin θ.
      const double st = std::sin(theta * kPi / 180), ct = std::fabs(std::cos(theta * kPi / 180));
      const double half_v = ny / 2.0 * ct + nz / 2.0 * st;
      const double lo_off = min_inside(x, g, nx / 2.0, half_v), lo_on = min_inside(y, g, nx / 2.0, half_v);
      INFO("theta " << theta << ": min/peak off " << lo_off / peak << ", on " << lo_on / peak);
      CHECK(lo_off <= -1e-5 * peak);
      CHECK(std::fabs(lo_on) <= std::fabs(lo_off) / 10);
    }
  }
}

TEST_CASE("a taper of one face keeps the volume in place, cropped or not", "[taper]") {
  // Only the last z plane is cut: the tapered box grows on one side, and its centre moves
  // by N·s/2, which the spectrum's phase ramp must undo (else every lateral row shifts).
  const Volume v = slab(Cut::last);
  const int n = 8;
  const detail::TaperedVolume t = detail::taper_cut_faces(v, n);
  REQUIRE(t.lo == std::array<std::size_t, 3>{0, 0, 0});
  REQUIRE(t.hi == std::array<std::size_t, 3>{0, 0, std::size_t(n)});
  const ImageGeometry g{int(v.dims[1]), int(v.dims[2]) + 2 * (n + 2), 1.0};
  const Image ref = lateral_sums(v, g);
  for (bool crop : {false, true}) {
    SpectrumOptions o;  // es8 at pad 1.0: the 1e-5 of the axis-view tests above
    o.kernel = SpectrumKernel::es8;
    o.pad = 1.0;
    o.taper_planes = n;
    o.crop = crop;  // drops the zero x and y faces: a second offset of the box centre
    FvrRenderer r(test::device(), v, o, FftBackend::fftw);
    INFO("crop " << crop);
    CHECK(rel_l2(r.render(View::degrees(90, 0), g), ref) <= 1e-5);
  }
}
