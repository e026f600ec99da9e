// .npy volumes (hand-made files with every dtype, both byte orders, v1/v2 headers, Fortran order).
#include <catch2/catch.hpp>

#include "test_io_helpers.hpp"

using Catch::Matchers::Contains;
using fwvr::ErrorKind;
using iotest::error_of;
using iotest::npy;
using iotest::pack;
using iotest::TempDir;
using iotest::write_bytes;

namespace {

template <typename T>
void check_dtype(const TempDir& dir, const std::string& code, const std::string& canonical,
                 const std::vector<T>& vals) {
  for (const char* order : {"<", ">"}) {
    const bool big = order[0] == '>';
    const std::string descr = sizeof(T) == 1 ? "|" + code : order + code;
    INFO(descr);
    const std::string path = dir.file(canonical + (big ? "-be" : "-le") + ".npy");
    write_bytes(path, npy(descr, "(2, 2, 3)", pack(vals, big), big ? 2 : 1));
    const fwvr::Volume v = fwvr::load_volume_file(path);
    CHECK(v.dims == std::array<std::size_t, 3>{3, 2, 2});  // shape (nz, ny, nx) -> dims (nx, ny, nz)
    CHECK(v.stored_type == canonical);
    REQUIRE(v.voxels.size() == vals.size());
    for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == static_cast<float>(vals[i]));
  }
}

}  // namespace

TEST_CASE("npy: big-endian int16 written by hand reads back", "[io][npy]") {
  TempDir dir;
  const std::vector<std::int16_t> vals{-32768, -1024, -2, -1, 0, 1, 2, 255, 256, 1000, 2986, 32767};
  const std::string path = dir.file("be.npy");
  write_bytes(path, npy(">i2", "(2, 3, 2)", pack(vals, true)));
  const fwvr::Volume v = fwvr::read_npy_volume(path);
  CHECK(v.dims == std::array<std::size_t, 3>{2, 3, 2});
  CHECK(v.spacing == std::array<double, 3>{1, 1, 1});
  CHECK(v.stored_type == "int16");
  CHECK(v.source == path);
  for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == vals[i]);
  CHECK(v.at(1, 2, 1) == 32767.0f);
  const fwvr::HeaderInfo h = fwvr::parse_npy_header(iotest::read_bytes(path));
  CHECK(h.big_endian);
  CHECK(h.dims == std::array<std::size_t, 3>{2, 3, 2});
  CHECK(h.data_offset % 64 == 0);
}

TEST_CASE("npy: every dtype in both byte orders, v1 and v2 headers", "[io][npy]") {
  TempDir dir;
  check_dtype<std::uint8_t>(dir, "u1", "uint8", {0, 1, 2, 3, 4, 5, 6, 7, 128, 200, 254, 255});
  check_dtype<std::int8_t>(dir, "i1", "int8", {-128, -1, 0, 1, 2, 3, 4, 5, 6, 7, 100, 127});
  check_dtype<std::uint16_t>(dir, "u2", "uint16", {0, 1, 2, 3, 4, 5, 6, 7, 258, 3272, 40000, 65535});
  check_dtype<std::int16_t>(dir, "i2", "int16", {-32768, -1024, -1, 0, 1, 2, 3, 4, 5, 6, 2986, 32767});
  check_dtype<std::uint32_t>(dir, "u4", "uint32", {0, 1, 2, 3, 4, 5, 6, 7, 65536, 16777216, 4000000000u, 9});
  check_dtype<std::int32_t>(dir, "i4", "int32", {-2147483647 - 1, -5, 0, 5, 70000, 2147483647, 1, 2, 3, 4, 5, 6});
  check_dtype<std::int64_t>(dir, "i8", "int64", {-5, 0, 5, 1LL << 40, 1, 2, 3, 4, 5, 6, 7, 8});
  check_dtype<float>(dir, "f4", "float", {-1.5f, 0.0f, 1e-30f, 3.25f, 1e30f, -7.0f, 0.1f, 2, 3, 4, 5, 6});
  check_dtype<double>(dir, "f8", "double", {-1.5, 0.0, 1e-30, 3.25, 1e30, -7.0, 0.1, 2, 3, 4, 5, 6});
}

TEST_CASE("npy: fortran_order True is transposed to x-fastest", "[io][npy]") {
  TempDir dir;
  // Logical array A[z][y][x] = 100 z + 10 y + x with shape (2, 3, 4), stored z fastest.
  std::vector<float> f;
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 3; ++y)
      for (int z = 0; z < 2; ++z) f.push_back(static_cast<float>(100 * z + 10 * y + x));
  const std::string path = dir.file("f.npy");
  write_bytes(path, npy("<f4", "(2, 3, 4)", pack(f, false), 1, "True"));
  const fwvr::Volume v = fwvr::read_npy_volume(path);
  CHECK(v.dims == std::array<std::size_t, 3>{4, 3, 2});
  for (std::size_t z = 0; z < 2; ++z)
    for (std::size_t y = 0; y < 3; ++y)
      for (std::size_t x = 0; x < 4; ++x) CHECK(v.at(x, y, z) == static_cast<float>(100 * z + 10 * y + x));
}

TEST_CASE("npy failure modes", "[io][npy][errors]") {
  TempDir dir;
  const std::string p = dir.file("bad.npy");
  const std::string d8(8, '\0');
  auto read_with = [&](const std::string& bytes) {
    write_bytes(p, bytes);
    return error_of([&] { fwvr::read_npy_volume(p); }, ErrorKind::Data);
  };
  std::string m;
  m = read_with("NUMPY not really");
  CHECK_THAT(m, Contains(p) && Contains("not a .npy file"));
  m = read_with(npy("<c8", "(1, 1, 1)", d8));
  CHECK_THAT(m, Contains("dtype") && Contains("'<c8'"));
  m = read_with(npy("<f4", "(2, 1)", d8));
  CHECK_THAT(m, Contains("shape") && Contains("2 dimensions"));
  m = read_with(npy("<f4", "(1, 1, 3)", d8));
  CHECK_THAT(m, Contains(p + ": truncated: expected 12 bytes, got 8"));
  m = read_with(npy("<f4", "(1, 1, 1)", d8));
  CHECK_THAT(m, Contains("too much data") && Contains("4 extra"));
  m = read_with(npy("<f4", "(0, 1, 1)", ""));
  CHECK_THAT(m, Contains("zero dimension"));
  m = read_with(npy("<f4", "(100000, 100000, 100000)", ""));
  CHECK_THAT(m, Contains("too large"));
  m = read_with(npy("<f4", "(1, 1, 99999999999999999999999)", ""));
  CHECK_THAT(m, Contains("shape"));
  m = read_with(npy("<f4", "(1, 1, 2)", d8, 1, "Maybe"));
  CHECK_THAT(m, Contains("fortran_order"));
  std::string v9 = npy("<f4", "(1, 1, 2)", d8);
  v9[6] = 9;
  m = read_with(v9);
  CHECK_THAT(m, Contains("version 9"));
  m = read_with(npy("<f4", "(1, 1, 2)", "").substr(0, 30));
  CHECK_THAT(m, Contains("truncated .npy header"));
  m = read_with(npy("<f4", "(1, 2, 1)", pack(std::vector<float>{1.0f, std::nanf("")}, false)));
  CHECK_THAT(m, Contains("voxel 1 (x=0, y=1, z=0) is NaN"));
}
