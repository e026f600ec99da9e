// The main job of the README: render the built-in phantom and, when ../shared/data is
// present, the real CT heads, to PNG at a few views.
#include <filesystem>
#include <iostream>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"

namespace fwvr::cli {
namespace {

struct DemoCommand {
  std::string output = "demo-out";
  std::string data = "../shared/data";
  std::string device;
  double tol = 1e-3;
};

// The options the planner chooses for `volume` at --tol over the demo's views, printed.
SpectrumOptions planned(const DemoCommand& c, const Volume& volume, const Device& device, std::size_t views) {
  SpectrumOptions o;
  o.tolerance = c.tol;
  o.plan_kernel = o.plan_pad = true;
  o.expected_views = double(views);
  AccuracyPlan plan = plan_accuracy_for(volume, o, ImageGeometry{}, device.info());
  std::cout << volume.source << ": --tol " << c.tol << " plans " << spectrum_kernel_name(o.kernel) << ", padded "
            << plan.padded[0] << "x" << plan.padded[1] << "x" << plan.padded[2] << ", predicted rel. L2 "
            << plan.predicted_error << "\n";
  return o;
}

int run_demo(const DemoCommand& c) {
  namespace fs = std::filesystem;
  fs::create_directories(c.output);
  if (!(c.tol > 0 && c.tol < 1)) fail(ErrorKind::Usage, "--tol " + std::to_string(c.tol) + ": must be > 0 and < 1");
  Device device = Device::open(c.device);
  std::cout << "device: " << device.info().platform << " / " << device.info().name << "\n";
  const std::pair<double, double> views[] = {{90, 0}, {90, 90}, {0, 0}, {60, 30}};

  // Phantoms, each against its exact projection. The Gaussian blobs are smooth, so the
  // error is FVR's own; the Shepp-Logan head is sharp-edged, and sampling it on a grid
  // (not FVR) dominates its difference from the continuous projection.
  for (const char* spec : {"phantom:gaussians:128", "phantom:shepp-logan:128"}) {
    Phantom phantom;
    Volume volume;
    parse_phantom_spec(spec, phantom, volume);
    FvrRenderer fvr(device, volume, planned(c, volume, device, std::size(views)));
    auto geometry = fvr.default_geometry();
    for (auto [t, p] : views) {
      FrameTimes times;
      View view = View::degrees(t, p);
      Image image = fvr.render(view, geometry, &times);
      Image exact = phantom.project(view, geometry);
      char name[64];
      std::snprintf(name, sizeof name, "%s_t%03.0f_p%03.0f.png", phantom.name.c_str(), t, p);
      write_png((fs::path(c.output) / name).string(), image);
      std::cout << name << ": " << times.total_ms << " ms, rel_l2 vs exact projection " << rel_l2(image, exact) << "\n";
    }
  }
  // Real CT heads.
  const std::pair<const char*, const char*> heads[] = {
      {"cthead", "ct_head_cthead_stanford_256x256x113_uint16le.nhdr"},
      {"invesalius", "ct_head_invesalius_0051_256x256x108_int16le.nhdr"}};
  for (auto [label, head] : heads) {
    fs::path path = fs::path(c.data) / head;
    if (!fs::exists(path)) {
      std::cout << path.string() << ": not present, skipped\n";
      continue;
    }
    VolumeOptions vo;
    vo.spec = path.string();
    auto loaded = load_volume(vo);
    FvrRenderer head_fvr(device, loaded.volume, planned(c, loaded.volume, device, std::size(views)));
    auto g = head_fvr.default_geometry();
    std::cout << head << ": preprocessing " << head_fvr.preprocess_times().total_ms << " ms\n";
    for (auto [t, p] : views) {
      FrameTimes times;
      Image image = head_fvr.render(View::degrees(t, p), g, &times);
      char name[96];
      std::snprintf(name, sizeof name, "%s_t%03.0f_p%03.0f.png", label, t, p);
      write_png((fs::path(c.output) / name).string(), image);
      std::cout << name << ": " << times.total_ms << " ms\n";
    }
  }
  std::cout << "images written to " << c.output << "/\n";
  return 0;
}

}  // namespace

void add_demo_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("demo", "render the Shepp-Logan phantom and (if present) the CT heads to PNG");
  auto c = std::make_shared<DemoCommand>();
  cmd->add_option("-o,--output", c->output, "output directory")->capture_default_str();
  cmd->add_option("--data", c->data, "directory with the CT heads")->capture_default_str();
  cmd->add_option("--device", c->device, "OpenCL device: index or name substring");
  cmd->add_option("--tol", c->tol, "target relative L2 error (the planner picks kernel and padding)")
      ->capture_default_str();
  cmd->callback([&run, c] { run = [c] { return run_demo(*c); }; });
}

}  // namespace fwvr::cli
