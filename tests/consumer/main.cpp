// Consumer smoke test of the installed fwvr package: open a device, render the
// 32³ Gaussian phantom at one view and compare it with the phantom's exact projection.
// Exit 0 when rel_l2 ≤ 1e-2, 1 when the image is worse, 2 on an fwvr::Error.
#include <cstdio>
#include <exception>

#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"

int main() {
  try {
    fwvr::Phantom phantom;
    fwvr::Volume volume;
    if (!fwvr::parse_phantom_spec("phantom:gaussians:32", phantom, volume)) {
      std::fprintf(stderr, "consumer: phantom:gaussians:32 not recognised\n");
      return 1;
    }
    fwvr::Device device = fwvr::Device::open();
    fwvr::FvrRenderer renderer(device, volume, {});
    const fwvr::ImageGeometry geometry = renderer.default_geometry();
    const fwvr::View view = fwvr::View::degrees(30, 40);
    const fwvr::Image image = renderer.render(view, geometry);
    const fwvr::Image exact = phantom.project(view, geometry);
    const double err = fwvr::rel_l2(image, exact);
    std::printf("consumer: device '%s', %dx%d image, rel_l2 vs exact projection %.3g\n",
                device.info().name.c_str(), image.width, image.height, err);
    if (!(err <= 1e-2)) {
      std::fprintf(stderr, "consumer: rel_l2 %.3g exceeds 1e-2\n", err);
      return 1;
    }
    return 0;
  } catch (const fwvr::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
