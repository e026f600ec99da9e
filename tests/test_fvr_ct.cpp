// Axis-aligned views of the real CT heads against plain voxel sums.
//
// θ = 0 looks along +z with u = +y (columns) and v = +x (rows); with Δ = sx = sy and
// W = Ny, H = Nx every ray passes through voxel centres, so the exact image is
// sz·Σ_k V[k][c][r]. θ = 90°, φ = 0 looks along +x with u = +y, v = −z: columns again hit
// voxel centres, and along z the image is the band-limited (sinc) interpolant of the
// x-sums that FVR represents — computed here explicitly from the slice grid's frequency
// band, so every row has an exact reference; for the CThead (sz = 2 = 2Δ) the even rows
// fall on voxel centres and equal the plain sums.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/render.hpp"
#include "fwvr/values.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

const Volume& head(const std::string& name) {
  static std::map<std::string, Volume> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Volume v = load_volume_file(test::data_file(name.c_str()));
  // The references below are voxel sums in the index frame; the CThead's header flips z
  // (slices top-down), which test_geometry.cpp covers. Here the volume is taken as stored.
  v.has_transform = false;
  apply_value_mapping(v, ValueMapping{});  // the CLI's default: HU → μ for the InVesalius head
  return cache.emplace(name, std::move(v)).first->second;
}

double rel_l2_rows(const Image& a, const Image& b, int first, int step) {
  double num = 0, den = 0;
  for (int r = first; r < a.height; r += step)
    for (int c = 0; c < a.width; ++c) {
      double d = double(a.at(r, c)) - b.at(r, c);
      num += d * d;
      den += double(b.at(r, c)) * b.at(r, c);
    }
  return std::sqrt(num / den);
}

}  // namespace

TEST_CASE("axis-aligned views of the real CT heads equal voxel sums", "[fvr][ct]") {
  if (!test::have_data()) {
    WARN("skipped: " << FWVR_DATA_DIR << " not present");
    return;
  }
  for (const char* name :
       {"ct_head_cthead_stanford_256x256x113_uint16le.nhdr", "ct_head_invesalius_0051_256x256x108_int16le.nhdr"}) {
    const Volume& v = head(name);
    const std::size_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
    REQUIRE(v.spacing[0] == v.spacing[1]);
    // The most accurate setting (es8, 2× oversampling): its aliasing leak is ≈ 2e-5·Σ|V| in
    // the worst case (test_fvr_slice's bound) but ≈ 1e-7 in practice, and float rounding in
    // a 3-D FFT of ~6·10⁷ points adds ≈ 1e-6; 1e-5 leaves a margin for both. (At 50 %
    // padding the leak reaches 1.4e-5 on the InVesalius head: padding, not the sums, limits.)
    SpectrumOptions o;
    o.kernel = SpectrumKernel::es8;
    o.pad = 1.0;
    FvrRenderer fvr(test::device(), v, o);
    const double tol = 1e-5;

    SECTION(std::string(name) + ": θ = 0 equals sz·Σ_z V") {
      ImageGeometry g{int(ny), int(nx), v.spacing[0]};
      Image img = fvr.render(View::degrees(0, 0), g);
      Image ref(g.width, g.height);
      for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t r = 0; r < nx; ++r)
          for (std::size_t c = 0; c < ny; ++c) ref.at(int(r), int(c)) += float(v.at(r, c, k) * v.spacing[2]);
      double e = rel_l2(img, ref);
      WARN(name << " θ=0: rel L2 vs voxel sums = " << e);
      CHECK(e <= tol);
    }
    SECTION(std::string(name) + ": θ = 90°, φ = 0 equals sx·Σ_x V, band-limited along z") {
      const double dz = v.spacing[2], delta = v.spacing[1];
      // Odd (row (H−1)/2 is z = 0), and every row inside the box's extent nz·dz: beyond it
      // the image is 0 by construction (no ray meets the volume) while the band-limited
      // interpolant below would still ring.
      const int height = 2 * int(std::floor(nz * dz / (2 * delta) + 1e-9)) + 1;
      ImageGeometry g{int(ny), height, delta};
      Image img = fvr.render(View::degrees(90, 0), g);
      // x-sums S[k][j], then the band-limited interpolation along z on the slice grid:
      // image(z) = Σ_k S_k · sz·δω·Σ_{|m δω| ≤ 1/(2 sz)} w_m cos(2π m δω (z − z_k)),
      // w_m = 1/2 on the band edge (the edge bin is shared by ±B).
      std::vector<double> sums(nz * ny, 0.0);
      for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
          for (std::size_t i = 0; i < nx; ++i) sums[k * ny + j] += v.at(i, j, k) * v.spacing[0];
      const double dw = fvr.plan_info(g).frequency_step, band = 1.0 / (2.0 * dz);
      const int mmax = int(std::floor(band / dw + 1e-4));
      Image ref(g.width, g.height);
      for (int r = 0; r < height; ++r) {
        double z = -(r - (height - 1) / 2.0) * delta;
        for (std::size_t k = 0; k < nz; ++k) {
          double t = z - v.world(2, double(k)), kernel = 0;
          for (int m = -mmax; m <= mmax; ++m) {
            double weight = std::fabs(std::fabs(m * dw) - band) < 1e-4 * dw ? 0.5 : 1.0;
            kernel += weight * std::cos(2 * 3.14159265358979323846 * m * dw * t);
          }
          kernel *= dz * dw;
          for (std::size_t j = 0; j < ny; ++j) ref.at(r, int(j)) += float(sums[k * ny + j] * kernel);
        }
      }
      double e = rel_l2(img, ref);
      WARN(name << " θ=90°: rel L2 vs band-limited x-sums = " << e);
      CHECK(e <= tol);
      if (dz == 2 * delta) {
        // Even rows sit on voxel centres: plain sums, no interpolation at all.
        Image plain(g.width, g.height);
        const int first = ((height - 1) / 2) % 2;
        for (int r = first; r < height; r += 2) {
          long k = long(nz - 1) / 2 - (r - (height - 1) / 2) / 2;
          if (k < 0 || k >= long(nz)) continue;
          for (std::size_t j = 0; j < ny; ++j) plain.at(r, int(j)) = float(sums[std::size_t(k) * ny + j]);
        }
        double ep = rel_l2_rows(img, plain, first, 2);
        WARN(name << " θ=90°: even rows vs plain voxel sums, rel L2 = " << ep);
        CHECK(ep <= tol);
      }
    }
  }
}
