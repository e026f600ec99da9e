// fwvr progressive: Algorithm 2 for one view at rest — the level-M approximation first,
// then each refinement, as a client would show them; writes every level, a montage like
// the paper's Fig. 6 and cumulative stage timings like its Table I.
#include <algorithm>
#include <filesystem>
#include <iostream>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "cli/run_outputs.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/validation.hpp"

namespace fwvr::cli {
namespace {

struct ProgressiveCommand {
  VolumeOptions volume;
  RenderSettings settings;
  ViewFlags view;  // --theta/--phi or --view, --isocenter
  double theta = 90, phi = 0;
  std::string prefix;
  bool json = false;
};

// Levels side by side, 8-pixel gaps, one grey window for all (that of level 0).
Image montage(const std::vector<Image>& levels) {
  const int gap = 8;
  int w = 0, h = 0;
  for (auto& im : levels) {
    w += im.width + gap;
    h = std::max(h, im.height);
  }
  Image out(w - gap, h);
  int x0 = 0;
  for (auto& im : levels) {
    for (int r = 0; r < im.height; ++r)
      for (int c = 0; c < im.width; ++c) out.at(r, x0 + c) = im.at(r, c);
    x0 += im.width + gap;
  }
  return out;
}

int run_progressive(const ProgressiveCommand& command) {
  ProgressiveCommand c = command;
  c.view.resolve();
  if (!c.view.theta || !c.view.phi)
    fail(ErrorKind::Usage, "progressive: --theta and --phi (or --view NAME) are required");
  c.theta = *c.view.theta;
  c.phi = *c.view.phi;
  const std::optional<Vec3> iso = c.view.iso();
  validation::check_range(c.theta, 0, 180, "--theta", ErrorKind::Usage);
  validation::check_range(c.phi, -1e6, 1e6, "--phi", ErrorKind::Usage);
  if (c.prefix.empty()) fail(ErrorKind::Usage, "-o PREFIX: empty");
  FwvrSession session(c.volume, c.settings);
  auto& [spectrum, wavelet, fft, device, loaded, accuracy, renderer] = session;
  ImageGeometry geometry = c.settings.geometry(renderer.default_geometry());
  RunOutputs outputs;  // removed again unless the run succeeds (README: exit status)
  auto parent = std::filesystem::path(c.prefix).parent_path();
  if (!parent.empty()) outputs.make_dirs(parent);

  View view = View::degrees(c.theta, c.phi);
  view.isocenter = iso;
  WaveletTimes start = renderer.start(view, geometry);
  const int M = renderer.levels();
  std::vector<Image> images;
  std::vector<WaveletTimes> steps;
  for (int level = M; level >= 0; --level) {
    WaveletTimes t;
    images.push_back(renderer.image(level, c.settings.native, &t));
    steps.push_back(t);
  }
  const Image& finest = images.back();
  auto [lo, hi] = std::minmax_element(finest.pixels.begin(), finest.pixels.end());
  nlohmann::json levels = nlohmann::json::array();
  double cumulative = start.total_ms;
  for (int i = 0; i <= M; ++i) {
    int level = M - i;
    std::string base = c.prefix + "_L" + std::to_string(level);
    write_png(base + ".png", images[i], *lo, *hi);
    outputs.wrote(base + ".png");
    write_npy(base + ".npy", images[i]);
    outputs.wrote(base + ".npy");
    cumulative += steps[i].total_ms;
    nlohmann::json entry = to_json(steps[i]);
    entry["level"] = level;
    entry["cumulative_ms"] = cumulative;
    entry["width"] = images[i].width;
    entry["height"] = images[i].height;
    if (!c.settings.native) entry["rel_l2_vs_level0"] = rel_l2(images[i], finest);
    entry["outputs"] = {base + ".png", base + ".npy"};
    levels.push_back(entry);
    if (!c.json)
      std::cout << "level " << level << ": " << images[i].width << "x" << images[i].height << ", +" << steps[i].total_ms
                << " ms (cumulative " << cumulative << " ms)" << (c.settings.native ? "" : ", rel L2 vs level 0 ")
                << (c.settings.native ? "" : std::to_string(rel_l2(images[i], finest))) << "\n";
  }
  write_png(c.prefix + "_montage.png", montage(images), *lo, *hi);
  outputs.wrote(c.prefix + "_montage.png");
  outputs.keep();
  nlohmann::json report = {
      {"command", "progressive"},
      {"volume", to_json(loaded)},
      {"view", {{"theta_deg", c.theta}, {"phi_deg", c.phi}}},
      {"wavelet",
       {{"wavelet", renderer.wavelet()},
        {"levels", M},
        {"native", c.settings.native},
        {"pyramidal", c.settings.pyramidal}}},
      {"settings",
       {{"interp", spectrum_kernel_name(spectrum.kernel)}, {"pad", spectrum.pad}, {"deapodize", spectrum.deapodize}}},
      {"image",
       {{"width", geometry.width},
        {"height", geometry.height},
        {"pixel", geometry.pixel},
        {"slice_size", renderer.slice_size(geometry)}}},
      {"device", to_json(device.info())},
      {"accuracy_plan", to_json(accuracy)},
      {"preprocess", to_json(renderer.fvr().preprocess_times())},
      {"start", to_json(start)},
      {"levels", levels},
      {"montage", c.prefix + "_montage.png"}};
  if (c.json) std::cout << report.dump(2) << "\n";
  return 0;
}

}  // namespace

void add_progressive_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand(
      "progressive", "FWVR progressive refinement of one view: PREFIX_L<M>.png ... PREFIX_L0.png + montage");
  auto c = std::make_shared<ProgressiveCommand>();
  c->volume.add(*cmd);
  c->view.add(*cmd);
  cmd->add_option("-o,--output", c->prefix, "output prefix")->required();
  c->settings.add_common(*cmd);
  cmd->add_flag("--no-deapod", c->settings.no_deapodize, "no deapodisation");
  cmd->add_flag("--native", c->settings.native, "each level at its own resolution instead of full size");
  c->settings.add_wavelet(*cmd);
  cmd->add_flag("--json", c->json, "print settings, device and cumulative per-level timings as JSON");
  cmd->callback([&run, c] { run = [c] { return run_progressive(*c); }; });
}

}  // namespace fwvr::cli
