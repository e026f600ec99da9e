// StackOptions::share_index/share_count and ViewStack::set_node, the MPI-free part of a stack
// built over several processes (fwvr/mpi.hpp): the shares partition the nodes, and written
// into one stack they give the single build's coefficients bit for bit.
#include <catch2/catch.hpp>

#include <set>
#include <utility>

#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/phantom.hpp"
#include "test_support.hpp"

using namespace fwvr;

TEST_CASE("stack shares partition the nodes and assemble into the whole stack", "[interp][stack][share]") {
  Phantom phantom;
  Volume volume;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:32", phantom, volume));
  FwvrRenderer renderer(test::device(), volume, {}, WaveletOptions{"bspline4", 2});
  const ImageGeometry geometry = renderer.default_geometry();
  // 30°/45°, pole refinement 2: rings with paired (mirrored) and with directly rendered partners.
  StackOptions options{30, 45, 2, false};
  ViewStack whole = ViewStack::build(renderer, volume, geometry, options);
  REQUIRE(int(whole.built_nodes().size()) == whole.info().nodes);
  for (int count : {2, 3}) {
    INFO("share_count " << count);
    std::set<std::pair<int, int>> seen;
    options.share_index = 0;
    options.share_count = count;
    ViewStack assembled = ViewStack::build(renderer, volume, geometry, options);
    for (int index = 0; index < count; ++index) {
      options.share_index = index;
      ViewStack part = ViewStack::build(renderer, volume, geometry, options);
      for (const auto& [i, j] : part.built_nodes()) {
        REQUIRE(seen.insert({i, j}).second);  // no node in two shares
        assembled.set_node(i, j, part.node(i, j));
      }
    }
    REQUIRE(int(seen.size()) == whole.info().nodes);  // every node in one share
    for (const auto& [i, j] : whole.built_nodes()) REQUIRE(assembled.node(i, j) == whole.node(i, j));
  }
  options.share_index = 2;
  options.share_count = 2;
  REQUIRE_THROWS_AS(ViewStack::build(renderer, volume, geometry, options), Error);
  REQUIRE_THROWS_AS(whole.set_node(0, 0, {}), Error);
}
