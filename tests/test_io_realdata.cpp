// The two real CT heads in ../shared/data (detached NRRD headers, gzip data), as docs/data.md states.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>

#include "fwvr/io.hpp"
#include "test_support.hpp"

namespace {

struct Stats {
  double min, max, mean;
};

Stats stats(const fwvr::Volume& v) {
  double mn = v.voxels[0], mx = v.voxels[0], sum = 0;
  for (float x : v.voxels) {
    mn = std::min(mn, static_cast<double>(x));
    mx = std::max(mx, static_cast<double>(x));
    sum += x;
  }
  return {mn, mx, sum / static_cast<double>(v.voxels.size())};
}

}  // namespace

TEST_CASE("real data: both CT heads load with the stated dims, spacing and values", "[io][realdata]") {
  const std::filesystem::path dir(fwvr::test::data_dir());
  if (!fwvr::test::have_data()) FWVR_SKIP(fwvr::test::no_data_reason());
  {
    const std::string p = (dir / "ct_head_cthead_stanford_256x256x113_uint16le.nhdr").string();
    const fwvr::Volume v = fwvr::load_volume_file(p);
    CHECK(v.dims == std::array<std::size_t, 3>{256, 256, 113});
    CHECK(v.spacing == std::array<double, 3>{1.0, 1.0, 2.0});
    CHECK(v.stored_type == "uint16");
    CHECK(v.source == p);
    const Stats s = stats(v);
    CHECK(s.min == 0.0);
    CHECK(s.max == 3272.0);
    CHECK(s.mean == Approx(379.54).margin(0.005));
  }
  {
    const std::string p = (dir / "ct_head_invesalius_0051_256x256x108_int16le.nhdr").string();
    const fwvr::Volume v = fwvr::load_volume_file(p);
    CHECK(v.dims == std::array<std::size_t, 3>{256, 256, 108});
    CHECK(v.spacing[0] == Approx(0.9570312).epsilon(1e-12));
    CHECK(v.spacing[1] == Approx(0.9570312).epsilon(1e-12));
    CHECK(v.spacing[2] == 1.5);
    CHECK(v.stored_type == "int16");
    const Stats s = stats(v);
    CHECK(s.min == -1024.0);
    CHECK(s.max == 2986.0);
    CHECK(s.mean == Approx(-585.96).margin(0.005));
  }
}
