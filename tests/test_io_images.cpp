// Image writers (.npy, .pfm, .png), read_npy_image, write_image dispatch, atomic output.
#include <catch2/catch.hpp>

#include <cmath>

#include "test_io_helpers.hpp"

using Catch::Matchers::Contains;
using fwvr::ErrorKind;
using iotest::error_of;
using iotest::TempDir;

namespace {

fwvr::Image test_image() {
  fwvr::Image img(4, 3);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) img.at(r, c) = static_cast<float>(10 * r + c) - 5.5f;
  return img;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(s[at + k]);
  return v;
}

}  // namespace

TEST_CASE("write_npy -> read_npy_image round trip, float32 shape (H, W)", "[io][image]") {
  TempDir dir;
  const fwvr::Image img = test_image();
  const std::string p = dir.file("img.npy");
  fwvr::write_npy(p, img);
  const std::string bytes = iotest::read_bytes(p);
  CHECK(bytes.find("'descr': '<f4'") != std::string::npos);
  CHECK(bytes.find("'shape': (3, 4)") != std::string::npos);
  CHECK(bytes.find("'fortran_order': False") != std::string::npos);
  CHECK(bytes.size() == 128 + 4 * 12);  // header padded to 64 bytes
  const fwvr::Image back = fwvr::read_npy_image(p);
  CHECK(back.width == 4);
  CHECK(back.height == 3);
  CHECK(back.pixels == img.pixels);
  // float64 images and a 3-D file rejected as an image.
  const std::string p3 = dir.file("vol.npy");
  const std::string dict3 = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2, 2), }\n";
  iotest::write_bytes(
      p3, std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(dict3.size()) + '\0' + dict3 + std::string(64, '\0'));
  std::string m = error_of([&] { fwvr::read_npy_image(p3); }, ErrorKind::Data);
  CHECK_THAT(m, Contains(p3) && Contains("shape"));
  const std::string p2 = dir.file("d.npy");
  const std::vector<double> dv{1.5, -2.5, 3.0, 4.0, 5.0, 6.0};
  const std::string dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }";
  iotest::write_bytes(p2, std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(dict.size() + 1) + '\0' + dict +
                              "\n" + iotest::pack(dv, false));
  const fwvr::Image d = fwvr::read_npy_image(p2);
  CHECK(d.width == 3);
  CHECK(d.height == 2);
  CHECK(d.at(1, 0) == 4.0f);
  CHECK(d.at(0, 1) == -2.5f);
}

TEST_CASE("write_pfm: grey Pf, little-endian scale, bottom row first", "[io][image]") {
  TempDir dir;
  const fwvr::Image img = test_image();
  const std::string p = dir.file("img.pfm");
  fwvr::write_pfm(p, img);
  const std::string bytes = iotest::read_bytes(p);
  const std::string head = "Pf\n4 3\n-1.0\n";
  REQUIRE(bytes.size() == head.size() + 4 * 12);
  CHECK(bytes.substr(0, head.size()) == head);
  for (int fr = 0; fr < 3; ++fr)
    for (int c = 0; c < 4; ++c) {
      float v;
      std::memcpy(&v, bytes.data() + head.size() + 4 * (fr * 4 + c), 4);
      CHECK(v == img.at(2 - fr, c));
    }
}

TEST_CASE("write_png: 8-bit grey, windowed", "[io][image]") {
  TempDir dir;
  const fwvr::Image img = test_image();
  const std::string p = dir.file("img.png");
  fwvr::write_png(p, img);  // window = image min/max
  const std::string bytes = iotest::read_bytes(p);
  REQUIRE(bytes.size() > 33);
  CHECK(bytes.substr(0, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
  CHECK(bytes.substr(12, 4) == "IHDR");
  CHECK(be32(bytes, 16) == 4);
  CHECK(be32(bytes, 20) == 3);
  CHECK(static_cast<int>(bytes[24]) == 8);  // bit depth
  CHECK(static_cast<int>(bytes[25]) == 0);  // colour type grey
  fwvr::write_png(dir.file("w.png"), img, -100.0, 100.0);
  CHECK(iotest::fs::exists(dir.file("w.png")));
  fwvr::Image flat(2, 2);  // constant image: min == max must not divide by zero
  fwvr::write_png(dir.file("flat.png"), flat);
  CHECK(iotest::fs::exists(dir.file("flat.png")));
}

TEST_CASE("write_image dispatches by extension, failures leave no file", "[io][image][errors]") {
  TempDir dir;
  const fwvr::Image img = test_image();
  for (const char* name : {"a.npy", "a.pfm", "a.png", "UPPER.NPY"}) {
    fwvr::write_image(dir.file(name), img);
    CHECK(iotest::fs::exists(dir.file(name)));
  }
  std::string m = error_of([&] { fwvr::write_image(dir.file("a.tiff"), img); }, ErrorKind::Usage);
  CHECK_THAT(m, Contains("a.tiff") && Contains("'.tiff'"));
  CHECK_FALSE(iotest::fs::exists(dir.file("a.tiff")));
  const std::string missing = dir.file("no/such/dir/out.npy");
  m = error_of([&] { fwvr::write_npy(missing, img); }, ErrorKind::Other);
  CHECK_THAT(m, Contains(missing));
  fwvr::Image broken(3, 3);
  broken.pixels.resize(4);
  error_of([&] { fwvr::write_pfm(dir.file("broken.pfm"), broken); }, ErrorKind::Other);
  CHECK_FALSE(iotest::fs::exists(dir.file("broken.pfm")));
  // An existing file is replaced whole, and no temporary file is left.
  fwvr::write_npy(dir.file("a.npy"), fwvr::Image(1, 1));
  CHECK(fwvr::read_npy_image(dir.file("a.npy")).pixels.size() == 1);
  for (const auto& e : iotest::fs::directory_iterator(dir.path()))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}
