// MetaImage (.mhd/.mha) reading: detached and LOCAL data, compression, types, failures.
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

std::string mhd(const std::string& type, const std::string& data_file, const std::string& extra = "",
                const std::string& dims = "3 2 2") {
  return "ObjectType = Image\nNDims = 3\nDimSize = " + dims + "\nElementSpacing = 0.5 0.75 2\n" + extra +
         "ElementType = " + type + "\nElementDataFile = " + data_file + "\n";
}

template <typename T>
void check_type(const TempDir& dir, const std::string& met, const std::string& canonical, const std::vector<T>& vals) {
  for (bool big : {false, true}) {
    INFO(met << (big ? " MSB" : " LSB"));
    const std::string raw = dir.file(canonical + (big ? "-be" : "-le") + ".raw");
    write_bytes(raw, pack(vals, big));
    const std::string hdr = dir.file(canonical + (big ? "-be" : "-le") + ".mhd");
    write_bytes(hdr, mhd(met, iotest::fs::path(raw).filename().string(),
                         big ? "BinaryDataByteOrderMSB = True\n" : "ElementByteOrderMSB = False\n"));
    const fwvr::Volume v = fwvr::load_volume_file(hdr);
    CHECK(v.stored_type == canonical);
    CHECK(v.dims == std::array<std::size_t, 3>{3, 2, 2});
    CHECK(v.spacing == std::array<double, 3>{0.5, 0.75, 2});
    REQUIRE(v.voxels.size() == vals.size());
    for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == static_cast<float>(vals[i]));
  }
}

}  // namespace

TEST_CASE("MetaImage: every element type and byte order (.mhd + .raw)", "[io][metaimage]") {
  TempDir dir;
  check_type<std::uint8_t>(dir, "MET_UCHAR", "uint8", {0, 1, 2, 3, 4, 5, 6, 7, 128, 200, 254, 255});
  check_type<std::int8_t>(dir, "MET_CHAR", "int8", {-128, -1, 0, 1, 2, 3, 4, 5, 6, 7, 100, 127});
  check_type<std::uint16_t>(dir, "MET_USHORT", "uint16", {0, 1, 2, 3, 4, 5, 6, 7, 258, 3272, 40000, 65535});
  check_type<std::int16_t>(dir, "MET_SHORT", "int16", {-32768, -1024, -1, 0, 1, 2, 3, 4, 5, 6, 2986, 32767});
  check_type<std::uint32_t>(dir, "MET_UINT", "uint32", {0, 1, 2, 3, 4, 5, 6, 7, 65536, 16777216, 4000000000u, 9});
  check_type<std::int32_t>(dir, "MET_INT", "int32", {-2147483647 - 1, -5, 0, 5, 70000, 2147483647, 1, 2, 3, 4, 5, 6});
  check_type<float>(dir, "MET_FLOAT", "float", {-1.5f, 0.0f, 1e-30f, 3.25f, 1e30f, -7.0f, 0.1f, 2, 3, 4, 5, 6});
  check_type<double>(dir, "MET_DOUBLE", "double", {-1.5, 0.0, 1e-30, 3.25, 1e30, -7.0, 0.1, 2, 3, 4, 5, 6});
}

TEST_CASE("MetaImage: .mha with LOCAL zlib/gzip data, detached compressed data", "[io][metaimage]") {
  TempDir dir;
  const std::vector<std::int16_t> vals{-3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8};
  const std::string bytes = pack(vals, false);
  // Hand-made zlib stream (stored blocks) and gzip stream.
  write_bytes(dir.file("a.mha"), mhd("MET_SHORT", "LOCAL", "CompressedData = True\n") + iotest::zlib_stored(bytes));
  write_bytes(dir.file("b.mha"), mhd("MET_SHORT", "LOCAL", "CompressedData = True\n") + iotest::gzip_stored(bytes));
  write_bytes(dir.file("c.mha"), mhd("MET_SHORT", "LOCAL") + bytes);
  write_bytes(dir.file("data.zraw"), iotest::zlib_stored(bytes));
  write_bytes(dir.file("d.mhd"), mhd("MET_SHORT", "data.zraw",
                                     "CompressedData = True\nCompressedDataSize = 35\n"));  // the stream's true size: a
                                                                                            // lying one is refused
  write_bytes(dir.file("e.mhd"), mhd("MET_SHORT", "LOCAL", "ElementNumberOfChannels = 1\n") + bytes);
  write_bytes(dir.file("hs.raw"), "HEADER" + bytes);
  write_bytes(dir.file("f.mhd"), mhd("MET_SHORT", "hs.raw", "HeaderSize = 6\n"));
  for (const char* name : {"a.mha", "b.mha", "c.mha", "d.mhd", "e.mhd", "f.mhd"}) {
    INFO(name);
    const fwvr::Volume v = fwvr::load_volume_file(dir.file(name));
    REQUIRE(v.voxels.size() == vals.size());
    for (std::size_t i = 0; i < vals.size(); ++i) CHECK(v.voxels[i] == vals[i]);
    CHECK(v.source == dir.file(name));
  }
  // A really compressed zlib stream (deflate with Huffman codes) of float data.
  std::vector<float> f(3 * 2 * 2);
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = std::sin(static_cast<float>(i)) * 100.0f;
  write_bytes(dir.file("g.mha"),
              mhd("MET_FLOAT", "LOCAL", "CompressedData = True\n") + iotest::real_zlib_of_floats(dir, f));
  CHECK(fwvr::read_metaimage(dir.file("g.mha")).voxels == f);

  const fwvr::HeaderInfo h = fwvr::parse_metaimage_header(mhd("MET_SHORT", "LOCAL", "CompressedData = True\n"));
  CHECK(h.encoding == "zlib");
  CHECK(h.type == "int16");
  CHECK(h.data_file.empty());
  CHECK(h.data_offset == mhd("MET_SHORT", "LOCAL", "CompressedData = True\n").size());
}

TEST_CASE("MetaImage failure modes", "[io][metaimage][errors]") {
  TempDir dir;
  const std::string p = dir.file("bad.mha");
  const std::string data12(12, '\x01');
  auto read_with = [&](const std::string& text) {
    write_bytes(p, text);
    return error_of([&] { fwvr::read_metaimage(p); }, ErrorKind::Data);
  };
  std::string m;
  m = read_with("NDims = 2\nDimSize = 3 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + data12);
  CHECK_THAT(m, Contains(p) && Contains("NDims") && Contains("2"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "ElementNumberOfChannels = 3\n") + data12 + data12 + data12);
  CHECK_THAT(m, Contains("ElementNumberOfChannels") && Contains("3"));
  m = read_with(mhd("MET_BLOB", "LOCAL") + data12);
  CHECK_THAT(m, Contains("ElementType") && Contains("'MET_BLOB'"));
  m = read_with(mhd("MET_FLOAT_ARRAY", "LOCAL") + data12);
  CHECK_THAT(m, Contains("multi-component"));
  m = read_with("NDims = 3\nDimSize = 3 2 2\nElementType = MET_UCHAR\n");
  CHECK_THAT(m, Contains("ElementDataFile"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "", "3 2") + data12);
  CHECK_THAT(m, Contains("DimSize") && Contains("'3 2'"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "", "3 0 2"));
  CHECK_THAT(m, Contains("zero dimension"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "", "100000 100000 100000"));
  CHECK_THAT(m, Contains("too large"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "CompressedData = Maybe\n") + data12);
  CHECK_THAT(m, Contains("CompressedData") && Contains("'Maybe'"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "ElementSpacing = 1 1 1\n") + data12);
  CHECK_THAT(m, Contains("duplicate") && Contains("ElementSpacing"));
  m = read_with(
      "NDims = 3\nDimSize = 3 2 2\nElementSpacing = 1 -1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" +
      data12);
  CHECK_THAT(m, Contains("ElementSpacing") && Contains("'-1'"));
  m = read_with(mhd("MET_UCHAR", "LOCAL") + data12.substr(0, 5));
  CHECK_THAT(m, Contains(p + ": truncated: expected 12 bytes, got 5"));
  m = read_with(mhd("MET_UCHAR", "LOCAL") + data12 + "++");
  CHECK_THAT(m, Contains("too much data") && Contains("2 extra"));
  m = read_with(mhd("MET_UCHAR", "LOCAL", "CompressedData = True\n") + "\x78\x9c garbage garbage");
  CHECK_THAT(m, Contains(p) && Contains("corrupt"));
  m = read_with(mhd("MET_UCHAR", "nothere.raw"));
  CHECK_THAT(m, Contains("nothere.raw") && Contains("cannot open"));
  m = read_with(mhd("MET_UCHAR", "LIST"));
  CHECK_THAT(m, Contains("ElementDataFile") && Contains("multiple"));
  m = read_with("ObjectType = Mesh\n" + mhd("MET_UCHAR", "LOCAL") + data12);
  CHECK_THAT(m, Contains("duplicate"));
  m = read_with("ObjectType = Mesh\nNDims = 3\nDimSize = 3 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" +
                data12);
  CHECK_THAT(m, Contains("ObjectType") && Contains("'Mesh'"));
  m = read_with("garbage line\n");
  CHECK_THAT(m, Contains("malformed"));
  std::vector<float> f(12, 2.0f);
  f[7] = -std::numeric_limits<float>::infinity();
  m = read_with(mhd("MET_FLOAT", "LOCAL") + pack(f, false));
  CHECK_THAT(m, Contains("voxel 7 (x=1, y=0, z=1) is -Inf"));
  // The same through the generic loader: data errors are ErrorKind::Data.
  write_bytes(dir.file("t.raw"), data12.substr(0, 3));
  write_bytes(dir.file("t.mhd"), mhd("MET_UCHAR", "t.raw"));
  m = error_of([&] { fwvr::load_volume_file(dir.file("t.mhd")); }, ErrorKind::Data);
  CHECK(m == dir.file("t.raw") + ": truncated: expected 12 bytes, got 3");
}
