// Volume::external: voxels held by the caller (the Python package's NumPy arrays) render,
// plan and fingerprint exactly as the same values held in Volume::voxels, and the value
// mapping never writes the caller's buffer.
#include <catch2/catch.hpp>

#include <vector>

#include "fwvr/interp.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"
#include "fwvr/values.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

// The same volume with its voxels moved to `store` and referenced from there.
Volume external_copy(const Volume& owned, std::vector<float>& store) {
  store = owned.voxels;
  Volume v = owned;
  v.voxels.clear();
  v.external = store.data();
  return v;
}

}  // namespace

TEST_CASE("an external voxel buffer renders bit for bit as the owned voxels", "[volume][external]") {
  Phantom phantom;
  Volume owned;
  REQUIRE(parse_phantom_spec("phantom:shepp-logan:32", phantom, owned));
  std::vector<float> store;
  const Volume ext = external_copy(owned, store);
  REQUIRE(ext.size() == owned.count());
  REQUIRE(ext.data() == store.data());
  CHECK(volume_fingerprint(ext) == volume_fingerprint(owned));
  SpectrumOptions o;
  o.taper_planes = 2;  // the taper reads the voxels too (phantom faces are 0: no planes added)
  FvrRenderer a(test::device(), owned, o), b(test::device(), ext, o);
  const ImageGeometry g = a.default_geometry();
  for (View view : {View::degrees(0, 0), View::degrees(63, 17)}) {
    const Image ia = a.render(view, g), ib = b.render(view, g);
    CHECK(ia.pixels == ib.pixels);
  }
}

TEST_CASE("the value mapping copies an external buffer before it changes values", "[volume][external][values]") {
  std::vector<float> store(8 * 8 * 8, -1000.0f);
  store[5] = 0.0f;
  Volume v;
  v.dims = {8, 8, 8};
  v.external = store.data();
  CHECK(apply_value_mapping(v, {}) == ValueMap::hu_to_mu);
  CHECK(v.external == nullptr);
  REQUIRE(v.voxels.size() == store.size());
  CHECK(v.voxels[5] == 1.0f);
  CHECK(v.voxels[0] == 0.0f);
  CHECK(store[0] == -1000.0f);  // the caller's values are untouched
  std::vector<float> ones(8 * 8 * 8, 1.0f);
  v.voxels.clear();
  v.external = ones.data();
  CHECK(apply_value_mapping(v, {}) == ValueMap::none);
  CHECK(v.external == ones.data());  // nothing to change: still not copied
}
