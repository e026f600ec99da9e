#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

#include "cli/cli_common.hpp"
#include "cli/cmd_interp.hpp"
#include "cli/commands.hpp"
#include "cli/process_phases.hpp"
#include "cli/render_views.hpp"
#include "cli/run_outputs.hpp"
#include "fwvr/error.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/validation.hpp"

namespace fwvr::cli {
namespace {

struct RenderCommand {
  VolumeOptions volume;
  RenderSettings settings;
  InterpSettings interp;  // --method interp
  std::optional<double> theta, phi;
  std::string views_file;
  std::string output;
  bool json = false;
};

void check_angles(double theta, double phi, const std::string& where) {
  const ErrorKind kind = where.empty() ? ErrorKind::Usage : ErrorKind::Data;
  validation::check_range(theta, 0, 180, where + (where.empty() ? "--theta" : "theta"), kind);
  validation::check_range(phi, -1e6, 1e6, where + (where.empty() ? "--phi" : "phi"), kind);
}

std::vector<std::pair<double, double>> read_views(const std::string& path) {
  std::vector<std::pair<double, double>> views;
  for (const ViewAngles& v : read_views_file(path)) views.emplace_back(v.theta_deg, v.phi_deg);
  return views;
}

std::string output_path(const RenderCommand& c, std::size_t index, bool many) {
  if (!many) return c.output;
  char name[32];
  std::snprintf(name, sizeof name, "view_%04zu.npy", index);
  return (std::filesystem::path(c.output) / name).string();
}

void write_report(const RenderCommand& c, bool many, const nlohmann::json& report, RunOutputs& outputs) {
  if (many) {
    auto path = (std::filesystem::path(c.output) / "timings.json").string();
    write_text_file(path, report.dump(2) + "\n");
    outputs.wrote(path);
  }
  if (c.json) std::cout << report.dump(2) << "\n";
}

// --method raycast: the spatial-domain reference, same outputs and report layout.
int run_raycast(const RenderCommand& c, const std::vector<std::pair<double, double>>& views, const LoadedVolume& loaded,
                Device& device, RunOutputs& outputs) {
  // At most 1000 samples per voxel and at least one per diagonal: the kernel's sample
  // count stays a small int (a step of 1e-30 used to wrap it and return zeros with exit 0).
  if (c.settings.step != 0) {
    const auto& v = loaded.volume;
    validation::check_range(c.settings.step, 1e-3 * std::min({v.spacing[0], v.spacing[1], v.spacing[2]}),
                            validation::diagonal(v.dims, v.spacing), "--step", ErrorKind::Usage);
  }
  RaycastOptions options{c.settings.step, c.settings.cubic};
  RayCaster caster(device, loaded.volume, options);
  ImageGeometry geometry = c.settings.geometry(default_image_geometry(loaded.volume.dims, loaded.volume.spacing));
  const bool many = !c.views_file.empty();
  if (many) outputs.make_dirs(c.output);
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto t0 = std::chrono::steady_clock::now();
    double kernel_ms = 0;
    Image image = caster.render(View::degrees(views[i].first, views[i].second), geometry, &kernel_ms);
    double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::string path = output_path(c, i, many);
    write_image(path, image);
    outputs.wrote(path);
    frames.push_back({{"theta_deg", views[i].first},
                      {"phi_deg", views[i].second},
                      {"raycast_ms", kernel_ms},
                      {"total_ms", total},
                      {"output", path}});
  }
  nlohmann::json report = {
      {"command", "render"},
      {"method", "raycast"},
      {"volume", to_json(loaded)},
      {"settings", {{"step", caster.step()}, {"sampling", options.cubic ? "catmull-rom" : "trilinear"}}},
      {"image", to_json(geometry)},
      {"device", to_json(device.info())},
      {"preprocess", {{"upload_ms", caster.upload_ms()}}},
      {"frames", frames}};
  write_report(c, many, report, outputs);
  outputs.keep();
  return 0;
}

int run_render(const RenderCommand& c) {
  const bool many = !c.views_file.empty();
  if (!many && (!c.theta || !c.phi)) fail(ErrorKind::Usage, "render: --theta and --phi are required (or --views FILE)");
  if (many && (c.theta || c.phi)) fail(ErrorKind::Usage, "render: use either --views or --theta/--phi, not both");
  std::vector<std::pair<double, double>> views;
  if (many)
    views = read_views(c.views_file);
  else {
    check_angles(*c.theta, *c.phi, "");
    views.emplace_back(*c.theta, *c.phi);
  }
  if (!many) {
    auto ext = std::filesystem::path(c.output).extension().string();
    if (ext != ".npy" && ext != ".pfm" && ext != ".png")
      fail(ErrorKind::Usage, "-o " + c.output + ": unknown image extension (use .npy, .pfm or .png)");
  }
  RenderSettings settings = c.settings;
  settings.views_hint = double(views.size());
  SpectrumOptions spectrum_options = settings.spectrum();
  FftBackend fft = parse_fft_backend(c.settings.fft);

  const bool wavelet = c.settings.method == "fwvr";
  const bool raycast = c.settings.method == "raycast";
  WaveletOptions wavelet_options = c.settings.wavelet_options();

  Device device = Device::open(c.settings.device);
  process_phases().mark("device_open");
  // The plan is checked from the header before any voxel is read (the ray caster keeps no
  // spectrum: only its image geometry is checked).
  const PlanRequest plan{&c.settings, raycast ? nullptr : &device.info()};
  auto loaded = load_volume(c.volume, &plan);
  process_phases().mark("volume_load");
  RunOutputs outputs;  // removed again unless the run succeeds (README: exit status)
  if (raycast) return run_raycast(c, views, loaded, device, outputs);
  if (c.settings.method == "interp") {
    if (many) outputs.make_dirs(c.output);
    std::vector<std::string> paths;
    for (std::size_t i = 0; i < views.size(); ++i) paths.push_back(output_path(c, i, many));
    return run_interp_render(c.settings, c.interp, loaded, device, views, paths, c.json,
                             many ? (std::filesystem::path(c.output) / "timings.json").string() : std::string(),
                             outputs);
  }
  const AccuracyPlan accuracy =
      plan_accuracy_for(loaded.volume, spectrum_options,
                        c.settings.geometry(default_image_geometry(loaded.volume.dims, loaded.volume.spacing)),
                        device.info(), c.settings.tol.has_value());
  std::unique_ptr<FvrRenderer> fvr_owner;
  std::unique_ptr<FwvrRenderer> fwvr;
  if (wavelet)
    fwvr = std::make_unique<FwvrRenderer>(device, loaded.volume, spectrum_options, wavelet_options, fft);
  else
    fvr_owner = std::make_unique<FvrRenderer>(device, loaded.volume, spectrum_options, fft);
  FvrRenderer& renderer = wavelet ? fwvr->fvr() : *fvr_owner;
  process_phases().mark("preprocess");
  ImageGeometry geometry = c.settings.geometry(renderer.default_geometry());
  if (wavelet && (c.settings.level < 0 || c.settings.level > fwvr->levels()))
    fail(ErrorKind::Usage, "--level " + std::to_string(c.settings.level) + ": must be 0.." +
                               std::to_string(fwvr->levels()) + " (--levels)");

  nlohmann::json frames = nlohmann::json::array();
  nlohmann::json batch = nullptr;
  std::filesystem::path dir(c.output);
  if (many) outputs.make_dirs(dir);
  if (many && !wavelet) {
    std::vector<std::string> paths;
    for (std::size_t i = 0; i < views.size(); ++i) paths.push_back(output_path(c, i, many));
    frames = render_views_pipelined(renderer, views, geometry, paths, outputs, batch);
  }
  for (std::size_t i = 0; i < views.size() && (wavelet || !many); ++i) {
    View view = View::degrees(views[i].first, views[i].second);
    Image image;
    nlohmann::json f;
    if (wavelet) {
      WaveletTimes times;
      image = fwvr->render(view, geometry, c.settings.level, c.settings.native, &times);
      f = to_json(times);
    } else {
      FrameTimes times;
      image = renderer.render(view, geometry, &times);
      f = to_json(times);
    }
    std::string path = output_path(c, i, many);
    write_image(path, image);
    outputs.wrote(path);
    f["theta_deg"] = views[i].first;
    f["phi_deg"] = views[i].second;
    f["output"] = path;
    frames.push_back(f);
  }
  nlohmann::json report = {{"command", "render"},
                           {"method", c.settings.method},
                           {"volume", to_json(loaded)},
                           {"settings",
                            {{"interp", interp_name(spectrum_options.interp)},
                             {"pad", spectrum_options.pad},
                             {"pad_axes", spectrum_options.pad_axes},
                             {"es_beta", renderer.spectrum().es_beta},
                             {"deapodize", spectrum_options.deapodize},
                             {"prefilter", spectrum_options.prefilter},
                             {"taper_planes", spectrum_options.taper_planes},
                             {"fft", fft_backend_name(renderer.fft_backend())}}},
                           {"wavelet", wavelet ? nlohmann::json{{"wavelet", fwvr->wavelet()},
                                                                {"levels", fwvr->levels()},
                                                                {"level", c.settings.level},
                                                                {"native", c.settings.native},
                                                                {"pyramidal", c.settings.pyramidal}}
                                               : nlohmann::json(nullptr)},
                           {"image",
                            {{"width", geometry.width},
                             {"height", geometry.height},
                             {"pixel", geometry.pixel},
                             {"fft_size", renderer.plan_info(geometry).fft_size}}},
                           {"device", to_json(device.info())},
                           {"spectrum", to_json(renderer.spectrum())},
                           {"accuracy_plan", to_json(accuracy)},
                           {"preprocess", to_json(renderer.preprocess_times())},
                           {"frames", frames}};
  if (!batch.is_null()) report["batch"] = batch;
  process_phases().mark("frames_and_output");
  const SetupTimes setup = renderer.setup_times();
  process_phases().detail("programs", setup.programs_ms);
  process_phases().detail("fft_plans", setup.fft_plans_ms);
  report["process"] = process_phases().to_json();
  write_report(c, many, report, outputs);
  outputs.keep();
  return 0;
}

}  // namespace

void add_render_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("render", "render X-ray images (line integrals) of a volume");
  auto c = std::make_shared<RenderCommand>();
  c->volume.add(*cmd);
  c->settings.add(*cmd);
  c->interp.add(*cmd);
  cmd->add_option("--theta", c->theta, "polar angle θ in degrees, [0, 180]");
  cmd->add_option("--phi", c->phi, "azimuth φ in degrees");
  cmd->add_option("--views", c->views_file,
                  "file of 'θ φ' lines (degrees): writes OUT/view_NNNN.npy and OUT/timings.json");
  cmd->add_option("-o,--output", c->output, "output image (.npy .pfm .png) or, with --views, a directory")->required();
  cmd->add_flag("--json", c->json, "print settings, device and per-stage timings as one JSON object");
  cmd->callback([&run, c] { run = [c] { return run_render(*c); }; });
}

}  // namespace fwvr::cli
