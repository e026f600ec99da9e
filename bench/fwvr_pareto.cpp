// fwvr-pareto: accuracy–speed Pareto chart of FVR (issue 5).
//
// On the Gaussian-blob phantom (64³, spacing 1, σ ≥ 2 voxels, exact line integrals) it
// measures, in one run, every slice kernel × zero-padding fraction × deapodisation on/off
// and the spatial-domain ray caster (trilinear / cubic, three step sizes): the median
// per-frame time over a spiral of views (one untimed warm-up frame first) and the worst
// and median relative L2 error against the analytic projection over the same views.
// Results: bench/results/pareto.json, a log-log chart bench/results/pareto.png drawn by
// bench/plot_pareto.py (matplotlib) and the `pareto` section of bench/results/REPORT.md.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>

#include "bench_support.hpp"
#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/render.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;

constexpr double kExtent = 64.0;
constexpr std::size_t kN = 64;
// The paper's setting and the library default, marked in the chart and the report.
constexpr const char* kPaperInterp = "bspline3";
constexpr double kPaperPad = 0.2;
const View kWarmupView = View::degrees(37.0, 11.0);  // outside the spiral; compiles kernels, bakes plans

struct Options {
  bool quick = false;
  std::string device, json_out, report, chart, command;
  int views = 24;
  std::string python = "/usr/bin/python3";
};

std::string fmt(double v, int prec = 2) {
  char buf[64];
  if (std::fabs(v) > 0 && (std::fabs(v) < 1e-2 || std::fabs(v) >= 1e5)) std::snprintf(buf, sizeof buf, "%.2e", v);
  else std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

// Errors of one configuration over the views: worst and median rel L2, plus the sample.
void add_errors(json& c, const std::vector<double>& errs) {
  Stats s = stats_of(errs);
  c["rel_l2_worst"] = s.max;
  c["rel_l2_median"] = s.median;
  c["rel_l2"] = to_json(s);
}

// One FVR configuration: preprocessing once, one warm-up frame, then one timed frame per view.
json measure_fvr(Device& device, const Volume& volume, const std::vector<View>& views, const std::vector<Image>& exact,
                 const ImageGeometry& geom, Interp interp, double pad, bool deapodize) {
  SpectrumOptions so;
  so.interp = interp;
  so.pad = pad;
  so.deapodize = deapodize;
  so.prefilter = true;
  json c = {{"method", "fvr"}, {"interp", interp_name(interp)}, {"pad", pad}, {"deapodize", deapodize},
            {"prefilter", so.prefilter}};
  c["label"] = interp_name(interp) + " pad " + fmt(pad, 1) + (deapodize ? " deap" : " no-deap");
  c["paper"] = interp_name(interp) == kPaperInterp && pad == kPaperPad && !deapodize;
  const SpectrumOptions def{};
  c["default"] = interp == def.interp && pad == def.pad && deapodize == def.deapodize;
  try {
    FvrRenderer r(device, volume, so);
    c["fft"] = fft_backend_name(r.fft_backend());
    c["padded"] = r.spectrum().padded;
    c["preprocess_ms"] = r.preprocess_times().total_ms;
    c["fft_size"] = r.plan_info(geom).fft_size;
    r.render(kWarmupView, geom);
    std::vector<double> total, slice, errs;
    for (std::size_t i = 0; i < views.size(); ++i) {
      FrameTimes t;
      Image img = r.render(views[i], geom, &t);
      total.push_back(t.total_ms);
      slice.push_back(t.slice_ms);
      errs.push_back(rel_l2(img, exact[i]));
    }
    c["frame_ms"] = to_json(stats_of(total));
    c["slice_ms"] = to_json(stats_of(slice));
    c["ms_median"] = stats_of(total).median;
    add_errors(c, errs);
  } catch (const std::exception& e) {
    c["error"] = e.what();
    std::cerr << "fwvr-pareto: " << c["label"].get<std::string>() << ": " << e.what() << "\n";
  }
  return c;
}

// One ray-caster configuration; its frame time is the wall time of render() (upload of
// the image included), the device time of the marching kernel is kept alongside.
json measure_raycast(Device& device, const Volume& volume, const std::vector<View>& views,
                     const std::vector<Image>& exact, const ImageGeometry& geom, bool cubic, double step) {
  RaycastOptions ro;
  ro.cubic = cubic;
  ro.step = step;
  json c = {{"method", "raycast"}, {"interp", cubic ? "cubic" : "trilinear"}, {"step", step},
            {"paper", false}, {"default", false}};
  c["label"] = std::string("raycast ") + (cubic ? "cubic" : "trilinear") + " step " + fmt(step, 2);
  try {
    RayCaster rc(device, volume, ro);
    rc.render(kWarmupView, geom);
    std::vector<double> total, kernel, errs;
    for (std::size_t i = 0; i < views.size(); ++i) {
      double kms = 0;
      auto t0 = Clock::now();
      Image img = rc.render(views[i], geom, &kms);
      total.push_back(ms_since(t0));
      kernel.push_back(kms);
      errs.push_back(rel_l2(img, exact[i]));
    }
    c["frame_ms"] = to_json(stats_of(total));
    c["kernel_ms"] = to_json(stats_of(kernel));
    c["ms_median"] = stats_of(total).median;
    add_errors(c, errs);
  } catch (const std::exception& e) {
    c["error"] = e.what();
    std::cerr << "fwvr-pareto: " << c["label"].get<std::string>() << ": " << e.what() << "\n";
  }
  return c;
}

// Marks the configurations no other one beats in both median time and worst error.
std::vector<std::size_t> mark_front(json& configs) {
  std::vector<std::size_t> front;
  for (std::size_t i = 0; i < configs.size(); ++i) {
    auto& a = configs[i];
    if (a.contains("error")) { a["on_front"] = false; continue; }
    bool dominated = false;
    for (std::size_t j = 0; j < configs.size() && !dominated; ++j) {
      const auto& b = configs[j];
      if (i == j || b.contains("error")) continue;
      double at = a["ms_median"], ae = a["rel_l2_worst"], bt = b["ms_median"], be = b["rel_l2_worst"];
      dominated = bt <= at && be <= ae && (bt < at || be < ae);
    }
    a["on_front"] = !dominated;
    if (!dominated) front.push_back(i);
  }
  std::sort(front.begin(), front.end(),
            [&](std::size_t x, std::size_t y) { return configs[x]["ms_median"].get<double>() < configs[y]["ms_median"].get<double>(); });
  return front;
}

// How far a configuration is from the front: the best worst-error the front reaches in no
// more time, and the least time the front needs for no more worst-error.
json distance_to_front(const json& configs, const std::vector<std::size_t>& front, const json& c) {
  json d;
  if (c.contains("error")) return d;
  double t = c["ms_median"], e = c["rel_l2_worst"];
  double best_e = std::numeric_limits<double>::infinity(), best_t = best_e;
  std::string by_e, by_t;
  for (auto i : front) {
    const auto& f = configs[i];
    if (f["ms_median"].get<double>() <= t && f["rel_l2_worst"].get<double>() < best_e)
      best_e = f["rel_l2_worst"], by_e = f["label"];
    if (f["rel_l2_worst"].get<double>() <= e && f["ms_median"].get<double>() < best_t)
      best_t = f["ms_median"], by_t = f["label"];
  }
  d["on_front"] = c["on_front"];
  if (!by_e.empty()) d["error_at_same_time"] = {{"config", by_e}, {"rel_l2_worst", best_e}, {"error_ratio", e / best_e}};
  if (!by_t.empty()) d["time_at_same_error"] = {{"config", by_t}, {"ms_median", best_t}, {"time_ratio", t / best_t}};
  return d;
}

void run_chart(const Options& o, const std::string& json_path, json& chart) {
  chart = {{"path", o.chart}, {"written", false}};
  if (o.chart == "none") {
    chart["message"] = "chart skipped (--chart none)";
    return;
  }
  run_plot_script("fwvr-pareto", o.python, "plot_pareto.py", {json_path, o.chart}, chart);
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &m = r["machine"], &d = r["device"], &cfgs = r["configs"];
  md << "## Accuracy-speed Pareto chart (issue 5)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << r["build"]["type"].get<std::string>() << ", " << r["mode"].get<std::string>()
     << " mode, " << fmt(r["wall_s"], 1) << " s); raw numbers in `bench/results/"
     << std::filesystem::path(r["json_out"].get<std::string>()).filename().string() << "`, chart by `bench/plot_pareto.py`.\n\n";
  if (r["chart"]["written"].get<bool>())
    md << "![Pareto chart: median ms per frame vs worst rel L2](" << std::filesystem::path(r["chart"]["path"].get<std::string>()).filename().string() << ")\n\n";
  else
    md << "(No chart: " << r["chart"]["message"].get<std::string>() << ".)\n\n";

  // The reading paragraph, from the numbers.
  std::vector<std::string> front_labels;
  for (const auto& label : r["front"])  // fastest first
    for (const auto& c : cfgs)
      if (c["label"] == label) front_labels.push_back(c["label"].get<std::string>() + " (" + fmt(c["ms_median"]) + " ms, " + fmt(c["rel_l2_worst"], 4) + ")");
  const json* paper = nullptr;
  const json* def = nullptr;
  for (const auto& c : cfgs) {
    if (c.value("paper", false)) paper = &c;
    if (c.value("default", false)) def = &c;
  }
  md << "Reading the chart: x is the median time per frame over " << r["settings"]["views"] << " spiral views, y the worst "
        "relative L2 error against the analytic projection over the same views (lower left is better). The Pareto front, "
        "fastest first, is: ";
  for (std::size_t i = 0; i < front_labels.size(); ++i) md << (i ? "; " : "") << front_labels[i];
  md << ". ";
  auto describe = [&](const json* c, const char* name) {
    if (!c || c->contains("error")) return;
    const auto& dist = r["distance_to_front"][name];
    md << "The " << name << " setting (" << (*c)["label"].get<std::string>() << ") takes " << fmt((*c)["ms_median"]) << " ms with worst error "
       << fmt((*c)["rel_l2_worst"], 4) << " (median " << fmt((*c)["rel_l2_median"], 4) << ")";
    if ((*c)["on_front"].get<bool>()) {
      md << " and is on the front. ";
    } else {
      md << " and is off the front";
      if (dist.contains("error_at_same_time"))
        md << ": in no more time " << dist["error_at_same_time"]["config"].get<std::string>() << " reaches "
           << fmt(dist["error_at_same_time"]["rel_l2_worst"], 4) << " (" << fmt(dist["error_at_same_time"]["error_ratio"], 1) << "x lower error)";
      if (dist.contains("time_at_same_error"))
        md << (dist.contains("error_at_same_time") ? ", and " : ": ") << dist["time_at_same_error"]["config"].get<std::string>()
           << " is at least as accurate in " << fmt(dist["time_at_same_error"]["ms_median"]) << " ms ("
           << fmt(dist["time_at_same_error"]["time_ratio"], 2) << "x faster"
           << (dist["time_at_same_error"]["time_ratio"].get<double>() < 1.5 ? ", within the timing jitter, i.e. the same cost" : "") << ")";
      md << ". ";
    }
  };
  describe(paper, "paper");
  describe(def, "default");
  md << "Timings on a shared CPU jitter 1.5-2x; points within that factor in x are not distinguishable, errors are exact.\n\n";

  double load_end = m["loadavg_end"][0];
  md << "- Machine: " << m["cpu_model"].get<std::string>() << ", " << m["logical_cores"] << " logical cores, OpenMP threads "
     << m["omp_max_threads"] << "; load average (1 min) " << fmt(m["loadavg_start"][0]) << " at start, " << fmt(load_end) << " at end"
     << (load_end > 1.5 ? " (**above 1.5: another job was loading the machine, so the times are inflated and noisier than on an idle machine**)" : "")
     << ".\n";
  md << "- OpenCL device: " << d["name"].get<std::string>() << " (" << d["platform"].get<std::string>() << ", "
     << d["version"].get<std::string>() << ", " << d["compute_units"] << " compute units).\n";
  md << "- Phantom: `gaussians_phantom(64)` sampled to 64^3, spacing 1 (sigma >= 2 voxels); image " << r["settings"]["image"]["width"]
     << "x" << r["settings"]["image"]["height"] << ", pixel " << r["settings"]["image"]["pixel"] << " (default geometry); reference: "
        "`Phantom::project`. FVR time: `FrameTimes.total_ms`; ray-caster time: wall time of `RayCaster::render`. One untimed warm-up "
        "frame per configuration. Prefilter on (affects bspline3 without deapodisation only).\n";
  md << "- Regenerate: `build-pareto/bench/fwvr-pareto` (chart only: `/usr/bin/python3 bench/plot_pareto.py bench/results/pareto.json "
        "bench/results/pareto.png`).\n\n";

  md << "| configuration | median ms | p90 ms | worst rel L2 | median rel L2 | front |\n|---|---|---|---|---|---|\n";
  for (const auto& c : cfgs) {
    std::string label = c["label"];
    if (c.value("paper", false)) label += " **(paper)**";
    if (c.value("default", false)) label += " **(default)**";
    if (c.contains("error")) {
      md << "| " << label << " | failed: " << c["error"].get<std::string>() << " | | | | |\n";
      continue;
    }
    md << "| " << label << " | " << fmt(c["ms_median"]) << " | " << fmt(c["frame_ms"]["p90"]) << " | " << fmt(c["rel_l2_worst"], 4)
       << " | " << fmt(c["rel_l2_median"], 4) << " | " << (c["on_front"].get<bool>() ? "**yes**" : "") << " |\n";
  }
  return md.str();
}

json run(const Options& o) {
  json r = result_header("pareto", 5, o.command, o.quick, o.json_out);
  Device device = Device::open(o.device);
  r["device"] = device_facts(device.info());
  std::cerr << "fwvr-pareto: device " << device.info().name << " (" << device.info().platform << ")\n";

  Phantom ph = gaussians_phantom(kExtent);
  Volume vol = sample_phantom(ph, {kN, kN, kN}, {1.0, 1.0, 1.0});
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  auto views = spiral_views(o.views);
  std::vector<Image> exact;
  for (const auto& v : views) exact.push_back(ph.project(v, geom));

  std::vector<Interp> kernels = {Interp::nearest, Interp::trilinear, Interp::keys, Interp::bspline3,
                                 Interp::es4, Interp::es6, Interp::es8};
  std::vector<double> pads = {0.0, 0.1, 0.2, 0.5, 1.0};
  std::vector<std::pair<bool, double>> rays;  // (cubic, step)
  for (bool cubic : {false, true})
    for (double step : {1.0, 0.5, 0.25}) rays.push_back({cubic, step});
  if (o.quick) {
    kernels = {Interp::bspline3, Interp::es4};
    pads = {0.2, 0.5};
    rays = {{false, 0.5}, {true, 0.5}};
  }
  std::vector<std::string> kn;
  for (auto k : kernels) kn.push_back(interp_name(k));
  std::vector<json> rn;
  for (auto [cubic, step] : rays) rn.push_back({{"cubic", cubic}, {"step", step}});
  r["settings"] = {{"phantom", "gaussians_phantom(64.0), seed 1"}, {"volume_dims", vol.dims}, {"spacing", vol.spacing},
                   {"views", o.views}, {"view_spread", "Fibonacci spiral over the sphere"}, {"warmup_frames", 1},
                   {"frames_per_view", 1}, {"kernels", kn}, {"pads", pads}, {"deapodize", {true, false}},
                   {"prefilter", true}, {"raycast", rn},
                   {"image", {{"width", geom.width}, {"height", geom.height}, {"pixel", geom.pixel}}},
                   {"paper_setting", {{"interp", kPaperInterp}, {"pad", kPaperPad}, {"deapodize", false}, {"prefilter", true}}},
                   {"library_default", {{"interp", interp_name(SpectrumOptions{}.interp)}, {"pad", SpectrumOptions{}.pad},
                                        {"deapodize", SpectrumOptions{}.deapodize}}},
                   {"fvr_time", "FrameTimes.total_ms"}, {"raycast_time", "steady_clock wall time of RayCaster::render"}};

  json configs = json::array();
  for (auto k : kernels)
    for (double pad : pads)
      for (bool deap : {true, false}) {
        configs.push_back(measure_fvr(device, vol, views, exact, geom, k, pad, deap));
        const auto& c = configs.back();
        if (!c.contains("error"))
          std::cerr << "  " << c["label"].get<std::string>() << ": " << fmt(c["ms_median"]) << " ms, worst " << fmt(c["rel_l2_worst"], 4) << "\n";
      }
  for (auto [cubic, step] : rays) {
    configs.push_back(measure_raycast(device, vol, views, exact, geom, cubic, step));
    const auto& c = configs.back();
    if (!c.contains("error"))
      std::cerr << "  " << c["label"].get<std::string>() << ": " << fmt(c["ms_median"]) << " ms, worst " << fmt(c["rel_l2_worst"], 4) << "\n";
  }
  auto front = mark_front(configs);
  r["configs"] = configs;
  r["front"] = json::array();
  for (auto i : front) r["front"].push_back(configs[i]["label"]);
  r["distance_to_front"] = json::object();
  for (const auto& c : configs) {
    if (c.value("paper", false)) r["distance_to_front"]["paper"] = distance_to_front(configs, front, c);
    if (c.value("default", false)) r["distance_to_front"]["default"] = distance_to_front(configs, front, c);
  }
  r["machine"]["loadavg_end"] = load_average();
  r["machine"]["loaded"] = r["machine"]["loadavg_end"][0].get<double>() > 1.5;
  return r;
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-pareto: accuracy-speed Pareto chart of FVR kernels, padding, deapodisation and the ray caster (issue 5)"};
  std::optional<int> views;
  std::string json_out, report, chart;
  app.add_flag("--quick", o.quick, "CI smoke: bspline3 + es4, pads 0.2 and 0.5, 3 views, 2 ray-caster settings");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--views", views, "views per configuration (default 24; --quick 3)")->check(CLI::Range(1, 10000));
  app.add_option("--json-out", json_out, "JSON result (default bench/results/pareto.json; --quick: pareto_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--chart", chart, "PNG chart, or 'none' (default bench/results/pareto.png; --quick: pareto_quick.png)");
  app.add_option("--python", o.python, "Python with matplotlib for the chart (default /usr/bin/python3)");
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.command = joined_command(argc, argv);
  o.views = views.value_or(o.quick ? 3 : 24);
  o.json_out = json_out.empty() ? default_result_path("pareto", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  o.chart = chart.empty() ? default_result_path("pareto", o.quick, "png") : chart;

  auto t0 = Clock::now();
  json r = run(o);
  r["wall_s"] = ms_since(t0) / 1000.0;
  r["chart"] = json::object();
  write_text_file(o.json_out, r.dump(2) + "\n");  // the plot script reads it
  run_chart(o, o.json_out, r["chart"]);
  publish_result("fwvr-pareto", r, o.json_out, o.report, "pareto", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-pareto", fwvr::bench::main_impl, argc, argv); }
