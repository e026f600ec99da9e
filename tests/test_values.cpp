// Tests of the CT value mappings.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/values.hpp"

using namespace fwvr;

namespace {
Volume make(const std::vector<float>& v) {
  Volume vol;
  vol.dims = {v.size(), 1, 1};
  vol.voxels = v;
  return vol;
}
}  // namespace

TEST_CASE("parse_value_mapping", "[values]") {
  CHECK(parse_value_mapping("auto").map == ValueMap::automatic);
  CHECK(parse_value_mapping("none").map == ValueMap::none);
  CHECK(parse_value_mapping("hu").map == ValueMap::hu_to_mu);
  const ValueMapping w = parse_value_mapping("window:-100,200.5");
  CHECK(w.map == ValueMap::window);
  CHECK(w.window_lo == -100.0);
  CHECK(w.window_hi == 200.5);
  const ValueMapping e = parse_value_mapping("window:1e-3,+2");
  CHECK(e.window_lo == 1e-3);
  CHECK(e.window_hi == 2.0);
  for (const std::string bad : {"", "HU", "automatic", "window", "window:", "window:1", "window:1,", "window:a,b",
                                "window:5,5", "window:6,5", "window:0,inf", "window:0,1,2", "window:0,1x"}) {
    INFO("'" << bad << "'");
    try {
      (void)parse_value_mapping(bad);
      FAIL_CHECK("no exception");
    } catch (const Error& err) {
      CHECK(err.kind() == ErrorKind::Usage);
      CHECK(std::string(err.what()).find("'" + bad + "'") != std::string::npos);
    }
  }
}

TEST_CASE("apply_value_mapping", "[values]") {
  SECTION("auto takes data with min < -500 as HU: μ = max(0, (HU+1000)/1000)") {
    Volume v = make({-1024, -1000, 0, 1000, 500});
    CHECK(apply_value_mapping(v, {}) == ValueMap::hu_to_mu);
    CHECK(v.voxels == std::vector<float>{0.0f, 0.0f, 1.0f, 2.0f, 1.5f});
  }
  SECTION("auto leaves other data alone (the threshold is strict)") {
    Volume v = make({-500, 0, 3.25f});
    CHECK(apply_value_mapping(v, {}) == ValueMap::none);
    CHECK(v.voxels == std::vector<float>{-500, 0, 3.25f});
    Volume empty;
    CHECK(apply_value_mapping(empty, {}) == ValueMap::none);
  }
  SECTION("none and hu are applied as asked") {
    Volume v = make({-2000, -1000});
    CHECK(apply_value_mapping(v, parse_value_mapping("none")) == ValueMap::none);
    CHECK(v.voxels == std::vector<float>{-2000, -1000});
    Volume h = make({0, 250});
    CHECK(apply_value_mapping(h, parse_value_mapping("hu")) == ValueMap::hu_to_mu);
    CHECK(h.voxels == std::vector<float>{1.0f, 1.25f});
  }
  SECTION("window clamps to [lo, hi] and rescales to [0, 1]") {
    Volume v = make({-10, 0, 50, 100, 200, 25});
    CHECK(apply_value_mapping(v, parse_value_mapping("window:0,100")) == ValueMap::window);
    CHECK(v.voxels == std::vector<float>{0.0f, 0.0f, 0.5f, 1.0f, 1.0f, 0.25f});
  }
  SECTION("an empty window is a usage error") {
    Volume v = make({1, 2});
    ValueMapping m;
    m.map = ValueMap::window;
    m.window_lo = 3;
    m.window_hi = 3;
    try {
      (void)apply_value_mapping(v, m);
      FAIL("no exception");
    } catch (const Error& err) {
      CHECK(err.kind() == ErrorKind::Usage);
    }
    CHECK(v.voxels == std::vector<float>{1, 2});
  }
}
