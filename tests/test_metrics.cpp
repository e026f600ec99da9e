// Tests of the docs/contract.md image metrics on small hand-computed images.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"

using namespace fwvr;

namespace {
Image make(int w, int h, const std::vector<float>& px) {
  Image im(w, h);
  im.pixels = px;
  return im;
}
}  // namespace

TEST_CASE("rel_l2 on hand-computed images", "[metrics]") {
  const Image b = make(2, 2, {1, 2, 3, 5});
  const Image a = make(2, 2, {1, 2, 3, 4});
  // ‖a-b‖ = 1, ‖b‖ = sqrt(1+4+9+25) = sqrt(39).
  CHECK(rel_l2(a, b) == Approx(1.0 / std::sqrt(39.0)).epsilon(1e-15));
  CHECK(rel_l2(b, b) == 0.0);
  // ‖a-b‖ = sqrt(3² + 4²) = 5 against ‖b‖ = 1·... b = (0, 0, 0, 10): 5/10.
  CHECK(rel_l2(make(2, 2, {3, 0, 0, 14}), make(2, 2, {0, 0, 0, 10})) == Approx(0.5).epsilon(1e-15));
  // Zero reference: 0 when equal, +∞ otherwise.
  const Image z = make(2, 1, {0, 0});
  CHECK(rel_l2(z, z) == 0.0);
  CHECK(rel_l2(make(2, 1, {0, 1}), z) == std::numeric_limits<double>::infinity());
  // Accumulation in double: 1e6 pixels of float 1 vs 1 + 2⁻²³ (one float ulp).
  const Image ones(1000, 1000);
  Image ref = ones, test = ones;
  for (float& p : ref.pixels) p = 1.0f;
  for (float& p : test.pixels) p = 1.0f + 1.1920929e-7f;
  CHECK(rel_l2(test, ref) == Approx(1.1920929e-7).epsilon(1e-6));
}

TEST_CASE("metrics reject mismatched sizes", "[metrics]") {
  const Image a = make(2, 2, {1, 2, 3, 4});
  const Image b = make(4, 1, {1, 2, 3, 4});
  try {
    (void)rel_l2(a, b);
    FAIL("no exception");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Usage);
  }
  try {
    (void)grey_stats(a, b);
    FAIL("no exception");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Usage);
  }
  CHECK_THROWS_AS(grey_stats(Image(), Image()), Error);
}

TEST_CASE("grey_stats on hand-computed images", "[metrics]") {
  SECTION("scale 255/(max b - min b)") {
    // min b = 1, max b = 5 → scale 63.75; |a-b| in grey = (0, 0, 0, 63.75).
    const GreyStats s = grey_stats(make(2, 2, {1, 2, 3, 4}), make(2, 2, {1, 2, 3, 5}));
    CHECK(s.grey_linf == Approx(63.75).epsilon(1e-15));
    CHECK(s.grey_rms == Approx(std::sqrt(63.75 * 63.75 / 4)).epsilon(1e-15));
    CHECK(s.within5 == 0.75);
    REQUIRE(s.cumulative.size() == 256);
    CHECK(s.cumulative[0] == 0.75);
    CHECK(s.cumulative[63] == 0.75);
    CHECK(s.cumulative[64] == 1.0);
    CHECK(s.cumulative[255] == 1.0);
  }
  SECTION("the offset min(b) cancels; a difference of exactly 5 grey values is within 5") {
    // b spans [100, 151] → scale 5; a differs by 1 (5 grey) and 2 (10 grey).
    const GreyStats s = grey_stats(make(3, 1, {101, 151, 102}), make(3, 1, {100, 151, 100}));
    CHECK(s.grey_linf == Approx(10.0).epsilon(1e-15));
    CHECK(s.grey_rms == Approx(std::sqrt((25.0 + 0.0 + 100.0) / 3.0)).epsilon(1e-15));
    CHECK(s.within5 == Approx(2.0 / 3.0).epsilon(1e-15));
    CHECK(s.cumulative[0] == Approx(1.0 / 3.0).epsilon(1e-15));
    CHECK(s.cumulative[4] == Approx(1.0 / 3.0).epsilon(1e-15));
    CHECK(s.cumulative[5] == Approx(2.0 / 3.0).epsilon(1e-15));
    CHECK(s.cumulative[9] == Approx(2.0 / 3.0).epsilon(1e-15));
    CHECK(s.cumulative[10] == 1.0);
  }
  SECTION("constant reference uses scale 1") {
    const GreyStats s = grey_stats(make(2, 1, {2, 5}), make(2, 1, {2, 2}));
    CHECK(s.grey_linf == 3.0);
    CHECK(s.within5 == 1.0);
    CHECK(s.cumulative[2] == 0.5);
    CHECK(s.cumulative[3] == 1.0);
  }
  SECTION("differences beyond 255 grey values are in no bin") {
    // scale 255: a difference of 2 is 510 grey values.
    const GreyStats s = grey_stats(make(2, 1, {0, 3}), make(2, 1, {0, 1}));
    CHECK(s.grey_linf == Approx(510.0));
    CHECK(s.cumulative[255] == 0.5);
  }
  SECTION("identical images") {
    const Image b = make(3, 2, {0.5f, -1, 7, 2, 3, 3});
    const GreyStats s = grey_stats(b, b);
    CHECK(s.grey_linf == 0.0);
    CHECK(s.grey_rms == 0.0);
    CHECK(s.within5 == 1.0);
    CHECK(s.cumulative[0] == 1.0);
  }
}
