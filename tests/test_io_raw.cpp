// Headerless raw volumes and load_volume_file dispatch.
#include <catch2/catch.hpp>

#include "test_io_helpers.hpp"

using Catch::Matchers::Contains;
using fwvr::ErrorKind;
using iotest::error_of;
using iotest::pack;
using iotest::TempDir;
using iotest::write_bytes;

TEST_CASE("raw: dims, type, spacing, endian, header bytes, .raw.gz", "[io][raw]") {
  TempDir dir;
  const std::vector<std::uint16_t> vals{0, 1, 2, 3, 4, 5, 1000, 3272, 65535, 9, 10, 11};
  fwvr::RawOptions o;
  o.dims = std::array<std::size_t, 3>{2, 3, 2};
  o.type = "uint16";
  o.spacing = std::array<double, 3>{0.9570312, 0.9570312, 1.5};
  write_bytes(dir.file("v.raw"), pack(vals, false));
  fwvr::Volume v = fwvr::load_volume_file(dir.file("v.raw"), o);
  CHECK(v.dims == *o.dims);
  CHECK(v.spacing == *o.spacing);
  CHECK(v.stored_type == "uint16");
  for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == vals[i]);

  o.big_endian = true;
  o.header_bytes = 3;
  o.spacing.reset();
  write_bytes(dir.file("be.raw.gz"), iotest::gzip_stored("abc" + pack(vals, true)));
  v = fwvr::load_volume_file(dir.file("be.raw.gz"), o);
  CHECK(v.spacing == std::array<double, 3>{1, 1, 1});
  for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == vals[i]);
  // Any extension with --dims/--type is read as raw.
  write_bytes(dir.file("v.dat"), "abc" + pack(vals, true));
  CHECK(fwvr::load_volume_file(dir.file("v.dat"), o).voxels.size() == vals.size());
}

TEST_CASE("raw failure modes", "[io][raw][errors]") {
  TempDir dir;
  const std::string p = dir.file("v.raw");
  write_bytes(p, std::string(24, '\0'));
  fwvr::RawOptions o;
  std::string m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains(p) && Contains("RawOptions::dims"));
  o.dims = std::array<std::size_t, 3>{2, 3, 2};
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("RawOptions::type"));
  o.type = "float16";
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("RawOptions::type") && Contains("'float16'"));
  o.type = "int16";
  o.dims = std::array<std::size_t, 3>{0, 3, 2};
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("zero"));
  o.dims = std::array<std::size_t, 3>{SIZE_MAX, SIZE_MAX, 2};
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("too large"));
  o.dims = std::array<std::size_t, 3>{2, 3, 3};
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Data);
  CHECK(m == p + ": truncated: expected 36 bytes, got 24");
  o.dims = std::array<std::size_t, 3>{2, 3, 1};
  m = error_of([&] { fwvr::load_volume_file(p, o); }, ErrorKind::Data);
  CHECK_THAT(m, Contains("too much data: expected 12 bytes, got 24"));
  const std::string gz = dir.file("file.raw.gz");
  write_bytes(gz, iotest::gzip_stored(std::string(10, '\0')));
  o.dims = std::array<std::size_t, 3>{2, 3, 2};
  m = error_of([&] { fwvr::load_volume_file(gz, o); }, ErrorKind::Data);
  CHECK(m == gz + ": truncated: expected 24 bytes, got 10");
  write_bytes(gz, std::string("\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03", 10) + " not deflate at all");
  m = error_of([&] { fwvr::load_volume_file(gz, o); }, ErrorKind::Data);
  CHECK_THAT(m, Contains(gz) && Contains("corrupt gzip"));
  m = error_of([&] { fwvr::load_volume_file(dir.file("absent.raw"), o); }, ErrorKind::Data);
  CHECK_THAT(m, Contains("absent.raw") && Contains("cannot open"));
  m = error_of([&] { fwvr::load_volume_file(dir.path().string() + "/", o); }, ErrorKind::Data);
  CHECK_THAT(m, Contains("not a regular file"));
}

TEST_CASE("load_volume_file: unknown extensions and misplaced raw options are usage errors", "[io][errors]") {
  TempDir dir;
  write_bytes(dir.file("v.xyz"), "hello");
  std::string m = error_of([&] { fwvr::load_volume_file(dir.file("v.xyz")); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("v.xyz") && Contains("unknown volume format"));
  fwvr::Volume v = iotest::ramp_volume(2, 2, 2);
  fwvr::write_nrrd(dir.file("v.nrrd"), v);
  fwvr::RawOptions o;
  o.type = "float";
  m = error_of([&] { fwvr::load_volume_file(dir.file("v.nrrd"), o); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("RawOptions") && Contains("header"));
}
