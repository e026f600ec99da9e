// No renderer returns a non-finite image: the last check before an image leaves the library.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "fwvr/error.hpp"
#include "render/fvr_impl.hpp"

TEST_CASE("a NaN or Inf pixel is an Error(Data) naming the method, the view and the count", "[finite]") {
  fwvr::Image im(4, 3);
  CHECK_NOTHROW(fwvr::detail::require_finite(im, "FVR", fwvr::View::degrees(30, 40)));
  im.at(1, 2) = std::numeric_limits<float>::quiet_NaN();
  im.at(2, 3) = std::numeric_limits<float>::infinity();
  try {
    fwvr::detail::require_finite(im, "FVR", fwvr::View::degrees(30, 40));
    FAIL("no error");
  } catch (const fwvr::Error& e) {
    const std::string m = e.what();
    CHECK(e.kind() == fwvr::ErrorKind::Data);
    CHECK(m.find("FVR image of view theta 30") != std::string::npos);
    CHECK(m.find("2 of 12 pixels") != std::string::npos);
  }
}
