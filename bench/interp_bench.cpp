// fwvr-interp-bench: the paper's Figs. 3–5 for Algorithm 3 (view interpolation) and its
// speed, on the CThead at M = 3 and its 128³-class version (2×2×2 block means,
// bench_support's downsample2: 128×128×56, spacing 2:2:4 mm) at M = 2.
//
// For each stack (Δθ, Δφ, pole refinement K, whole sphere or the paper's hemisphere) and
// scheme, and each view of two sweeps — θ = 90°, φ = 0..359° (Fig. 3), and φ = 45°,
// θ = 0..180° (through the pole) — the interpolated level-M image (full size) against
// direct FWVR at level M: DESIGN.md grey L∞, RMS and within-5 per view; at the worst view
// (least within-5) the cumulative histogram (Fig. 4) and the difference image (Fig. 5,
// .npy in --diff-dir, drawn by plot_interp.py). Speed: interpolated frames (native, full)
// and direct FWVR frames measured in the same run.
//
// Usage: fwvr-interp-bench [--quick] [--step DEG] [--data DIR] [--out-dir DIR] [--diff-dir DIR]
//   full: bench/results/interp_cthead_M3.json, interp_cthead128_M2.json (≈ 4–8 min)
//   --quick (CI, ≈ 10 s): the 128³ volume only, Δ = 10°, bilinear, 7° view steps,
//           interp_quick.json.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include "bench_support.hpp"
#include "fwvr/fwvr.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"

using namespace fwvr;
using bench::Clock;
using bench::ms_since;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Sweep {
  std::string name;
  std::vector<View> views;
  std::vector<Image> exact;  // direct FWVR at level M, full size
};

struct StackConfig {
  std::string label;
  double dtheta, dphi;
  int refine;
  bool hemisphere;
  std::vector<ViewScheme> schemes;
  bool timed;  // measure frame times (the default stack)
};

// One image against its reference: the grey map of DESIGN.md (min(b) → 0, max(b) → 255)
// applied to a − b, for the difference images.
Image grey_difference(const Image& a, const Image& b) {
  auto [lo, hi] = std::minmax_element(b.pixels.begin(), b.pixels.end());
  const double scale = *hi > *lo ? 255.0 / (*hi - *lo) : 1.0;
  Image d(a.width, a.height);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) d.pixels[i] = float((a.pixels[i] - b.pixels[i]) * scale);
  return d;
}

nlohmann::json run_dataset(Device& device, const std::string& name, const Volume& volume, int levels, const std::vector<StackConfig>& configs,
                           double step, const std::string& diff_dir) {
  auto t0 = Clock::now();
  FwvrRenderer fwvr(device, volume, {}, WaveletOptions{"bspline4", levels});
  const double preprocess_ms = ms_since(t0);
  ImageGeometry g = fwvr.default_geometry();
  const int M = fwvr.levels();
  std::cerr << name << ": volume " << volume.dims[0] << "x" << volume.dims[1] << "x" << volume.dims[2] << ", image " << g.width << "x" << g.height
            << ", slice " << fwvr.slice_size(g) << ", M = " << M << "\n";

  std::vector<Sweep> sweeps(2);
  sweeps[0].name = "phi_sweep_theta90";
  for (double p = 0; p < 360 - 1e-9; p += step) sweeps[0].views.push_back(View::degrees(90, p));
  sweeps[1].name = "theta_sweep_phi45";
  for (double t = 0; t <= 180 + 1e-9; t += step) sweeps[1].views.push_back(View::degrees(t, 45));

  // The reference, and the time of a direct FWVR frame at level M (start + image).
  std::vector<double> direct_full_ms, direct_native_ms;
  for (Sweep& s : sweeps)
    for (const View& v : s.views) {
      auto t1 = Clock::now();
      fwvr.start(v, g);
      s.exact.push_back(fwvr.image(M, false));
      direct_full_ms.push_back(ms_since(t1));
    }
  for (int r = 0; r < 20; ++r) {
    auto t1 = Clock::now();
    fwvr.start(View::degrees(90, 7 + 3.3 * r), g);
    fwvr.image(M, true);
    direct_native_ms.push_back(ms_since(t1));
  }
  std::cerr << "  direct FWVR level " << M << ": median " << median(direct_full_ms) << " ms full, " << median(direct_native_ms) << " ms native\n";

  nlohmann::json runs = nlohmann::json::array();
  for (const StackConfig& c : configs) {
    ViewStack stack = ViewStack::build(fwvr, volume, g, {c.dtheta, c.dphi, c.refine, c.hemisphere});
    const auto& info = stack.info();
    std::cerr << "  stack " << c.label << ": " << info.nodes << " nodes, " << double(info.bytes) / 1048576.0 << " MiB, built in " << info.build_ms
              << " ms\n";
    for (ViewScheme scheme : c.schemes) {
      nlohmann::json run = {{"stack", c.label}, {"dtheta_deg", c.dtheta}, {"dphi_deg", c.dphi}, {"pole_refine", c.refine},
                            {"hemisphere", c.hemisphere}, {"scheme", view_scheme_name(scheme)}, {"nodes", info.nodes},
                            {"stack_bytes", info.bytes}, {"build_ms", info.build_ms}};
      std::vector<double> full_ms;
      for (const Sweep& s : sweeps) {
        std::vector<double> linf, rms, w5;
        std::size_t worst = 0;
        GreyStats worst_stats;
        worst_stats.within5 = 2;
        Image worst_image;
        for (std::size_t i = 0; i < s.views.size(); ++i) {
          InterpTimes t;
          Image im = stack.render(s.views[i], false, scheme, &t);
          full_ms.push_back(t.total_ms);
          GreyStats gs = grey_stats(im, s.exact[i]);
          linf.push_back(gs.grey_linf);
          rms.push_back(gs.grey_rms);
          w5.push_back(gs.within5);
          if (gs.within5 < worst_stats.within5) {
            worst = i;
            worst_stats = gs;
            worst_image = std::move(im);
          }
        }
        const View& wv = s.views[worst];
        std::string diff_file;
        if (!diff_dir.empty()) {
          diff_file = diff_dir + "/" + name + "_" + c.label + "_" + view_scheme_name(scheme) + "_" + s.name + ".npy";
          write_npy(diff_file, grey_difference(worst_image, s.exact[worst]));
        }
        run[s.name] = {{"grey_linf", linf},
                       {"grey_rms", rms},
                       {"within5", w5},
                       {"max_grey_linf", *std::max_element(linf.begin(), linf.end())},
                       {"max_grey_rms", *std::max_element(rms.begin(), rms.end())},
                       {"worst_view_deg", {wv.theta / kDeg, wv.phi / kDeg}},
                       {"worst_within5", worst_stats.within5},
                       {"worst_grey_linf", worst_stats.grey_linf},
                       {"worst_grey_rms", worst_stats.grey_rms},
                       {"worst_cumulative", worst_stats.cumulative},
                       {"worst_difference_npy", diff_file}};
        std::cerr << "    " << view_scheme_name(scheme) << " " << s.name << ": worst-view within5 " << 100 * worst_stats.within5 << " % at ("
                  << wv.theta / kDeg << ", " << wv.phi / kDeg << "), max L∞ " << run[s.name]["max_grey_linf"].get<double>() << ", max RMS "
                  << run[s.name]["max_grey_rms"].get<double>() << "\n";
      }
      run["frame_full_ms_median"] = median(full_ms);
      if (c.timed) {
        // Native frames at views off the sweeps (no cache effects from the sweep order).
        std::vector<double> native_ms;
        for (int r = 0; r < 100; ++r) {
          InterpTimes t;
          stack.render(View::degrees(90 - 0.7 * r, 3.3 * r), true, scheme, &t);
          native_ms.push_back(t.total_ms);
        }
        run["frame_native_ms_median"] = median(native_ms);
        run["speedup_native"] = median(direct_native_ms) / median(native_ms);
        run["speedup_full"] = median(direct_full_ms) / median(full_ms);
        std::cerr << "    frame: " << median(native_ms) << " ms native (" << run["speedup_native"].get<double>() << "x), " << median(full_ms)
                  << " ms full (" << run["speedup_full"].get<double>() << "x)\n";
      }
      runs.push_back(run);
    }
  }
  return {{"dataset", name},
          {"dims", volume.dims},
          {"spacing", volume.spacing},
          {"levels", M},
          {"image", {{"width", g.width}, {"height", g.height}, {"pixel", g.pixel}}},
          {"slice_size", fwvr.slice_size(g)},
          {"coef_size", fwvr.slice_size(g) >> M},
          {"device", device.info().name},
          {"preprocess_ms", preprocess_ms},
          {"direct_full_ms_median", median(direct_full_ms)},
          {"direct_native_ms_median", median(direct_native_ms)},
          {"step_deg", step},
          {"runs", runs}};
}

int real_main(int argc, char** argv) {
  CLI::App app{"fwvr-interp-bench: Algorithm 3 accuracy (Figs. 3-5) and speed"};
  std::string data = FWVR_DATA_DIR;
  std::string out_dir = std::string(FWVR_SOURCE_DIR) + "/bench/results";
  std::string diff_dir = (std::filesystem::temp_directory_path() / "fwvr-interp-diff").string();
  std::string device_sel;
  bool quick = false;
  double step = 1.0;
  app.add_flag("--quick", quick, "CI smoke: 128³ volume, Δ = 10°, bilinear, 7° view steps");
  app.add_option("--step", step, "view step of the sweeps in degrees (default 1, quick 7)");
  app.add_option("--data", data, "directory of the CT heads");
  app.add_option("--out-dir", out_dir, "where the JSON results go");
  app.add_option("--diff-dir", diff_dir, "where the worst-view difference images (.npy) go; empty: none");
  app.add_option("--device", device_sel);
  CLI11_PARSE(app, argc, argv);
  if (quick && app.count("--step") == 0) step = 7.0;  // off the 10° nodes, 52 + 26 views

  auto t0 = Clock::now();
  Device device = Device::open(device_sel);
  Volume head = load_volume_file(data + "/ct_head_cthead_stanford_256x256x113_uint16le.nhdr", {});
  if (!diff_dir.empty()) std::filesystem::create_directories(diff_dir);
  const auto S = [](std::initializer_list<ViewScheme> l) { return std::vector<ViewScheme>(l); };
  const ViewScheme bl = ViewScheme::bilinear, cr = ViewScheme::cubic;
  struct Dataset {
    std::string name;
    Volume volume;
    int levels;
    std::vector<StackConfig> configs;
  };
  std::vector<Dataset> sets;
  if (quick) {
    sets.push_back({"cthead128", bench::downsample2(head), 2, {{"d10", 10, 10, 2, false, S({bl}), true}}});
  } else {
    // d10 / d5: the default whole-sphere stacks (K = 2). d10-hemisphere: the paper's layout
    // (mirrored beyond 90°), d10-K1: the paper's regular grid (the pole), d10x5: Δφ = 5°
    // with Δθ = 10° (what finer azimuths alone buy on the φ sweep, against memory).
    sets.push_back({"cthead", head, 3,
                    {{"d10", 10, 10, 2, false, S({bl, cr}), true},
                     {"d10-hemisphere", 10, 10, 2, true, S({bl}), false},
                     {"d10-K1", 10, 10, 1, false, S({bl, cr}), false},
                     {"d10x5", 10, 5, 2, false, S({bl, cr}), false},
                     {"d5", 5, 5, 2, false, S({bl, cr}), true}}});
    sets.push_back({"cthead128", bench::downsample2(head), 2,
                    {{"d10", 10, 10, 2, false, S({bl, cr}), true}, {"d5", 5, 5, 2, false, S({bl, cr}), true}}});
  }
  for (const Dataset& d : sets) {
    const std::string json_out = out_dir + "/interp_" + (quick ? std::string("quick") : d.name + "_M" + std::to_string(d.levels)) + ".json";
    nlohmann::json result = bench::result_header("fwvr-interp-bench", 4, bench::joined_command(argc, argv), quick, json_out);
    result["downsampling"] = d.name == "cthead128" ? "2x2x2 block means of the CThead (bench_support downsample2): 128x128x56, spacing 2:2:4 mm"
                                                    : "none";
    result["result"] = run_dataset(device, d.name, d.volume, d.levels, d.configs, step, diff_dir);
    bench::write_text_file(json_out, result.dump(1) + "\n");
    std::cerr << "wrote " << json_out << "\n";
  }
  std::cerr << "fwvr-interp-bench: " << ms_since(t0) / 1000.0 << " s\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return bench::guarded_main("fwvr-interp-bench", real_main, argc, argv); }
