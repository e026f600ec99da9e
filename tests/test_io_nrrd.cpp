// NRRD reading/writing: round trips, every voxel type and byte order, detached headers, failures.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "test_io_helpers.hpp"

using Catch::Matchers::Contains;
using fwvr::ErrorKind;
using iotest::error_of;
using iotest::pack;
using iotest::TempDir;
using iotest::write_bytes;

namespace {

std::string header(const std::string& type, const std::string& sizes, const std::string& extra,
                   const std::string& encoding = "raw", const std::string& endian = "little") {
  return "NRRD0004\ntype: " + type + "\ndimension: 3\nsizes: " + sizes + "\nendian: " + endian +
         "\nencoding: " + encoding + "\n" + extra;
}

template <typename T>
void check_type(const TempDir& dir, const std::string& nrrd_name, const std::string& canonical,
                const std::vector<T>& values) {
  for (bool big : {false, true}) {
    const std::string path = dir.file(canonical + (big ? "-be" : "-le") + ".nrrd");
    write_bytes(path, header(nrrd_name, "2 2 2", "\n", "raw", big ? "big" : "little") + pack(values, big));
    const fwvr::Volume v = fwvr::read_nrrd(path);
    INFO(nrrd_name << (big ? " big" : " little"));
    CHECK(v.stored_type == canonical);
    CHECK(v.source == path);
    REQUIRE(v.voxels.size() == values.size());
    for (std::size_t i = 0; i < values.size(); ++i) CHECK(v.voxels[i] == static_cast<float>(values[i]));
  }
}

}  // namespace

TEST_CASE("write_nrrd -> read_nrrd round trip, raw and gzip", "[io][nrrd]") {
  TempDir dir;
  const fwvr::Volume src = iotest::ramp_volume(5, 4, 3);
  for (bool gz : {false, true}) {
    const std::string path = dir.file(gz ? "v-gz.nrrd" : "v-raw.nrrd");
    fwvr::write_nrrd(path, src, gz);
    const fwvr::Volume v = fwvr::load_volume_file(path);
    CHECK(v.dims == src.dims);
    CHECK(v.spacing == src.spacing);
    CHECK(v.voxels == src.voxels);
    CHECK(v.stored_type == "float");
    CHECK(v.source == path);
    const fwvr::HeaderInfo h = fwvr::parse_nrrd_header(iotest::read_bytes(path));
    CHECK(h.encoding == (gz ? "gzip" : "raw"));
    CHECK(h.data_file.empty());
  }
  // No temporary files left behind.
  std::size_t n = 0;
  for (const auto& e : iotest::fs::directory_iterator(dir.path())) n += e.is_regular_file() ? 1 : 0;
  CHECK(n == 2);
}

TEST_CASE("NRRD: every voxel type, type synonyms, both byte orders", "[io][nrrd]") {
  TempDir dir;
  check_type<std::uint8_t>(dir, "uchar", "uint8", {0, 1, 2, 127, 128, 200, 254, 255});
  check_type<std::int8_t>(dir, "signed char", "int8", {-128, -1, 0, 1, 2, 100, 126, 127});
  check_type<std::uint16_t>(dir, "unsigned short", "uint16", {0, 1, 258, 3272, 40000, 65534, 65535, 7});
  check_type<std::int16_t>(dir, "short", "int16", {-32768, -1024, -1, 0, 1, 2986, 32767, 300});
  check_type<std::uint32_t>(dir, "uint", "uint32", {0, 1, 65536, 16777216, 123456, 4000000000u, 9, 10});
  check_type<std::int32_t>(dir, "int", "int32", {-2147483647 - 1, -5, 0, 5, 70000, 2147483647, -70000, 1});
  check_type<std::int64_t>(dir, "long long", "int64", {-5, 0, 5, 1LL << 40, -(1LL << 40), 3, 4, 6});
  check_type<float>(dir, "float", "float", {-1.5f, 0.0f, 1e-30f, 3.25f, 1e30f, -7.0f, 0.1f, 2.0f});
  check_type<double>(dir, "double", "double", {-1.5, 0.0, 1e-30, 3.25, 1e30, -7.0, 0.1, 2.0});
  // More synonyms.
  check_type<std::uint8_t>(dir, "unsigned char", "uint8", {1, 2, 3, 4, 5, 6, 7, 8});
  check_type<std::int16_t>(dir, "int16_t", "int16", {1, 2, 3, 4, 5, 6, 7, -8});
  check_type<std::uint16_t>(dir, "ushort", "uint16", {1, 2, 3, 4, 5, 6, 7, 8});
  check_type<std::int32_t>(dir, "signed int", "int32", {1, 2, 3, 4, 5, 6, 7, -8});
  check_type<std::uint32_t>(dir, "unsigned int", "uint32", {1, 2, 3, 4, 5, 6, 7, 8});
  check_type<std::int16_t>(dir, "signed short int", "int16", {1, 2, 3, 4, 5, 6, 7, -8});
  check_type<std::uint8_t>(dir, "uint8", "uint8", {1, 2, 3, 4, 5, 6, 7, 8});
}

TEST_CASE("NRRD header fields: spacings, space directions, comments, key/values", "[io][nrrd]") {
  const fwvr::HeaderInfo a = fwvr::parse_nrrd_header(
      "NRRD0005\n# comment\ncontent: test\ntype: ushort\ndimension: 3\nsizes: 4 5 6\nspacings: 0.5 nan 2\n"
      "endian: big\nencoding: gz\nmy key:=a: b\n\n");
  CHECK(a.dims == std::array<std::size_t, 3>{4, 5, 6});
  CHECK(a.spacing == std::array<double, 3>{0.5, 1.0, 2.0});
  // A negative spacing (a flipped axis) is refused rather than silently made positive.
  CHECK_THROWS_WITH(
      fwvr::parse_nrrd_header(
          "NRRD0005\ntype: ushort\ndimension: 3\nsizes: 4 5 6\nspacings: 0.5 nan -2\nendian: big\nencoding: raw\n\n"),
      Catch::Contains("'-2' is negative"));
  CHECK(a.type == "uint16");
  CHECK(a.big_endian);
  CHECK(a.encoding == "gzip");
  const fwvr::HeaderInfo b = fwvr::parse_nrrd_header(
      "NRRD0004\r\ntype: float\r\ndimension: 3\r\nsizes: 2 2 2\r\nspace: left-posterior-superior\r\n"
      "space directions: (0,0.6,0.8) (5, 0, 0) (0,-1.2,0.9)\r\nendian: little\r\nencoding: raw\r\n\r\n");
  CHECK(b.spacing[0] == Approx(1.0));
  CHECK(b.spacing[1] == Approx(5.0));
  CHECK(b.spacing[2] == Approx(1.5));
  // (The vectors must be orthogonal since headers keep the transform: sheared grids are refused.)
  CHECK(b.has_transform);
  CHECK(b.direction[1] == Approx(1.0));  // row 0, column 1: axis y points along world x
  CHECK(b.data_offset > 0);
}

TEST_CASE("NRRD: detached headers resolve the data file relative to the header", "[io][nrrd]") {
  TempDir dir;
  iotest::fs::create_directories(dir.path() / "hdr" / "data");
  const std::vector<std::int16_t> vals{-3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8};
  write_bytes(dir.file("hdr/data/v.raw"), pack(vals, true));
  write_bytes(dir.file("hdr/data/v.raw.gz"), iotest::gzip_stored(pack(vals, false)));
  write_bytes(dir.file("hdr/a.nhdr"), header("short", "3 2 2", "data file: data/v.raw\n", "raw", "big"));
  write_bytes(dir.file("hdr/b.nhdr"), header("int16", "3 2 2", "datafile: ./data/v.raw.gz\n", "gzip"));
  // Absolute data file and line skip / byte skip.
  write_bytes(dir.file("hdr/data/skip.raw"), "line one\nline two\nXY" + pack(vals, false));
  write_bytes(
      dir.file("hdr/c.nhdr"),
      header("int16", "3 2 2", "line skip: 2\nbyte skip: 2\ndata file: " + dir.file("hdr/data/skip.raw") + "\n"));
  write_bytes(dir.file("hdr/d.nhdr"), header("int16", "3 2 2", "byteskip: -1\ndata file: data/skip.raw\n"));
  for (const char* name : {"hdr/a.nhdr", "hdr/b.nhdr", "hdr/c.nhdr", "hdr/d.nhdr"}) {
    INFO(name);
    const fwvr::Volume v = fwvr::load_volume_file(dir.file(name));
    CHECK(v.dims == std::array<std::size_t, 3>{3, 2, 2});
    REQUIRE(v.voxels.size() == vals.size());
    for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == vals[i]);
    CHECK(v.stored_type == "int16");
  }
  // Real deflate-compressed data from write_nrrd in a detached header; and ASCII encoding.
  const fwvr::Volume src = iotest::ramp_volume(3, 3, 2);
  fwvr::write_nrrd(dir.file("gz.nrrd"), src, true);
  write_bytes(dir.file("hdr/data/f.raw.gz"), iotest::nrrd_payload(dir.file("gz.nrrd")));
  write_bytes(dir.file("hdr/e.nhdr"), header("float", "3 3 2", "data file: data/f.raw.gz\n", "gzip"));
  CHECK(fwvr::read_nrrd(dir.file("hdr/e.nhdr")).voxels == src.voxels);
  write_bytes(dir.file("ascii.nrrd"),
              "NRRD0004\ntype: double\ndimension: 3\nsizes: 2 1 2\nencoding: ascii\n\n"
              "1.5 -2\n3e2, 4\n");
  CHECK(fwvr::read_nrrd(dir.file("ascii.nrrd")).voxels == std::vector<float>{1.5f, -2.f, 300.f, 4.f});
}

TEST_CASE("NRRD failure modes name the file, the field and the value", "[io][nrrd][errors]") {
  TempDir dir;
  const std::string p = dir.file("bad.nrrd");
  const std::string data8(8, '\x01');
  auto read_with = [&](const std::string& text) {
    write_bytes(p, text);
    return error_of([&] { fwvr::read_nrrd(p); }, ErrorKind::Data);
  };
  std::string m;

  m = read_with(header("complex", "2 2 2", "\n") + data8);
  CHECK_THAT(m, Contains(p) && Contains("type") && Contains("'complex'"));
  m = read_with(header("uchar", "2 2 2", "\n", "bzip2") + data8);
  CHECK_THAT(m, Contains("encoding") && Contains("'bzip2'"));
  m = read_with(header("uchar", "2 2 2", "\n", "base64") + data8);
  CHECK_THAT(m, Contains("unknown encoding") && Contains("'base64'"));
  m = read_with("NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 2 2 1\nencoding: raw\n\n" + data8);
  CHECK_THAT(m, Contains(p) && Contains("dimension") && Contains("4") && Contains("3-D"));
  m = read_with("NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 4\nencoding: raw\n\n" + data8);
  CHECK_THAT(m, Contains("dimension") && Contains("2"));
  m = read_with(header("uchar", "2 2", "\n") + data8);
  CHECK_THAT(m, Contains("sizes") && Contains("'2 2'"));
  m = read_with(header("uchar", "2 0 2", "\n"));
  CHECK_THAT(m, Contains("zero dimension") && Contains("sizes"));
  m = read_with(header("uchar", "4294967296 4294967296 4294967296", "\n"));
  CHECK_THAT(m, Contains("too large"));
  m = read_with(header("uchar", "99999999999999999999 2 2", "\n"));
  CHECK_THAT(m, Contains("sizes") && Contains("99999999999999999999"));
  m = read_with(header("float", "2048 2048 1024", "\n"));  // 2^32 voxels > kMaxVoxels
  CHECK_THAT(m, Contains("too large") && Contains("2048"));
  m = read_with(header("uchar", "2 2 -2", "\n"));
  CHECK_THAT(m, Contains("sizes") && Contains("'-2'"));
  m = read_with("NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + data8 + data8);
  CHECK_THAT(m, Contains("endian"));
  m = read_with("NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 2\nendian: middle\nencoding: raw\n\n" + data8 + data8);
  CHECK_THAT(m, Contains("endian") && Contains("'middle'"));
  m = read_with("PNG0004\n");
  CHECK_THAT(m, Contains("not a NRRD file"));
  m = read_with(header("uchar", "2 2 2", "sizes: 2 2 2\n\n") + data8);
  CHECK_THAT(m, Contains("duplicate") && Contains("sizes"));
  m = read_with(header("uchar", "2 2 2", "this line has no colon\n\n") + data8);
  CHECK_THAT(m, Contains("malformed"));
  m = read_with(header("uchar", "2 2 2", "space directions: none (1,0,0) (0,1,0)\n\n") + data8);
  CHECK_THAT(m, Contains("space directions") && Contains("none"));
  m = read_with(header("uchar", "2 2 2", "space directions: (1,0,0) (0,1,0) (0,0,0)\n\n") + data8);
  CHECK_THAT(m, Contains("space directions") && Contains("zero"));
  m = read_with(header("uchar", "2 2 2", "spacings: 1 0 1\n\n") + data8);
  CHECK_THAT(m, Contains("spacings") && Contains("'0'"));
  m = read_with(header("uchar", "2 2 2", "data file: slice%03d.raw 1 10 1\n"));
  CHECK_THAT(m, Contains("data file") && Contains("multiple"));
  m = read_with(header("uchar", "2 2 2", "data file: missing.raw\n"));
  CHECK_THAT(m, Contains("missing.raw") && Contains("cannot open"));
  m = read_with(header("uchar", "2 2 2", ""));  // no blank line, no data file
  CHECK_THAT(m, Contains("no data"));

  // Truncated and oversized payloads.
  m = read_with(header("uint16", "2 2 2", "\n") + data8);
  CHECK_THAT(m, Contains(p + ": truncated: expected 16 bytes, got 8"));
  m = read_with(header("uchar", "2 2 2", "\n") + data8 + "x");
  CHECK_THAT(m, Contains("too much data: expected 8 bytes, got 9"));
  write_bytes(dir.file("v.raw"), data8 + "extra");
  m = read_with(header("uchar", "2 2 2", "data file: v.raw\n"));
  CHECK_THAT(m, Contains(dir.file("v.raw")) && Contains("too much data") && Contains("5 extra"));
  write_bytes(dir.file("v.raw.gz"), iotest::gzip_stored(std::string(6, '\x02')));
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK(m == dir.file("v.raw.gz") + ": truncated: expected 8 bytes, got 6");
  write_bytes(dir.file("v.raw.gz"), iotest::gzip_stored(std::string(12, '\x02')));
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK_THAT(m, Contains("too much data"));
  const std::string gz = iotest::gzip_stored(data8);
  write_bytes(dir.file("v.raw.gz"), gz.substr(0, gz.size() - 6));
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK_THAT(m, Contains(dir.file("v.raw.gz")) && Contains("truncated"));
  std::string corrupt = gz;
  corrupt[10] = '\x07';  // invalid deflate block type
  write_bytes(dir.file("v.raw.gz"), corrupt);
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK_THAT(m, Contains(dir.file("v.raw.gz")) && Contains("corrupt gzip"));
  write_bytes(dir.file("v.raw.gz"), gz + "garbage");
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK_THAT(m, Contains("trailing garbage"));
  write_bytes(dir.file("v.raw.gz"), "definitely not gzip");
  m = read_with(header("uchar", "2 2 2", "data file: v.raw.gz\n", "gzip"));
  CHECK_THAT(m, Contains("corrupt"));

  // NaN / Inf voxels name the first bad voxel.
  std::vector<float> f(8, 1.0f);
  f[5] = std::numeric_limits<float>::quiet_NaN();
  f[6] = std::numeric_limits<float>::infinity();
  m = read_with(header("float", "2 2 2", "\n") + pack(f, false));
  CHECK_THAT(m, Contains(p) && Contains("voxel 5 (x=1, y=0, z=1) is NaN"));
  f[5] = 0;
  m = read_with(header("float", "2 2 2", "\n", "raw", "big") + pack(f, true));
  CHECK_THAT(m, Contains("voxel 6") && Contains("Inf"));
  std::vector<double> d(8, 1.0);
  d[3] = 1e300;
  m = read_with(header("double", "2 2 2", "\n") + pack(d, false));
  CHECK_THAT(m, Contains("voxel 3") && Contains("float range"));
}

TEST_CASE("parse_nrrd_header works on memory and throws only fwvr::Error", "[io][nrrd]") {
  CHECK_THROWS_AS(fwvr::parse_nrrd_header(""), fwvr::Error);
  CHECK_THROWS_AS(fwvr::parse_nrrd_header("NRRD0004\n"), fwvr::Error);
  const auto h = fwvr::parse_nrrd_header(header("float", "1 2 3", "data file: x.raw\n"));
  CHECK(h.data_file == "x.raw");
  CHECK(h.dims == std::array<std::size_t, 3>{1, 2, 3});
}

TEST_CASE("NRRD compressed payloads: one gzip member, two members, zlib, a wrong size is named", "[io][nrrd]") {
  // Streams made by hand (stored deflate blocks), so neither zlib nor libdeflate wrote them.
  // The whole-payload inflate (libdeflate where built with it) takes one intact stream of the
  // header's size; two members, a short or a long stream go to zlib's loop, which must give
  // the same voxels or name the fault.
  TempDir dir;
  const std::vector<float> values = {0.5f, -1.f, 2.f, 3.25f, -4.f, 5.f, 6.5f, -7.f, 8.f, 9.f, 10.f, -11.f};
  const std::string data = pack(values, false);
  const std::string head = header("float", "3 2 2", "\n", "gzip");
  auto read_with = [&](const std::string& name, const std::string& payload) {
    write_bytes(dir.file(name), head + payload);
    return fwvr::read_nrrd(dir.file(name));
  };
  for (const auto& [name, payload] : std::vector<std::pair<std::string, std::string>>{
           {"one.nrrd", iotest::gzip_stored(data)},
           {"two.nrrd", iotest::gzip_stored(data.substr(0, 20)) + iotest::gzip_stored(data.substr(20))},
           {"zlib.nrrd", iotest::zlib_stored(data)}}) {
    INFO(name);
    const fwvr::Volume v = read_with(name, payload);
    REQUIRE(v.voxels.size() == values.size());
    for (std::size_t i = 0; i < values.size(); ++i) CHECK(v.voxels[i] == values[i]);
  }
  const std::string shorter =
      error_of([&] { read_with("short.nrrd", iotest::gzip_stored(data.substr(0, 44))); }, ErrorKind::Data);
  CHECK_THAT(shorter, Contains("short.nrrd") && Contains("truncated"));
  const std::string longer =
      error_of([&] { read_with("long.nrrd", iotest::gzip_stored(data + "abcd")); }, ErrorKind::Data);
  CHECK_THAT(longer, Contains("long.nrrd") && Contains("too much data"));
}
