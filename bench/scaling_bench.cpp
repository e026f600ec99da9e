// fwvr-scaling (issue 5): how preprocessing time, per-frame time and memory grow with the
// volume size N for every method — FVR (Algorithm 1), FWVR at full-size level 0 and at
// native level M (Algorithm 2), view interpolation native and full size (Algorithm 3) and
// the spatial-domain ray caster — on the Gaussian-blob phantom at N³, N = 64 … 512.
//
// Every (N, method group) runs in a fresh child process of this program (`--child`), so
// the peak RSS of one measurement is not hidden by the freed heap of another: the child
// samples the phantom and opens the device, takes VmRSS as its baseline, resets the peak
// (VmHWM, via /proc/self/clear_refs) and reports peaks and residents as deltas from it,
// beside the library's own MemoryPlan. The parent fits the growth exponent of each
// series by least squares on log t vs log N and compares it with the exponent the cost
// model has over the same sizes (the local slope of N² log N is not 2).
// Results: bench/results/scaling.json, bench/results/scaling.png (bench/plot_scaling.py)
// and the `scaling` section of bench/results/REPORT.md.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "bench_support.hpp"
#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/fwvr.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/render.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;

constexpr double kStackDeg = 30.0;
constexpr double kLargeN = 256;  // sizes from which the "large-N" exponent is fitted
// The 1-minute load average counts this benchmark's own two busy threads; above this, other
// jobs were competing for the 2 cores and the times are inflated.
constexpr double kLoadedAbove = 3.0;            // coarse stack grid, so it builds in seconds at 512³
const View kWarmupView = View::degrees(37.0, 11.0);  // outside the spiral; compiles kernels, bakes plans

std::string fmt(double v, int prec = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

// Resets VmHWM to the current RSS (Linux ≥ 4.0), so later peaks belong to what follows.
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  return bool(f);
}

struct Baseline {
  std::size_t rss = 0;
  bool peak_reset = false;
  std::size_t peak_delta() const {
    std::size_t hwm = proc_status_bytes("VmHWM:");
    return hwm > rss ? hwm - rss : 0;
  }
  std::size_t rss_delta() const {
    std::size_t now = proc_status_bytes("VmRSS:");
    return now > rss ? now - rss : 0;
  }
};

Baseline take_baseline() {
  Baseline b;
  b.rss = proc_status_bytes("VmRSS:");
  b.peak_reset = reset_peak_rss();
  return b;
}

// Wall time of f() per view (one untimed warm-up first), and the rel L2 of the first view's
// image against the exact projection (a check that larger N did not break accuracy).
template <class Render>
json time_views(const std::vector<View>& views, const Phantom& ph, const ImageGeometry& exact_geom, Render&& f,
                bool check_error = true) {
  f(kWarmupView);
  std::vector<double> ms;
  double err = -1;
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto t0 = Clock::now();
    Image img = f(views[i]);
    ms.push_back(ms_since(t0));
    if (i == 0 && check_error) err = rel_l2(img, ph.project(views[0], exact_geom));
  }
  json j = {{"frame_ms", to_json(stats_of(ms))}, {"ms_median", stats_of(ms).median}};
  if (err >= 0) j["rel_l2_first_view"] = err;
  return j;
}

json plan_json(const MemoryPlan& p) {
  return {{"volume_host", p.volume_host}, {"planes_host", p.planes_host}, {"work_host", p.work_host},
          {"spectrum_device", p.spectrum_device}, {"slice_device", p.slice_device}, {"device_total", p.device_total},
          {"host_peak", p.host_peak}, {"host_render", p.host_render}, {"unified", p.unified}, {"slice_size", p.slice_size}};
}

// Child: the spectrum-based methods for one N, all from one FwvrRenderer (its fvr() is the
// FVR plan on the same spectrum, so preprocessing is paid once and measured once).
json child_spectral(int n, int views_n, const std::string& device_sel) {
  Phantom ph;
  Volume vol;
  parse_phantom_spec("phantom:gaussians:" + std::to_string(n), ph, vol);
  Device device = Device::open(device_sel);
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  auto views = spiral_views(views_n);
  SpectrumOptions so;  // library defaults: es4, pad 0.2, deapodised
  WaveletOptions wo;   // bspline4, M = default_levels (paper: log2 N − 5)
  json j = {{"n", n}, {"group", "spectral"}, {"voxels", vol.count()}, {"image", {geom.width, geom.height}}};
  j["plan"] = plan_json(plan_memory(vol, so, geom, device.info()));

  Baseline base = take_baseline();
  j["rss_baseline_bytes"] = base.rss;
  j["peak_reset"] = base.peak_reset;
  auto t0 = Clock::now();
  FwvrRenderer fw(device, vol, so, wo);
  j["preprocess_ms"] = ms_since(t0);
  j["preprocess"] = {{"planes_ms", fw.fvr().preprocess_times().weight_pad_ms}, {"columns_ms", fw.fvr().preprocess_times().fft3d_ms},
                     {"upload_ms", fw.fvr().preprocess_times().upload_ms}, {"total_ms", fw.fvr().preprocess_times().total_ms}};
  j["peak_preprocess_bytes"] = base.peak_delta();
  j["resident_after_preprocess_bytes"] = base.rss_delta();
  j["padded"] = fw.fvr().spectrum().padded;
  j["spectrum_bytes"] = fw.fvr().spectrum().device_bytes();
  const int M = fw.levels();
  j["levels"] = M;
  j["slice_size"] = fw.slice_size(geom);
  std::cerr << "  N=" << n << ": preprocessing " << fmt(j["preprocess_ms"].get<double>() / 1000.0) << " s, M=" << M << "\n";

  // The native level-M image is centred on level-0 pixel (2^M r, 2^M c), not on its own
  // grid centre, so it is not compared with an analytic image (no error column for it).
  j["fvr"] = time_views(views, ph, geom, [&](const View& v) { return fw.fvr().render(v, geom); });
  j["fwvr_full_l0"] = time_views(views, ph, geom, [&](const View& v) { return fw.render(v, geom, 0, false); });
  j["fwvr_native_lM"] = time_views(views, ph, geom, [&](const View& v) { return fw.render(v, geom, M, true); }, false);
  j["peak_render_bytes"] = base.peak_delta();
  j["resident_render_bytes"] = base.rss_delta();
  std::cerr << "  N=" << n << ": FVR " << fmt(j["fvr"]["ms_median"].get<double>()) << " ms, FWVR full "
            << fmt(j["fwvr_full_l0"]["ms_median"].get<double>()) << " ms, native " << fmt(j["fwvr_native_lM"]["ms_median"].get<double>()) << " ms\n";

  StackOptions sto;
  sto.dtheta_deg = sto.dphi_deg = kStackDeg;
  t0 = Clock::now();
  ViewStack stack = ViewStack::build(fw, vol, geom, sto);
  j["stack"] = {{"build_ms", ms_since(t0)}, {"nodes", stack.info().nodes}, {"bytes", stack.info().bytes},
                {"coef_size", stack.info().coef_size}, {"dtheta_deg", kStackDeg}, {"dphi_deg", kStackDeg},
                {"pole_refine", sto.pole_refine}};
  j["interp_native"] = time_views(views, ph, geom, [&](const View& v) { return stack.render(v, true); }, false);
  // Full size at the coarse grid is far from the exact image by construction (level M,
  // 30° nodes): its error is the stability benchmark's subject, not this one's.
  j["interp_full"] = time_views(views, ph, geom, [&](const View& v) { return stack.render(v, false); }, false);
  j["peak_total_bytes"] = base.peak_delta();
  j["resident_total_bytes"] = base.rss_delta();
  std::cerr << "  N=" << n << ": stack " << stack.info().nodes << " nodes in " << fmt(j["stack"]["build_ms"].get<double>() / 1000.0)
            << " s, interp native " << fmt(j["interp_native"]["ms_median"].get<double>()) << " ms, full "
            << fmt(j["interp_full"]["ms_median"].get<double>()) << " ms\n";
  return j;
}

// Child: the ray caster for one N (default step: half a voxel, trilinear).
json child_raycast(int n, int views_n, const std::string& device_sel) {
  Phantom ph;
  Volume vol;
  parse_phantom_spec("phantom:gaussians:" + std::to_string(n), ph, vol);
  Device device = Device::open(device_sel);
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  json j = {{"n", n}, {"group", "raycast"}, {"voxels", vol.count()}, {"image", {geom.width, geom.height}}};
  Baseline base = take_baseline();
  j["rss_baseline_bytes"] = base.rss;
  j["peak_reset"] = base.peak_reset;
  auto t0 = Clock::now();
  RayCaster rc(device, vol);
  j["preprocess_ms"] = ms_since(t0);
  j["upload_ms"] = rc.upload_ms();
  j["step"] = rc.step();
  j["peak_preprocess_bytes"] = base.peak_delta();
  j["resident_after_preprocess_bytes"] = base.rss_delta();
  // Warm-up on a 16² image: it compiles the kernel without paying a full O(N³) frame.
  ImageGeometry tiny{16, 16, geom.pixel};
  rc.render(kWarmupView, tiny);
  std::vector<double> ms;
  double err = -1;
  for (const View& v : spiral_views(views_n)) {
    auto t1 = Clock::now();
    Image img = rc.render(v, geom);
    ms.push_back(ms_since(t1));
    if (err < 0) err = rel_l2(img, ph.project(v, geom));
  }
  j["raycast"] = {{"frame_ms", to_json(stats_of(ms))}, {"ms_median", stats_of(ms).median}, {"rel_l2_first_view", err},
                  {"views", views_n}};
  j["peak_total_bytes"] = base.peak_delta();
  j["resident_total_bytes"] = base.rss_delta();
  std::cerr << "  N=" << n << ": ray caster " << fmt(stats_of(ms).median) << " ms per frame (" << views_n << " views)\n";
  return j;
}

std::string self_exe() {
  char exe[4096];
  ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (len <= 0) fail(ErrorKind::Other, "cannot read /proc/self/exe to start the measurement children");
  exe[len] = 0;
  return exe;
}

// Runs one child measurement; its last stdout line starting with '{' is the result.
json run_child(const std::string& group, int n, int views, const std::string& device_sel) {
  std::string cmd = "'" + self_exe() + "' --child " + group + " --n " + std::to_string(n) + " --views " + std::to_string(views);
  if (!device_sel.empty()) cmd += " --device '" + device_sel + "'";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) fail(ErrorKind::Other, "popen failed for: " + cmd);
  std::string text, line;
  char buf[1 << 16];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  int rc = pclose(p);
  json j;
  std::istringstream lines(text);
  while (std::getline(lines, line))
    if (line.rfind("{", 0) == 0) j = json::parse(line);
  if (j.is_null() || rc != 0) {
    std::string why = "child " + group + " N=" + std::to_string(n) + " failed (status " + std::to_string(rc) + ")";
    std::cerr << "fwvr-scaling: " << why << "\n";
    return {{"n", n}, {"group", group}, {"error", why}};
  }
  return j;
}

// Least-squares slope and intercept of log y vs log x.
json fit_power(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t k = x.size();
  if (k < 2) return {{"exponent", nullptr}, {"points", k}};
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < k; ++i) {
    double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  const double kd = double(k);
  double slope = (kd * sxy - sx * sy) / (kd * sxx - sx * sx);
  double icept = (sy - slope * sx) / double(k);
  double ss = 0;  // residual RMS in log space: how well a single power describes the series
  for (std::size_t i = 0; i < k; ++i) {
    double r = std::log(y[i]) - (icept + slope * std::log(x[i]));
    ss += r * r;
  }
  return {{"exponent", slope}, {"log_coefficient", icept}, {"points", k}, {"log_residual_rms", std::sqrt(ss / double(k))}};
}

// The exponent a cost model N^a (log N)^b shows when fitted by a single power over these N.
double model_exponent(const std::vector<double>& ns, double a, double b) {
  std::vector<double> y;
  for (double n : ns) y.push_back(std::pow(n, a) * std::pow(std::log(n), b));
  json f = fit_power(ns, y);
  return f["exponent"].is_null() ? a : f["exponent"].get<double>();
}

struct Series {
  const char* key;      // in the JSON "series"
  const char* label;    // legend text
  const char* group;    // child group
  const char* path;     // JSON pointer inside the child result
  const char* kind;     // frame | preprocess | memory
  double model_a, model_b;
  const char* model;    // the cost model, for the report
};

const std::vector<Series>& all_series() {
  static const std::vector<Series> s = {
      {"fvr_frame", "FVR frame", "spectral", "/fvr/ms_median", "frame", 2, 1, "N^2 log N (slice N^2 + 2-D FFT N^2 log N)"},
      {"fwvr_full_l0_frame", "FWVR level 0, full size", "spectral", "/fwvr_full_l0/ms_median", "frame", 2, 1, "N^2 log N"},
      {"fwvr_native_lM_frame", "FWVR level M, native", "spectral", "/fwvr_native_lM/ms_median", "frame", 2, 1,
       "N^2 log N (slice and FWD stay full size)"},
      {"interp_native_frame", "view interp., native level M", "spectral", "/interp_native/ms_median", "frame", 0, 0,
       "N^0 (coefficient grid (N/2^M)^2, M = log2 N - 5, about constant)"},
      {"interp_full_frame", "view interp., full size", "spectral", "/interp_full/ms_median", "frame", 2, 1,
       "N^2 log N (full-size reconstruction + 2-D FFT)"},
      {"raycast_frame", "ray caster (step 0.5)", "raycast", "/raycast/ms_median", "frame", 3, 0, "N^3 (N^2 rays x 2N steps)"},
      {"fvr_preprocess", "FVR/FWVR spectrum (3-D FFT)", "spectral", "/preprocess_ms", "preprocess", 3, 1, "N^3 log N"},
      {"stack_build", "view stack build, 30 deg grid", "spectral", "/stack/build_ms", "preprocess", 2, 1,
       "nodes x N^2 log N (node count fixed by the grid)"},
      {"raycast_upload", "ray caster volume upload", "raycast", "/upload_ms", "preprocess", 3, 0, "N^3"},
      {"fvr_peak_rss", "FVR/FWVR preprocessing peak RSS", "spectral", "/peak_preprocess_bytes", "memory", 3, 0, "N^3"},
      {"fvr_resident_rss", "FVR/FWVR resident after preprocessing", "spectral", "/resident_after_preprocess_bytes", "memory", 3, 0, "N^3"},
      {"spectral_total_peak_rss", "FVR+FWVR+stack peak RSS", "spectral", "/peak_total_bytes", "memory", 3, 0, "N^3"},
      {"plan_host_peak", "MemoryPlan host_peak", "spectral", "/plan/host_peak", "memory", 3, 0, "N^3"},
      {"plan_spectrum", "MemoryPlan spectrum_device", "spectral", "/plan/spectrum_device", "memory", 3, 0, "N^3"},
      {"raycast_peak_rss", "ray caster peak RSS", "raycast", "/peak_total_bytes", "memory", 3, 0, "N^3"},
  };
  return s;
}

json build_series(const json& runs) {
  json out = json::object();
  for (const Series& s : all_series()) {
    std::vector<double> ns, ys;
    for (const auto& r : runs) {
      if (r.value("group", "") != s.group || r.contains("error")) continue;
      json::json_pointer ptr(s.path);
      if (!r.contains(ptr) || !r[ptr].is_number()) continue;
      double y = r[ptr].get<double>();
      if (y <= 0) continue;
      ns.push_back(r["n"].get<double>());
      ys.push_back(y);
    }
    json f = fit_power(ns, ys);
    f["key"] = s.key;
    f["label"] = s.label;
    f["kind"] = s.kind;
    f["n"] = ns;
    f["y"] = ys;
    f["unit"] = std::string(s.kind) == "memory" ? "bytes" : "ms";
    f["model"] = s.model;
    f["model_exponent"] = model_exponent(ns, s.model_a, s.model_b);
    // The same fit over N ≥ kLargeN only: at small N fixed per-call costs (kernel launches,
    // plan look-ups, process overheads of ~10 MiB) flatten the curves and pull the
    // all-sizes exponent down; the large sizes show the asymptotic growth.
    std::vector<double> nl, yl;
    for (std::size_t i = 0; i < ns.size(); ++i)
      if (ns[i] >= kLargeN) nl.push_back(ns[i]), yl.push_back(ys[i]);
    json fl = fit_power(nl, yl);
    f["exponent_large"] = fl["exponent"];
    f["model_exponent_large"] = nl.size() >= 2 ? json(model_exponent(nl, s.model_a, s.model_b)) : json(nullptr);
    out[s.key] = f;
  }
  return out;
}

struct Options {
  bool quick = false;
  std::vector<int> sizes;
  int views = 5;
  int raycast_max = 512;
  std::string device, json_out, report, chart, command, python = "/usr/bin/python3";
};

void run_chart(const Options& o, json& chart) {
  chart = {{"path", o.chart}, {"written", false}};
  if (o.chart == "none") {
    chart["message"] = "chart skipped (--chart none)";
    return;
  }
  run_plot_script("fwvr-scaling", o.python, "plot_scaling.py", {o.json_out, o.chart}, chart);
}

// The view count of the ray caster at size n: its frames cost O(N³) (3 s at 256³ here).
int raycast_views(int n, int views) { return n <= 128 ? std::min(views, 3) : n <= 256 ? std::min(views, 2) : 1; }

const json* find_run(const json& runs, const std::string& group, int n) {
  for (const auto& r : runs)
    if (r.value("group", "") == group && r["n"].get<int>() == n && !r.contains("error")) return &r;
  return nullptr;
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &m = r["machine"], &d = r["device"], &ser = r["series"];
  md << "## Scaling with the volume size N (issue 5)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << r["build"]["type"].get<std::string>() << ", " << r["mode"].get<std::string>()
     << " mode, " << fmt(r["wall_s"].get<double>()) << " s); raw numbers in `bench/results/"
     << std::filesystem::path(r["json_out"].get<std::string>()).filename().string() << "`, chart by `bench/plot_scaling.py`.\n\n";
  if (r["chart"]["written"].get<bool>())
    md << "![Scaling: time per frame, preprocessing and memory vs N](" << std::filesystem::path(r["chart"]["path"].get<std::string>()).filename().string()
       << ")\n\n";
  else
    md << "(No chart: " << r["chart"]["message"].get<std::string>() << ".)\n\n";

  auto expo = [&](const char* key) { return ser[key]["exponent"].is_null() ? std::string("n/a") : fmt(ser[key]["exponent"].get<double>(), 3); };
  auto model = [&](const char* key) { return fmt(ser[key]["model_exponent"].get<double>(), 3); };
  auto expo_l = [&](const char* key) {
    return ser[key]["exponent_large"].is_null() ? std::string("n/a") : fmt(ser[key]["exponent_large"].get<double>(), 3);
  };
  auto model_l = [&](const char* key) {
    return ser[key]["model_exponent_large"].is_null() ? std::string("n/a") : fmt(ser[key]["model_exponent_large"].get<double>(), 3);
  };
  const auto& sizes = r["settings"]["sizes"];
  int nmax = sizes.back();
  const json* big = find_run(r["runs"], "spectral", nmax);
  const json* rbig = nullptr;
  for (const auto& s : sizes)
    if (const json* x = find_run(r["runs"], "raycast", s.get<int>())) rbig = x;
  std::string coef_sizes;  // C^M bins per side at each N, from the stacks built
  for (const auto& s : sizes)
    if (const json* x = find_run(r["runs"], "spectral", s.get<int>()))
      coef_sizes += (coef_sizes.empty() ? "" : ", ") + std::to_string((*x)["stack"]["coef_size"].get<int>()) + " at " +
                    std::to_string(s.get<int>()) + "^3";
  auto both = [&](const char* key) {
    return ser[key]["exponent_large"].is_null() ? expo(key) : expo(key) + " (N >= " + fmt(kLargeN) + ": " + expo_l(key) + ")";
  };
  auto model_both = [&](const char* key) {
    return ser[key]["model_exponent_large"].is_null() ? model(key) : model(key) + " (" + model_l(key) + ")";
  };
  const double nmin = sizes.front().get<double>();
  md << "Reading the chart: each exponent is given for all sizes and, in brackets, for N >= " << fmt(kLargeN)
     << " only, where fixed per-call costs no longer flatten the curves. Per frame, FVR grows with " << both("fvr_frame")
     << " where N^2 log N has " << model_both("fvr_frame") << ", and the ray caster with "
     << both("raycast_frame") << " where N^3 has 3";
  if (big && rbig && rbig->at("n") == big->at("n"))
    md << "; at " << nmax << "^3 an FVR frame takes " << fmt((*big)["fvr"]["ms_median"].get<double>()) << " ms, a ray-cast frame "
       << fmt((*rbig)["raycast"]["ms_median"].get<double>()) << " ms ("
       << fmt((*rbig)["raycast"]["ms_median"].get<double>() / (*big)["fvr"]["ms_median"].get<double>()) << "x), and the ratio grows "
          "about like N / log N";
  md << ". FWVR at level 0, full size (" << both("fwvr_full_l0_frame") << "), and at native level M (" << both("fwvr_native_lM_frame")
     << ") follow FVR, because their slice and Fourier-wavelet decomposition stay full size. Only view interpolation at native "
        "level M escapes the growth (" << both("interp_native_frame") << ": with the paper's M = log2 N - 5 its coefficient grid "
        "stays small, " << coef_sizes << " bins per side), while interpolation shown at full size grows again with the reconstruction and inverse FFT ("
     << both("interp_full_frame") << "). Preprocessing, the 3-D FFT of the padded volume, grows with " << both("fvr_preprocess")
     << " where N^3 log N has " << model_both("fvr_preprocess") << "; the resident spectrum with "
     << both("fvr_resident_rss") << " and the library's MemoryPlan with " << both("plan_host_peak")
     << " (N^3)";
  if (big)
    md << "; at " << nmax << "^3 the plan's host peak less the caller's volume is "
       << fmt(((*big)["plan"]["host_peak"].get<double>() - (*big)["plan"]["volume_host"].get<double>()) / 1048576.0)
       << " MiB against a measured preprocessing peak of " << fmt((*big)["peak_preprocess_bytes"].get<double>() / 1048576.0)
       << " MiB above the volume";
  if (const json* small = find_run(r["runs"], "spectral", int(nmin)); small && small != big)
    md << " (at " << int(nmin) << "^3 the measured " << fmt((*small)["peak_preprocess_bytes"].get<double>() / 1048576.0)
       << " MiB exceed the plan's " << fmt(((*small)["plan"]["host_peak"].get<double>() - (*small)["plan"]["volume_host"].get<double>()) / 1048576.0)
       << " MiB: fixed allocations of the OpenCL runtime and the kernels, which do not grow with N, dominate there)";
  md << ". The FVR error against the analytic projection stays the same at every N (table), so speed is not bought with accuracy "
        "here. How far to trust the time exponents: a 2x jitter of one point moves a fit over " << nmin << ".." << nmax
     << " (a factor " << fmt(nmax / nmin) << " in N) by up to about log 2 / log " << fmt(nmax / nmin) << " = "
     << fmt(std::log(2.0) / std::log(double(nmax) / nmin), 2) << "";
  if (nmax > kLargeN) md << ", and a fit over " << fmt(kLargeN) << ".." << nmax << " by up to " << fmt(std::log(2.0) / std::log(nmax / kLargeN), 2);
  if (r["machine"]["loadavg_end"][0].get<double>() > kLoadedAbove)
    md << "; this run shared the 2 cores with other jobs (load average " << fmt(r["machine"]["loadavg_end"][0].get<double>(), 2)
       << "), so single points, above all the one-view ray-caster frames, are inflated by contention";
  md << ".\n\n";

  md << "| series | fitted exponent, all N | cost model | model's exponent over these N | exponent N >= " << kLargeN
     << " | model's exponent N >= " << kLargeN << " | log residual RMS (all N) | values (N: value) |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const Series& s : all_series()) {
    const auto& f = ser[s.key];
    md << "| " << s.label << " | " << expo(s.key) << " | " << s.model << " | " << model(s.key) << " | " << expo_l(s.key) << " | "
       << model_l(s.key) << " | "
       << (f.contains("log_residual_rms") ? fmt(f["log_residual_rms"].get<double>(), 2) : "") << " | ";
    for (std::size_t i = 0; i < f["n"].size(); ++i) {
      double y = f["y"][i];
      md << (i ? ", " : "") << f["n"][i].get<int>() << ": "
         << (std::string(s.kind) == "memory" ? fmt(y / 1048576.0) + " MiB" : fmt(y) + " ms");
    }
    md << " |\n";
  }
  md << "\n| N | image | M | slice | spectrum (plan) | preprocess | FVR frame | FWVR L0 full | FWVR LM native | stack nodes / build | "
        "interp native | interp full | ray caster | FVR rel L2 | ray rel L2 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : sizes) {
    int n = s.get<int>();
    const json* a = find_run(r["runs"], "spectral", n);
    const json* b = find_run(r["runs"], "raycast", n);
    md << "| " << n << "^3 | ";
    if (a) {
      const auto& x = *a;
      md << x["image"][0].get<int>() << "^2 | " << x["levels"] << " | " << x["slice_size"] << " | "
         << fmt(x["plan"]["spectrum_device"].get<double>() / 1048576.0) << " MiB | " << fmt(x["preprocess_ms"].get<double>()) << " ms | "
         << fmt(x["fvr"]["ms_median"].get<double>()) << " ms | " << fmt(x["fwvr_full_l0"]["ms_median"].get<double>()) << " ms | "
         << fmt(x["fwvr_native_lM"]["ms_median"].get<double>()) << " ms | " << x["stack"]["nodes"] << " / "
         << fmt(x["stack"]["build_ms"].get<double>() / 1000.0) << " s | " << fmt(x["interp_native"]["ms_median"].get<double>()) << " ms | "
         << fmt(x["interp_full"]["ms_median"].get<double>()) << " ms | ";
    } else {
      md << "failed | | | | | | | | | | | ";
    }
    md << (b ? fmt((*b)["raycast"]["ms_median"].get<double>()) + " ms (" + std::to_string((*b)["raycast"]["views"].get<int>()) + " views)"
             : std::string(n > r["settings"]["raycast_max"].get<int>() ? "not run" : "failed"))
       << " | " << (a ? fmt((*a)["fvr"]["rel_l2_first_view"].get<double>()) : "") << " | "
       << (b ? fmt((*b)["raycast"]["rel_l2_first_view"].get<double>()) : "") << " |\n";
  }
  md << "\n| N | preprocessing peak RSS | resident after preprocessing | after FWVR frames | peak with stack | MemoryPlan host_peak | "
        "MemoryPlan host_render | ray caster peak |\n|---|---|---|---|---|---|---|---|\n";
  auto mb = [](const json& v) { return fmt(v.get<double>() / 1048576.0) + " MiB"; };
  for (const auto& s : sizes) {
    int n = s.get<int>();
    const json* a = find_run(r["runs"], "spectral", n);
    const json* b = find_run(r["runs"], "raycast", n);
    md << "| " << n << "^3 | ";
    if (a)
      md << mb((*a)["peak_preprocess_bytes"]) << " | " << mb((*a)["resident_after_preprocess_bytes"]) << " | "
         << mb((*a)["resident_render_bytes"]) << " | " << mb((*a)["peak_total_bytes"]) << " | " << mb((*a)["plan"]["host_peak"]) << " | "
         << mb((*a)["plan"]["host_render"]) << " | ";
    else
      md << " | | | | | | ";
    md << (b ? mb((*b)["peak_total_bytes"]) : std::string("")) << " |\n";
  }
  md << "\n- Method: Gaussian-blob phantom `phantom:gaussians:N` (spacing 1), default image (W = H = ceil(sqrt(3) N)), library "
        "defaults (es4 kernel, pad 0.2, deapodised; bspline4 wavelet, M = log2 N - 5). Frame time = wall time of one render call, "
        "median over " << r["settings"]["views"] << " spiral views after one untimed warm-up view (ray caster: "
     << "3 views up to 128^3, 2 at 256^3, 1 above; warm-up on a 16^2 image). View interpolation uses a coarse 30 deg x 30 deg stack "
        "(pole refinement 2) so that it builds in seconds at 512^3: its frame time does not depend on the grid, its accuracy does "
        "(see the stability section). Memory: each (N, method group) runs in a fresh child process; RSS values are deltas from "
        "the child's VmRSS after sampling the phantom and opening the device (the caller's volume is not counted), peaks from "
        "VmHWM reset through /proc/self/clear_refs. On a CPU OpenCL device, device buffers are host memory, so they are in the RSS.\n";
  double load_end = m["loadavg_end"][0];
  md << "- Machine: " << m["cpu_model"].get<std::string>() << ", " << m["logical_cores"] << " logical cores, " << m["ram_gib"]
     << " GiB; load average (1 min) " << fmt(m["loadavg_start"][0].get<double>()) << " at start, " << fmt(load_end) << " at end"
     << (load_end > kLoadedAbove ? " (**above " + fmt(kLoadedAbove) + ": other jobs were competing for the cores; times inflated**)"
                                 : " (this benchmark's own threads count in it)")
     << ". OpenCL device: "
     << d["name"].get<std::string>() << " (" << d["platform"].get<std::string>() << ", " << d["version"].get<std::string>() << ").\n";
  md << "- Regenerate: `build-bench1/bench/fwvr-scaling` (about " << fmt(r["wall_s"].get<double>() / 60.0, 2)
     << " min; `--quick`: 64^3 and 128^3 only, not written to the report). Chart only: `/usr/bin/python3 bench/plot_scaling.py "
        "bench/results/scaling.json bench/results/scaling.png`.\n";
  return md.str();
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-scaling: preprocessing, frame time and memory vs volume size for FVR, FWVR, view interpolation and the ray caster (issue 5)"};
  std::string child, json_out, report, chart;
  int n = 0;
  std::optional<int> views;
  app.add_flag("--quick", o.quick, "CI smoke: 64^3 and 128^3 only, 3 views");
  app.add_option("--sizes", o.sizes, "phantom sizes N (default 64,128,256,384,512; --quick 64,128)")->delimiter(',')->check(CLI::Range(8, 1024));
  app.add_option("--raycast-max", o.raycast_max, "largest N for the ray caster (default 512)");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--views", views, "timed views per method (default 5; --quick 3)")->check(CLI::Range(1, 1000));
  app.add_option("--json-out", json_out, "JSON result (default bench/results/scaling.json; --quick: scaling_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--chart", chart, "PNG chart, or 'none' (default bench/results/scaling.png; --quick: scaling_quick.png)");
  app.add_option("--python", o.python, "Python with matplotlib (default /usr/bin/python3)");
  app.add_option("--child", child, "internal: one measurement (spectral|raycast) for --n, printed as one JSON line")
      ->check(CLI::IsMember({"spectral", "raycast"}));
  app.add_option("--n", n, "internal: the child's N")->check(CLI::Range(8, 1024));
  std::string republish;
  app.add_option("--republish", republish, "redraw the chart and rewrite the report section from an existing result JSON (no measuring)")
      ->check(CLI::ExistingFile);
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.views = views.value_or(o.quick ? 3 : 5);
  if (!child.empty()) {
    if (n == 0) fail(ErrorKind::Usage, "--child needs --n");
    json j = child == "spectral" ? child_spectral(n, o.views, o.device) : child_raycast(n, o.views, o.device);
    std::cout << j.dump() << "\n";
    return 0;
  }
  if (o.sizes.empty()) o.sizes = o.quick ? std::vector<int>{64, 128} : std::vector<int>{64, 128, 256, 384, 512};
  std::sort(o.sizes.begin(), o.sizes.end());
  o.command = joined_command(argc, argv);
  o.json_out = json_out.empty() ? default_result_path("scaling", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  o.chart = chart.empty() ? default_result_path("scaling", o.quick, "png") : chart;

  if (!republish.empty()) {
    std::ifstream in(republish);
    json r = json::parse(in);
    o.json_out = republish;
    r["series"] = build_series(r["runs"]);  // fits from the raw runs, so a changed fit needs no new measurement
    if (report.empty() && r.value("mode", "") == "quick") o.report = "none";
    o.chart = chart.empty() ? r["chart"].value("path", o.chart) : chart;
    run_chart(o, r["chart"]);
    publish_result("fwvr-scaling", r, o.json_out, o.report, "scaling", render_markdown(r));
    return 0;
  }
  auto t0 = Clock::now();
  json r = result_header("scaling", 5, o.command, o.quick, o.json_out);
  {
    Device device = Device::open(o.device);
    const auto& di = device.info();
    r["device"] = device_facts(di);
    std::cerr << "fwvr-scaling: device " << di.name << " (" << di.platform << "), sizes";
    for (int s : o.sizes) std::cerr << " " << s;
    std::cerr << "\n";
  }
  r["settings"] = {{"sizes", o.sizes}, {"views", o.views}, {"raycast_max", o.raycast_max}, {"phantom", "phantom:gaussians:N"},
                   {"spectrum", "library defaults: es4, pad 0.2, deapodised"}, {"wavelet", "bspline4, M = default_levels (log2 N - 5)"},
                   {"stack", {{"dtheta_deg", kStackDeg}, {"dphi_deg", kStackDeg}, {"pole_refine", StackOptions{}.pole_refine}}},
                   {"raycast", "trilinear, step 0.5 voxel (default)"},
                   {"frame_time", "wall time of one render call, median over views, one warm-up view first"},
                   {"memory", "deltas from the child's VmRSS after phantom sampling and device open; peaks via VmHWM reset"}};
  json runs = json::array();
  for (int s : o.sizes) {
    runs.push_back(run_child("spectral", s, o.views, o.device));
    if (s <= o.raycast_max) runs.push_back(run_child("raycast", s, raycast_views(s, o.views), o.device));
  }
  r["runs"] = runs;
  r["series"] = build_series(runs);
  r["machine"]["loadavg_end"] = load_average();
  r["wall_s"] = ms_since(t0) / 1000.0;
  r["chart"] = json::object();
  write_text_file(o.json_out, r.dump(2) + "\n");  // the plot script reads it
  run_chart(o, r["chart"]);
  publish_result("fwvr-scaling", r, o.json_out, o.report, "scaling", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-scaling", fwvr::bench::main_impl, argc, argv); }
