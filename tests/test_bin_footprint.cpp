// BinFootprint's producers, checked against the properties the stages rely on (no device):
// a partition's parts own every stored row exactly once and hold the rows their points' taps
// reach; a footprint's plane values are the ones its columns come from; the buffer layout
// (footprint_geometry) is the footprint's box. The images these footprints give are checked bit
// for bit in test_spectrum_partition.cpp and test_known_views.cpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <iterator>
#include <vector>

#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "pipeline/bin_footprint.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum_reads.hpp"

using namespace fwvr;
using namespace fwvr::detail;

namespace {

SpectrumGeometry geometry_of(Precision precision, SpectrumKernel interp) {
  const Volume v = sample_phantom(shepp_logan_phantom(20.0), {21, 18, 16}, {1.0, 1.2, 0.9});
  SpectrumOptions o;
  o.precision = precision;
  o.kernel = interp;
  o.quant_block = {8, 5, 8};  // rows of 5: the parts' slabs start at multiples of 5
  return plan_spectrum(v, o);
}

bool includes(const std::vector<std::int64_t>& big, const std::vector<std::int64_t>& small) {
  return std::includes(big.begin(), big.end(), small.begin(), small.end());
}

}  // namespace

TEST_CASE("the whole footprint is every stored bin, its layout the stored array", "[footprint]") {
  const SpectrumGeometry g = geometry_of(Precision::float32, SpectrumKernel::es4);
  const BinFootprint f = whole_footprint(g);
  CHECK_FALSE(f.partial_rows());
  CHECK_FALSE(f.limits_columns());
  CHECK(f.box_bins() == g.bins());
  CHECK(f.bins == g.bins());
  CHECK(f.fraction() == 1.0);
  const SpectrumGeometry held = footprint_geometry(g, f);
  CHECK(held.stored == g.stored);
  // A single part is the whole spectrum.
  const BinFootprint one = partition_footprint(g, 4, 0, 1);
  CHECK(one.box_begin == f.box_begin);
  CHECK(one.box_end == f.box_end);
  CHECK(one.own_end == f.own_end);
}

TEST_CASE("a partition's parts own every stored row once and hold their taps' rows", "[footprint][partition]") {
  for (Precision precision : {Precision::float32, Precision::int16}) {
    for (SpectrumKernel interp : {SpectrumKernel::nearest, SpectrumKernel::es4, SpectrumKernel::es8}) {
      const SpectrumGeometry g = geometry_of(precision, interp);
      const int width = spectrum_kernel_width(interp);
      const long sy = long(g.stored[1]);
      const long align = precision == Precision::int16 ? long(g.quant_block[1]) : 1;
      for (int parts = 2; parts <= 4; ++parts) {
        CAPTURE(precision_name(precision), spectrum_kernel_name(interp), parts);
        std::vector<std::int64_t> values_of_parts;
        long next = 0;
        for (int part = 0; part < parts; ++part) {
          const BinFootprint f = partition_footprint(g, width, part, parts);
          CHECK(f.partial_rows());
          // Owned rows follow each other from 0 to the last stored row.
          CHECK(f.own_begin == next);
          CHECK(f.own_end > f.own_begin);
          next = f.own_end;
          // Held: the owned rows and the kernel's width - 1 beyond (the last owned point's taps),
          // in whole int16 blocks; every x and z.
          CHECK(f.box_begin[1] == f.own_begin);
          CHECK(f.box_end[1] >= std::min(sy, f.own_end + width - 1));
          CHECK(f.box_end[1] <= sy);
          CHECK(f.box_begin[1] % align == 0);
          CHECK((f.box_end[1] % align == 0 || f.box_end[1] == sy));
          CHECK(f.box_size(0) == long(g.stored[0]));
          CHECK(f.box_size(2) == long(g.stored[2]));
          const SpectrumGeometry held = footprint_geometry(g, f);
          CHECK(held.bins() == f.box_bins());
          if (precision == Precision::int16)
            CHECK(held.scale_blocks[1] == std::size_t((f.box_size(1) + align - 1) / align));
          const std::vector<std::int64_t> v = plane_values(g, f);
          std::vector<std::int64_t> joined;
          std::set_union(values_of_parts.begin(), values_of_parts.end(), v.begin(), v.end(),
                         std::back_inserter(joined));
          values_of_parts = std::move(joined);
        }
        CHECK(next == sy);
        // Together the parts read the plane values the whole spectrum reads.
        CHECK(values_of_parts == plane_values(g, whole_footprint(g)));
      }
    }
  }
}

TEST_CASE("a known view's footprint: its columns and z lie in its box, its plane values among the whole's",
          "[footprint][known_views]") {
  const SpectrumGeometry g = geometry_of(Precision::float32, SpectrumKernel::es4);
  const ImageGeometry image{24, 20, 1.0};
  const SliceGrid grid{slice_grid_size(g, image, 4), image};
  const std::vector<SliceTables> tables{make_slice_tables(g, View::degrees(90, 0), grid),
                                        make_slice_tables(g, View::degrees(37, 123), grid)};
  const BinFootprint f = known_views_footprint(g, 4, tables, grid.size);
  REQUIRE(f.limits_columns());
  CHECK_FALSE(f.partial_rows());
  CHECK(f.fraction() < 1.0);
  std::size_t bins = 0;
  for (long y = 0; y < f.stored[1]; ++y) {
    const auto [row_lo, row_hi] = f.row_z_range(y);
    for (long x = 0; x < f.stored[0]; ++x) {
      if (!f.read(x, y)) continue;
      const auto [lo, hi] = f.z_range(x, y);
      bins += std::size_t(hi - lo);
      CHECK((x >= f.box_begin[0] && x < f.box_end[0] && y >= f.box_begin[1] && y < f.box_end[1]));
      CHECK((lo >= f.box_begin[2] && hi <= f.box_end[2]));
      CHECK((row_lo <= lo && hi <= row_hi));
    }
  }
  CHECK(bins == f.bins);
  const std::vector<std::int64_t> some = plane_values(g, f), all = plane_values(g, whole_footprint(g));
  CHECK(some.size() < all.size());
  CHECK(includes(all, some));
}
