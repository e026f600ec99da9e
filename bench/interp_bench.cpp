// fwvr-interp-bench: the paper's Figs. 3–5 for Algorithm 3 (view interpolation) and its
// speed. For each stack (Δ, scheme, pole refinement K) and each view of two sweeps —
// θ = 90°, φ = 0..359° (Fig. 3), and φ fixed, θ = 0..180° (through the pole) — the
// interpolated level-M image (full size) against direct FWVR at level M: DESIGN.md grey
// L∞, RMS, within-5 and, at the worst view, the cumulative histogram (Fig. 4).
// Usage: fwvr-interp-bench [VOLUME] [--levels M] [--step DEG] [--deltas 5,10] [-o JSON]
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>

#include "fwvr/fwvr.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"

using namespace fwvr;
using Clock = std::chrono::steady_clock;
static double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

int main(int argc, char** argv) {
  CLI::App app{"fwvr-interp-bench: Algorithm 3 accuracy (Figs. 3-5) and speed"};
  std::string volume_path = std::string(FWVR_DATA_DIR) + "/ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
  int levels = 3;
  double step = 1.0, pole_phi = 45.0;
  std::vector<double> deltas{5, 10};
  std::string output = std::string(FWVR_SOURCE_DIR) + "/bench/results/interp.json";
  app.add_option("VOLUME", volume_path);
  app.add_option("--levels", levels);
  app.add_option("--step", step, "view step of the sweeps in degrees");
  app.add_option("--pole-phi", pole_phi, "φ of the θ sweep");
  app.add_option("--deltas", deltas)->delimiter(',');
  app.add_option("-o", output);
  CLI11_PARSE(app, argc, argv);

  Device device = Device::open();
  Volume volume = load_volume_file(volume_path, {});
  auto t0 = Clock::now();
  FwvrRenderer fwvr(device, volume, {}, WaveletOptions{"bspline4", levels});
  const double preprocess_ms = ms_since(t0);
  ImageGeometry g = fwvr.default_geometry();
  const int M = fwvr.levels();
  std::cerr << "volume " << volume.dims[0] << "x" << volume.dims[1] << "x" << volume.dims[2] << ", image " << g.width << "x" << g.height
            << ", slice " << fwvr.slice_size(g) << ", M = " << M << "\n";

  struct Sweep {
    std::string name;
    std::vector<View> views;
  };
  std::vector<Sweep> sweeps(2);
  sweeps[0].name = "phi_sweep_theta90";
  for (double p = 0; p < 360 - 1e-9; p += step) sweeps[0].views.push_back(View::degrees(90, p));
  sweeps[1].name = "theta_sweep_phi" + std::to_string(int(pole_phi));
  for (double t = 0; t <= 180 + 1e-9; t += step) sweeps[1].views.push_back(View::degrees(t, pole_phi));

  // Direct FWVR at level M for every view (the reference), and its time.
  std::vector<std::vector<Image>> exact(sweeps.size());
  std::vector<double> direct_full_ms, direct_native_ms;
  for (std::size_t s = 0; s < sweeps.size(); ++s)
    for (const View& v : sweeps[s].views) {
      auto t1 = Clock::now();
      fwvr.start(v, g);
      exact[s].push_back(fwvr.image(M, false));
      direct_full_ms.push_back(ms_since(t1));
    }
  for (int r = 0; r < 10; ++r) {
    auto t1 = Clock::now();
    fwvr.start(View::degrees(90, 7 + r), g);
    fwvr.image(M, true);
    direct_native_ms.push_back(ms_since(t1));
  }
  std::cerr << "direct FWVR level " << M << ": median " << median(direct_full_ms) << " ms full, " << median(direct_native_ms) << " ms native\n";

  nlohmann::json runs = nlohmann::json::array();
  struct Config {
    double delta;
    ViewScheme scheme;
    int refine;
  };
  std::vector<Config> configs;
  for (double d : deltas)
    for (int k : {1, 2})
      for (ViewScheme sc : {ViewScheme::bilinear, ViewScheme::cubic}) configs.push_back({d, sc, k});
  double last_delta = -1;
  int last_refine = -1;
  std::unique_ptr<ViewStack> stack;
  for (const Config& c : configs) {
    if (c.delta != last_delta || c.refine != last_refine) {
      stack = std::make_unique<ViewStack>(ViewStack::build(fwvr, volume, g, {c.delta, c.delta, c.refine}));
      last_delta = c.delta;
      last_refine = c.refine;
      std::cerr << "stack Δ = " << c.delta << "°, K = " << c.refine << ": " << stack->info().nodes << " nodes, "
                << double(stack->info().bytes) / 1048576.0 << " MiB, " << stack->info().build_ms << " ms\n";
    }
    nlohmann::json run = {{"delta_deg", c.delta}, {"scheme", view_scheme_name(c.scheme)}, {"pole_refine", c.refine},
                          {"nodes", stack->info().nodes}, {"stack_bytes", stack->info().bytes}, {"build_ms", stack->info().build_ms}};
    std::vector<double> full_ms, native_ms;
    for (std::size_t s = 0; s < sweeps.size(); ++s) {
      nlohmann::json linf = nlohmann::json::array(), rms = nlohmann::json::array(), w5 = nlohmann::json::array();
      double worst = -1;
      std::size_t worst_i = 0;
      GreyStats worst_stats;
      for (std::size_t i = 0; i < sweeps[s].views.size(); ++i) {
        InterpTimes t;
        Image im = stack->render(sweeps[s].views[i], false, c.scheme, &t);
        full_ms.push_back(t.total_ms);
        GreyStats gs = grey_stats(im, exact[s][i]);
        linf.push_back(gs.grey_linf);
        rms.push_back(gs.grey_rms);
        w5.push_back(gs.within5);
        if (gs.grey_linf > worst) {
          worst = gs.grey_linf;
          worst_i = i;
          worst_stats = gs;
        }
      }
      const View& wv = sweeps[s].views[worst_i];
      double min_w5 = 1;
      for (auto& x : w5) min_w5 = std::min(min_w5, x.get<double>());
      double max_rms = 0;
      for (auto& x : rms) max_rms = std::max(max_rms, x.get<double>());
      run[sweeps[s].name] = {{"grey_linf", linf}, {"grey_rms", rms}, {"within5", w5}, {"max_grey_linf", worst},
                             {"max_grey_rms", max_rms}, {"min_within5", min_w5},
                             {"worst_view_deg", {wv.theta * 180 / 3.14159265358979323846, wv.phi * 180 / 3.14159265358979323846}},
                             {"worst_within5", worst_stats.within5}, {"worst_cumulative", worst_stats.cumulative}};
      std::cerr << "  " << view_scheme_name(c.scheme) << " Δ " << c.delta << " K " << c.refine << " " << sweeps[s].name << ": max L∞ " << worst
                << ", max RMS " << max_rms << ", worst-view within5 " << worst_stats.within5 << ", min within5 " << min_w5 << "\n";
    }
    for (int r = 0; r < 50; ++r) {
      InterpTimes t;
      stack->render(View::degrees(90, 3.3 * r), true, c.scheme, &t);
      native_ms.push_back(t.total_ms);
    }
    run["frame_full_ms_median"] = median(full_ms);
    run["frame_native_ms_median"] = median(native_ms);
    run["speedup_native_vs_direct_native"] = median(direct_native_ms) / median(native_ms);
    run["speedup_full_vs_direct_full"] = median(direct_full_ms) / median(full_ms);
    std::cerr << "  frame: " << median(native_ms) << " ms native, " << median(full_ms) << " ms full\n";
    runs.push_back(run);
  }
  nlohmann::json report = {{"volume", volume_path}, {"dims", volume.dims}, {"levels", M},
                           {"image", {{"width", g.width}, {"height", g.height}, {"pixel", g.pixel}}},
                           {"slice_size", fwvr.slice_size(g)}, {"device", device.info().name}, {"preprocess_ms", preprocess_ms},
                           {"direct_full_ms_median", median(direct_full_ms)}, {"direct_native_ms_median", median(direct_native_ms)},
                           {"step_deg", step}, {"runs", runs}};
  std::ofstream(output) << report.dump(1) << "\n";
  std::cerr << "wrote " << output << "\n";
  return 0;
}
