// read_volume_planes (a spectrum split's slab-wise read): for every format and encoding, the
// planes [b, e) it returns are the whole read's planes b..e-1 exactly, with the whole volume's
// header fields; the files' faults are still found (a truncated or corrupt gzip stream is
// inflated to its end), and a bad voxel is named by its index in the whole volume.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "fwvr/io.hpp"
#include "test_io_helpers.hpp"

using Catch::Matchers::Contains;
using fwvr::ErrorKind;
using iotest::error_of;
using iotest::pack;
using iotest::TempDir;
using iotest::write_bytes;

namespace {

constexpr std::size_t kNx = 5, kNy = 3, kNz = 7;

// Distinct values, so a plane read from the wrong place cannot pass.
std::vector<std::int16_t> ramp() {
  std::vector<std::int16_t> v(kNx * kNy * kNz);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::int16_t>(int(i) * 7 - 300);
  return v;
}

std::string nrrd_header(const std::string& encoding, const std::string& data_file = "") {
  return "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 3 7\nspacings: 0.5 0.75 2\nendian: little\nencoding: " +
         encoding + "\n" + (data_file.empty() ? "" : "data file: " + data_file + "\n") + "\n";
}

void check_planes(const std::string& path, const fwvr::RawOptions& raw = {}) {
  const fwvr::Volume whole = fwvr::load_volume_file(path, raw);
  REQUIRE(whole.voxels.size() == kNx * kNy * kNz);
  const std::size_t plane = kNx * kNy;
  for (auto [b, e] : std::vector<std::pair<std::size_t, std::size_t>>{{0, 0}, {0, 1}, {2, 5}, {6, 7}, {0, 7}, {7, 7}}) {
    INFO(path << " planes " << b << ".." << e);
    const fwvr::Volume part = fwvr::read_volume_planes(path, raw, b, e);
    CHECK(part.dims == whole.dims);
    CHECK(part.spacing == whole.spacing);
    CHECK(part.stored_type == whole.stored_type);
    CHECK(part.source == whole.source);
    REQUIRE(part.voxels.size() == (e - b) * plane);
    CHECK(std::equal(part.voxels.begin(), part.voxels.end(), whole.voxels.begin() + std::ptrdiff_t(b * plane)));
  }
}

}  // namespace

TEST_CASE("read_volume_planes gives the whole read's planes for every format and encoding", "[io][planes]") {
  TempDir dir;
  const auto values = ramp();
  const std::string payload = pack(values, false);
  fwvr::Volume volume;
  volume.dims = {kNx, kNy, kNz};
  volume.spacing = {0.5, 0.75, 2.0};
  for (auto v : values) volume.voxels.push_back(float(v));

  SECTION("NRRD raw, attached and detached") {
    write_bytes(dir.file("a.nrrd"), nrrd_header("raw") + payload);
    check_planes(dir.file("a.nrrd"));
    write_bytes(dir.file("d.raw"), payload);
    write_bytes(dir.file("d.nhdr"), nrrd_header("raw", "d.raw"));
    check_planes(dir.file("d.nhdr"));
  }
  SECTION("NRRD gzip (written by write_nrrd: a real deflate stream) and ASCII") {
    fwvr::write_nrrd(dir.file("g.nrrd"), volume, true);
    check_planes(dir.file("g.nrrd"));
    std::string text;
    for (auto v : values) text += std::to_string(v) + "\n";
    write_bytes(dir.file("t.nrrd"), nrrd_header("ascii") + text);
    check_planes(dir.file("t.nrrd"));
  }
  SECTION("MetaImage attached, headerless raw with a header skip") {
    write_bytes(dir.file("m.mha"),
                "ObjectType = Image\nNDims = 3\nDimSize = 5 3 7\nElementSpacing = 0.5 0.75 2\n"
                "ElementType = MET_SHORT\nElementDataFile = LOCAL\n" +
                    payload);
    check_planes(dir.file("m.mha"));
    write_bytes(dir.file("r.raw"), std::string(16, 'h') + payload);
    fwvr::RawOptions raw;
    raw.dims = std::array<std::size_t, 3>{kNx, kNy, kNz};
    raw.type = "int16";
    raw.header_bytes = 16;
    check_planes(dir.file("r.raw"), raw);
  }
  SECTION(".npy, C and Fortran order") {
    write_bytes(dir.file("c.npy"), iotest::npy("<i2", "(7, 3, 5)", payload));
    check_planes(dir.file("c.npy"));
    std::vector<std::int16_t> fortran(values.size());  // element (z, y, x) at z + nz*(y + ny*x)
    for (std::size_t x = 0; x < kNx; ++x)
      for (std::size_t y = 0; y < kNy; ++y)
        for (std::size_t z = 0; z < kNz; ++z) fortran[z + kNz * (y + kNy * x)] = values[x + kNx * (y + kNy * z)];
    write_bytes(dir.file("f.npy"), iotest::npy("<i2", "(7, 3, 5)", pack(fortran, false), 1, "True"));
    check_planes(dir.file("f.npy"));
  }
}

TEST_CASE("read_volume_planes still finds the file's faults", "[io][planes][errors]") {
  TempDir dir;
  fwvr::Volume volume;
  volume.dims = {kNx, kNy, kNz};
  for (auto v : ramp()) volume.voxels.push_back(float(v));
  fwvr::write_nrrd(dir.file("g.nrrd"), volume, true);
  const std::string good = iotest::read_bytes(dir.file("g.nrrd"));

  // Cut short after the planes asked for: a whole read's error, not a silent slab.
  write_bytes(dir.file("cut.nrrd"), good.substr(0, good.size() - 12));
  CHECK_THAT(error_of([&] { fwvr::read_volume_planes(dir.file("cut.nrrd"), {}, 0, 1); }, ErrorKind::Data),
             Contains("cut.nrrd") && Contains("truncated"));
  write_bytes(dir.file("tail.nrrd"), good + "junk");
  CHECK_THAT(error_of([&] { fwvr::read_volume_planes(dir.file("tail.nrrd"), {}, 0, 1); }, ErrorKind::Data),
             Contains("trailing garbage"));
  // A raw payload one byte short, even though the planes asked for are all there.
  write_bytes(dir.file("short.nrrd"), nrrd_header("raw") + pack(ramp(), false).substr(1));
  CHECK_THAT(error_of([&] { fwvr::read_volume_planes(dir.file("short.nrrd"), {}, 0, 1); }, ErrorKind::Data),
             Contains("truncated"));
  // A NaN in plane 4 is named by its place in the whole volume.
  std::vector<float> f(kNx * kNy * kNz, 1.0f);
  f[2 + kNx * (1 + kNy * 4)] = std::numeric_limits<float>::quiet_NaN();
  write_bytes(dir.file("nan.nrrd"),
              "NRRD0004\ntype: float\ndimension: 3\nsizes: 5 3 7\nendian: little\nencoding: raw\n\n" + pack(f, false));
  CHECK_NOTHROW(fwvr::read_volume_planes(dir.file("nan.nrrd"), {}, 0, 4));
  CHECK_THAT(error_of([&] { fwvr::read_volume_planes(dir.file("nan.nrrd"), {}, 3, 6); }, ErrorKind::Data),
             Contains("x=2, y=1, z=4") && Contains("NaN"));
  CHECK_THAT(error_of([&] { fwvr::read_volume_planes(dir.file("g.nrrd"), {}, 3, 8); }, ErrorKind::Usage),
             Contains("planes 3..8"));
}
