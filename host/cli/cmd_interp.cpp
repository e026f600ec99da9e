// Algorithm 3 on the command line:
//   fwvr precompute VOLUME -o STACK.fwvs [--dtheta --dphi --levels --wavelet]
//   fwvr orbit VOLUME -o DIR [--stack FILE | --dtheta --dphi] [--path FILE | --sweep ...]
//   fwvr render VOLUME --method interp ... (run_interp_render, called by cmd_render.cpp)
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/cli_common.hpp"
#include "cli/cluster.hpp"
#include "cli/cmd_interp.hpp"
#include "cli/commands.hpp"
#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/validation.hpp"

namespace fwvr::cli {
namespace {

void add_stack_options(CLI::App& app, InterpSettings& s, bool with_stack) {
  if (with_stack) app.add_option("--stack", s.stack, "precomputed .fwvs stack (else built from --dtheta/--dphi)");
  app.add_option("--dtheta", s.dtheta, "θ increment of the stack in degrees (divides 90)")->capture_default_str();
  app.add_option("--dphi", s.dphi, "φ increment of the stack in degrees (divides 360)")->capture_default_str();
  app.add_option("--pole-refine", s.pole_refine,
                 "K: ring θ holds ⌈K |cos θ|⌉·Nφ azimuths (1 = the paper's regular grid)")
      ->capture_default_str();
  app.add_flag("--hemisphere", s.hemisphere,
               "store θ ≤ 90° only and mirror beyond (the paper's half-size stack; not exact at level M)");
  if (with_stack)
    app.add_option(
           "--view-interp", s.scheme,
           "view interpolation: bilinear (paper), cubic (Catmull-Rom) or aligned (in-plane rotation per node; pole)")
        ->capture_default_str();
}

// The stack for a renderer: loaded (geometry from the file unless --size/--pixel ask for
// another, which is refused) or built.
ViewStack obtain_stack(const InterpSettings& s, const RenderSettings& settings, FwvrRenderer& renderer,
                       const Volume& volume, ImageGeometry& geometry, bool progress) {
  // The stack lies on a (θ, φ) grid of the index axes; the commands re-store a volume whose
  // axes are permuted or flipped (VolumeOptions::axis_align); an oblique one would need an
  // in-plane resampling of every interpolated image, so it is refused.
  if (volume.world_direction() != kIdentity3)
    fail(ErrorKind::Usage, volume.source +
                               ": the view stack (precompute, orbit, --method interp) needs a volume whose "
                               "axes run along the world axes (one that only permutes or flips them is re-stored); "
                               "render this oblique one with --method fvr or fwvr");
  if (!s.stack.empty()) {
    ViewStack stack = ViewStack::load(renderer, volume, s.stack);
    ImageGeometry sg = stack.info().geometry;
    if (!settings.size.empty() || settings.pixel) {
      ImageGeometry want = settings.geometry(sg);
      if (want.width != sg.width || want.height != sg.height || want.pixel != sg.pixel)
        fail(ErrorKind::Usage, "--size/--pixel: the stack " + s.stack + " was built for " + std::to_string(sg.width) +
                                   "x" + std::to_string(sg.height) + " at " + std::to_string(sg.pixel) +
                                   "; rebuild it for another geometry");
    }
    geometry = sg;
    return stack;
  }
  geometry = settings.geometry(renderer.default_geometry());
  ViewStack::Progress report;
  if (progress)
    // A live counter on a terminal; on a pipe or log, one line per 10 %.
    report = [tty = isatty(STDERR_FILENO) != 0](int done, int total) {
      const int every = std::max(1, total / (tty ? 50 : 10));
      if (done != total && done % every != 0) return;
      if (tty)
        std::cerr << "\rprecompute: " << done << "/" << total << " views" << (done == total ? "\n" : "") << std::flush;
      else
        std::cerr << "precompute: " << done << "/" << total << " views\n";
    };
  // In an MPI job the ranks share the nodes and rank 0 holds the whole stack (cluster.hpp).
  return cluster::build_stack(renderer, volume, geometry, {s.dtheta, s.dphi, s.pole_refine, s.hemisphere},
                              cluster::primary() ? report : ViewStack::Progress());
}

nlohmann::json stack_json(const ViewStack& stack) {
  const auto& i = stack.info();
  return {{"ntheta", i.ntheta},
          {"nphi", i.nphi},
          {"dtheta_deg", i.dtheta() * 180.0 / 3.14159265358979323846},
          {"hemisphere", i.hemisphere},
          {"dphi_deg", 360.0 / i.nphi},
          {"pole_refine", i.pole_refine},
          {"nodes", i.nodes},
          {"ring_nphi", i.ring_nphi},
          {"slice_size", i.slice_size},
          {"coef_size", i.coef_size},
          {"levels", i.levels},
          {"wavelet", i.wavelet},
          {"bytes", i.bytes},
          {"build_ms", i.build_ms},
          {"geometry", {{"width", i.geometry.width}, {"height", i.geometry.height}, {"pixel", i.geometry.pixel}}}};
}

// ---- precompute ----
struct PrecomputeCommand {
  VolumeOptions volume;
  RenderSettings settings;
  InterpSettings view_interp;
  std::string output;
  bool json = false;
};

int run_precompute(const PrecomputeCommand& c) {
  std::optional<FwvrSession> holder;
  cluster::step([&] {  // each rank: device, volume, preprocessing (agreed in an MPI job)
    if (std::filesystem::path(c.output).extension() != ".fwvs")
      fail(ErrorKind::Usage, "-o " + c.output + ": the stack file must end in .fwvs");
    VolumeOptions aligned = c.volume;  // the stack's index axes must be the world axes
    aligned.axis_align = true;
    holder.emplace(aligned, c.settings);
  });
  auto& [spectrum, wavelet, fft, device, loaded, accuracy, renderer] = *holder;
  ImageGeometry geometry;
  InterpSettings s = c.view_interp;
  s.stack.clear();
  ViewStack stack = obtain_stack(s, c.settings, renderer, loaded.volume, geometry, true);
  const int built = int(stack.built_nodes().size());
  const double build_ms = stack.info().build_ms;
  // Rank 0 writes the file; every rank's share of the nodes and its build time go in the report.
  const auto parts = cluster::gather(nlohmann::json{{"nodes", built}, {"build_ms", build_ms}}.dump());
  double save_ms = 0;
  cluster::step([&] {
    if (!cluster::primary()) return;
    auto t0 = std::chrono::steady_clock::now();
    stack.save(c.output);
    save_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  });
  if (!cluster::primary()) return 0;
  nlohmann::json report = {{"command", "precompute"},
                           {"output", c.output},
                           {"stack", stack_json(stack)},
                           {"save_ms", save_ms},
                           {"accuracy_plan", to_json(accuracy)},
                           {"preprocess", to_json(renderer.fvr().preprocess_times())},
                           {"device", to_json(device.info())}};
  if (parts.size() > 1) {
    nlohmann::json ranks = nlohmann::json::array();
    for (const auto& p : parts) ranks.push_back(nlohmann::json::parse(p));
    report["ranks"] = ranks;
  }
  if (c.json)
    std::cout << report.dump(2) << "\n";
  else
    std::cout << c.output << ": " << stack.info().nodes << " views (" << stack.info().ntheta << " rings, "
              << stack.info().nphi << "+ azimuths) of " << stack.info().coef_size << "² C^" << stack.info().levels
              << " coefficients, " << double(stack.info().bytes) / 1048576.0 << " MiB, built in "
              << stack.info().build_ms << " ms" << (parts.size() > 1 ? " (rank 0's share)" : "") << "\n";
  return 0;
}

// ---- orbit ----
struct OrbitCommand {
  VolumeOptions volume;
  RenderSettings settings;
  InterpSettings view_interp;
  std::string output;
  std::string path_file;
  double theta = 90, phi_from = 0, phi_to = 90, phi_step = 3;
  bool json = false;
};

// Bounds of an orbit: frames in a path (file or sweep). Frames are streamed to disk as they
// come; only the contact sheet's cells (at most kSheetFrames) are held.
constexpr std::size_t kMaxPathFrames = 10000, kSheetFrames = 64;

std::vector<View> read_path(const std::string& file) {
  std::vector<View> path;
  for (const ViewAngles& v : read_views_file(file, kMaxPathFrames))
    path.push_back(View::degrees(v.theta_deg, std::fmod(std::fmod(v.phi_deg, 360.0) + 360.0, 360.0)));
  return path;
}

// The default path: a φ sweep, its frame count checked before a single View is made.
std::vector<View> sweep_path(double theta, double from, double to, double step) {
  validation::check_range(theta, 0, 180, "--theta", ErrorKind::Usage);
  validation::check_range(from, -1e6, 1e6, "--phi-from", ErrorKind::Usage);
  validation::check_range(to, from, 1e6, "--phi-to", ErrorKind::Usage);
  if (!std::isfinite(step) || !(step > 0))
    fail(ErrorKind::Usage, "--phi-step " + validation::number(step) + ": must be a positive finite angle");
  const double frames = std::floor((to - from) / step + 1e-9) + 1;
  if (!(frames <= double(kMaxPathFrames)))
    fail(ErrorKind::Usage, "--phi-step " + validation::number(step) + ": the sweep " + validation::number(from) + ".." +
                               validation::number(to) + " would have " + validation::number(frames) +
                               " frames (limit " + std::to_string(kMaxPathFrames) + ")");
  std::vector<View> path;
  for (std::size_t i = 0; i < std::size_t(frames); ++i) {
    const double p = from + double(i) * step;
    path.push_back(View::degrees(theta, std::fmod(std::fmod(p, 360.0) + 360.0, 360.0)));
  }
  return path;
}

// Frames side by side in rows of `per_row`, 4-pixel gaps.
Image contact_sheet(const std::vector<OrbitFrame>& frames, int per_row) {
  int w = 0, h = 0;
  for (auto& f : frames) {
    w = std::max(w, f.image.width);
    h = std::max(h, f.image.height);
  }
  const int gap = 4, n = int(frames.size()), rows = (n + per_row - 1) / per_row;
  Image sheet(per_row * (w + gap) - gap, rows * (h + gap) - gap);
  for (int i = 0; i < n; ++i) {
    const Image& im = frames[i].image;
    int x0 = (i % per_row) * (w + gap), y0 = (i / per_row) * (h + gap);
    // Centre smaller (native) frames in their cell.
    int ox = (w - im.width) / 2, oy = (h - im.height) / 2;
    for (int r = 0; r < im.height; ++r)
      for (int col = 0; col < im.width; ++col) sheet.at(y0 + oy + r, x0 + ox + col) = im.at(r, col);
  }
  return sheet;
}

int run_orbit(const OrbitCommand& c) {
  std::vector<View> path =
      c.path_file.empty() ? sweep_path(c.theta, c.phi_from, c.phi_to, c.phi_step) : read_path(c.path_file);
  ViewScheme scheme = parse_view_scheme(c.view_interp.scheme);
  VolumeOptions aligned = c.volume;  // the stack's index axes must be the world axes
  aligned.axis_align = true;
  FwvrSession session(aligned, c.settings);
  auto& [spectrum, wavelet, fft, device, loaded, accuracy, renderer] = session;
  ImageGeometry geometry;
  ViewStack stack = obtain_stack(c.view_interp, c.settings, renderer, loaded.volume, geometry, true);
  namespace fs = std::filesystem;
  RunOutputs outputs;  // removed again unless the run succeeds (README: exit status)
  outputs.make_dirs(c.output);
  // One grey window for every frame: that of the first interpolated frame.
  double lo = 0, hi = 0;
  nlohmann::json frames = nlohmann::json::array();
  int index = 0;
  const std::size_t total = path.size() + std::size_t(renderer.levels()) + 1;
  const std::size_t stride = (total + kSheetFrames - 1) / kSheetFrames;
  std::vector<OrbitFrame> shown;  // at most kSheetFrames cells, evenly spaced over the frames
  auto on_frame = [&](const OrbitFrame& f) {
    if (std::size_t(index) % stride == 0) shown.push_back(f);
    if (index == 0) {
      auto [a, b] = std::minmax_element(f.image.pixels.begin(), f.image.pixels.end());
      lo = *a;
      hi = *b;
    }
    char name[64];
    std::snprintf(name, sizeof name, "frame_%04d", index);
    std::string base = (fs::path(c.output) / name).string();
    write_png(base + ".png", f.image, lo, hi);
    outputs.wrote(base + ".png");
    write_npy(base + ".npy", f.image);
    outputs.wrote(base + ".npy");
    constexpr double kDeg = 180.0 / 3.14159265358979323846;
    frames.push_back({{"index", index},
                      {"theta_deg", f.view.theta * kDeg},
                      {"phi_deg", f.view.phi * kDeg},
                      {"kind", f.moving ? "interpolated" : "refinement"},
                      {"level", f.level},
                      {"ms", f.ms},
                      {"width", f.image.width},
                      {"height", f.image.height},
                      {"outputs", {base + ".png", base + ".npy"}}});
    ++index;
  };
  auto all = replay_orbit(stack, renderer, path, c.settings.native, scheme, on_frame, /*keep_images=*/false);
  std::string sheet = (fs::path(c.output) / "contact_sheet.png").string();
  write_png(sheet, contact_sheet(shown, 8), lo, hi);
  outputs.wrote(sheet);
  nlohmann::json report = {{"command", "orbit"},
                           {"view_interp", view_scheme_name(scheme)},
                           {"native", c.settings.native},
                           {"stack", stack_json(stack)},
                           {"device", to_json(device.info())},
                           {"accuracy_plan", to_json(accuracy)},
                           {"preprocess", to_json(renderer.fvr().preprocess_times())},
                           {"contact_sheet", sheet},
                           {"frames", frames}};
  const std::string timings = (fs::path(c.output) / "timings.json").string();
  write_text_file(timings, report.dump(2) + "\n");
  outputs.wrote(timings);
  outputs.keep();
  if (c.json)
    std::cout << report.dump(2) << "\n";
  else {
    std::vector<double> moving;
    for (auto& f : all)
      if (f.moving) moving.push_back(f.ms);
    std::sort(moving.begin(), moving.end());
    std::cout << c.output << ": " << all.size() << " frames (" << moving.size() << " interpolated, median "
              << moving[moving.size() / 2] << " ms; " << all.size() - moving.size() << " refinement steps at rest)\n";
  }
  return 0;
}

}  // namespace

void InterpSettings::add(CLI::App& app) { add_stack_options(app, *this, true); }

ViewStack load_or_build_stack(const InterpSettings& interp, const RenderSettings& settings, FwvrRenderer& renderer,
                              const Volume& volume, ImageGeometry& geometry) {
  return obtain_stack(interp, settings, renderer, volume, geometry, true);
}

int run_interp_render(const RenderSettings& settings, const InterpSettings& interp, const LoadedVolume& loaded,
                      Device& device, const std::vector<std::pair<double, double>>& views,
                      const std::vector<std::string>& outputs, bool json, const std::string& timings_path,
                      RunOutputs& run_outputs) {
  SpectrumOptions spectrum = settings.spectrum();
  WaveletOptions wavelet = settings.wavelet_options();
  ViewScheme scheme = parse_view_scheme(interp.scheme);
  const AccuracyPlan accuracy =
      plan_accuracy_for(loaded.volume, spectrum, ImageGeometry{}, device.info(), settings.tol.has_value());
  FwvrRenderer renderer(device, loaded.volume, spectrum, wavelet, parse_fft_backend(settings.fft));
  if (settings.level != 0 && settings.level != renderer.levels())
    fail(ErrorKind::Usage,
         "--level " + std::to_string(settings.level) +
             ": --method interp renders the level-M approximation (M = " + std::to_string(renderer.levels()) + ")");
  ImageGeometry geometry;
  ViewStack stack = obtain_stack(interp, settings, renderer, loaded.volume, geometry, false);
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < views.size(); ++i) {
    InterpTimes t;
    Image image = stack.render(View::degrees(views[i].first, views[i].second), settings.native, scheme, &t);
    write_image(outputs[i], image);
    run_outputs.wrote(outputs[i]);
    frames.push_back({{"theta_deg", views[i].first},
                      {"phi_deg", views[i].second},
                      {"interp_ms", t.interp_ms},
                      {"fwr_ms", t.fwr_ms},
                      {"ifft_ms", t.ifft_ms},
                      {"total_ms", t.total_ms},
                      {"output", outputs[i]}});
  }
  nlohmann::json report = {
      {"command", "render"},
      {"method", "interp"},
      {"view_interp", view_scheme_name(scheme)},
      {"volume", to_json(loaded)},
      {"wavelet", {{"wavelet", renderer.wavelet()}, {"levels", renderer.levels()}, {"native", settings.native}}},
      {"image", to_json(geometry)},
      {"stack", stack_json(stack)},
      {"device", to_json(device.info())},
      {"accuracy_plan", to_json(accuracy)},
      {"preprocess", to_json(renderer.fvr().preprocess_times())},
      {"frames", frames}};
  if (!timings_path.empty()) {
    write_text_file(timings_path, report.dump(2) + "\n");
    run_outputs.wrote(timings_path);
  }
  run_outputs.keep();
  if (json) std::cout << report.dump(2) << "\n";
  return 0;
}

void add_precompute_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("precompute",
                                  "Algorithm 3 preprocessing: the (θ, φ) stack of level-M coefficients → STACK.fwvs");
  auto c = std::make_shared<PrecomputeCommand>();
  c->volume.add(*cmd);
  cmd->add_option("-o,--output", c->output, "stack file (.fwvs)")->required();
  add_stack_options(*cmd, c->view_interp, false);
  c->settings.add_wavelet(*cmd);
  c->settings.views_hint = kInteractiveViews;  // the stack family plans alike (fwvr/accuracy.hpp)
  c->settings.add_common(*cmd);
  cmd->add_flag("--json", c->json, "print the stack's size and build time as JSON");
  cmd->callback([&run, c] { run = [c] { return run_precompute(*c); }; });
}

void add_orbit_command(CLI::App& root, Action& run) {
  auto* cmd =
      root.add_subcommand("orbit", "interaction replay: interpolated frames along a path, then refinement at rest");
  auto c = std::make_shared<OrbitCommand>();
  c->volume.add(*cmd);
  cmd->add_option("-o,--output", c->output, "output directory (frame_NNNN.png/.npy, contact_sheet.png, timings.json)")
      ->required();
  c->view_interp.add(*cmd);
  cmd->add_option("--path", c->path_file,
                  "file of 'θ φ' lines (degrees), one per frame; the last is where the motion stops");
  cmd->add_option("--theta", c->theta, "default path: θ of the φ sweep (degrees)")->capture_default_str();
  cmd->add_option("--phi-from", c->phi_from, "default path: first φ")->capture_default_str();
  cmd->add_option("--phi-to", c->phi_to, "default path: last φ")->capture_default_str();
  cmd->add_option("--phi-step", c->phi_step, "default path: φ step per frame")->capture_default_str();
  c->settings.add_wavelet(*cmd);
  cmd->add_flag("--native", c->settings.native, "frames at their level's own resolution");
  c->settings.views_hint = kInteractiveViews;  // the stack family plans alike (fwvr/accuracy.hpp)
  c->settings.add_common(*cmd);
  cmd->add_flag("--json", c->json, "print the report as JSON too");
  cmd->callback([&run, c] { run = [c] { return run_orbit(*c); }; });
}

}  // namespace fwvr::cli
