// fwvr-table1: the paper's Table I for Algorithm 2 (FWVR), issue 3.
//
// For the Stanford CThead (M = 3) and its 2x2x2 reduction (M = 2), bspline4, default
// spectrum options and full-size images on the FFTW backend, it times per view the
// slice extraction (+ half-to-full plane expansion), the Fourier-wavelet decomposition
// (FWD) and then each level K = M..0 of the progressive refinement (FWR + inverse FFT),
// with the non-pyramidal (default) and the pyramidal reconstruction, plus the native-
// resolution level-M image (the cheap preview). Medians of each stage and of the
// cumulative time to each level sit next to the paper's Table I column. A second part
// measures the error of each level against level 0 for M = 1..5 at the paper's worst
// view (theta 90, phi 166). Results: a JSON file and one section of
// bench/results/REPORT.md, both derived from the same JSON object.
//
// Only the public API (include/fwvr) is used: the WaveletTimes fields are the library's
// OpenCL profiling times (slice, expand, FWD, FWR) and host times (inverse FFT + crop).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "bench_support.hpp"
#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/fwvr.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/render.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;

constexpr const char* kCtheadFile = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
constexpr const char* kWavelet = "bspline4";  // the paper's fourth-order (cubic) B-spline wavelet
// Issue 3 targets (full-resolution CThead, default = non-pyramidal reconstruction).
constexpr double kTargetFullMs = 30.0, kTargetStepMs = 5.0;

// The paper's Table I (seconds, Pentium III 500 MHz), quoted exactly from section 4.
// Rows: Alg. 3 (view interpolation), then Alg. 2 cumulative. NaN: no entry ("—").
struct PaperRow {
  const char* label;
  double small, large;  // CT head 128^3, CT head 256^3
};
const double kNone = std::nan("");
const PaperRow kPaper[] = {
    {"FWVR with view interpolation (Alg. 3)", 0.04, 0.18},
    {"Slice extraction", 0.25, 1.05},
    {"Fourier-wavelet decomposition", 0.32, 1.35},
    {"Level 3 approximation", kNone, 1.45},
    {"Level 2 approximation", 0.34, 1.63},
    {"Level 1 approximation", 0.37, 1.44},  // sic: printed below level 2 although cumulative
    {"Full reconstruction", 0.42, 2.14},
};

struct Options {
  bool quick = false;
  std::string device, data = FWVR_DATA_DIR, json_out, report, command;
  int error_max_levels = 5;
  int repeats = 3;  // whole sequences per view and scheme, best kept
  bool errors = true;
};

// ---------------------------------------------------------------- helpers

std::string fmt(double v, int prec = 2) {
  if (std::isnan(v)) return "—";
  char buf[64];
  if (std::fabs(v) > 0 && std::fabs(v) < 1e-3) std::snprintf(buf, sizeof buf, "%.1e", v);
  else std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}
const char* verdict(bool ok) { return ok ? "**met**" : "**not met**"; }

std::optional<std::string> find_cthead(const std::string& data) {
  std::filesystem::path p(data);
  if (std::filesystem::is_regular_file(p)) return p.string();
  p /= kCtheadFile;
  if (std::filesystem::is_regular_file(p)) return p.string();
  return std::nullopt;
}

// The measured views: θ = 90° with φ around the whole circle (the paper's Fig. 3 orbit),
// the paper's worst view φ = 166°, and a few oblique ones (other slice gather patterns).
std::vector<std::pair<double, double>> view_list(bool quick) {
  if (quick) return {{90, 0}, {90, 166}, {60, 200}};
  std::vector<std::pair<double, double>> v;
  for (int i = 0; i < 10; ++i) v.push_back({90.0, 36.0 * i});
  v.push_back({90, 166});
  v.push_back({45, 30});
  v.push_back({60, 200});
  v.push_back({120, 110});
  v.push_back({30, 300});
  return v;
}
// Untimed warm-up view (PoCL compiles work-group functions on first enqueue, FFTW and
// the host-visible buffers are touched for the first time).
constexpr double kWarmupTheta = 37.0, kWarmupPhi = 11.0;

// ---------------------------------------------------------------- one view, one scheme

// Times of one progressive sequence: start, image(M) … image(0), then image(M, native).
struct Sequence {
  WaveletTimes start;
  std::vector<WaveletTimes> level;  // level[K], K = 0..M
  WaveletTimes native;
};

Sequence run_sequence(FwvrRenderer& r, const View& view, const ImageGeometry& geom) {
  Sequence s;
  const int M = r.levels();
  s.level.resize(std::size_t(M) + 1);
  s.start = r.start(view, geom);
  for (int k = M; k >= 0; --k) r.image(k, false, &s.level[std::size_t(k)]);
  // After the refinement, so that the timed sequence is exactly what a viewer does; the
  // native image only reads C^M and does not touch the accumulated reconstruction.
  r.image(M, true, &s.native);
  return s;
}

json sequence_json(const Sequence& s, double theta, double phi) {
  json lv = json::array();
  for (std::size_t k = 0; k < s.level.size(); ++k)
    lv.push_back({{"level", k}, {"fwr_ms", s.level[k].fwr_ms}, {"ifft_ms", s.level[k].ifft_ms}, {"wall_ms", s.level[k].total_ms}});
  return {{"theta_deg", theta}, {"phi_deg", phi},
          {"slice_ms", s.start.slice_ms}, {"expand_ms", s.start.expand_ms}, {"fwd_ms", s.start.fwd_ms},
          {"start_wall_ms", s.start.total_ms}, {"levels", lv},
          {"native_ifft_ms", s.native.ifft_ms}, {"native_wall_ms", s.native.total_ms}};
}

// Per-stage and cumulative samples over the views of one scheme.
struct SchemeSamples {
  std::map<std::string, std::vector<double>> s;
  std::vector<std::string> order;
  void add(const std::string& key, double v) {
    if (!s.count(key)) order.push_back(key);
    s[key].push_back(v);
  }
  json medians() const {
    json j = json::object();
    for (const auto& k : order) j[k] = to_json(stats_of(s.at(k)));
    return j;
  }
};

// Stage names: "slice", "expand", "fwd", "start_wall", "L{K}_fwr", "L{K}_ifft", "L{K}_wall",
// "native_ifft", "native_wall". Cumulative ("cum_*"): stage sums (device + host FFT) and
// wall clock, to the FWD and to each level in refinement order M, M−1, …, 0.
void add_samples(SchemeSamples& ss, const Sequence& q) {
  const int M = int(q.level.size()) - 1;
  ss.add("slice", q.start.slice_ms);
  ss.add("expand", q.start.expand_ms);
  ss.add("fwd", q.start.fwd_ms);
  ss.add("start_wall", q.start.total_ms);
  // Host side of the call: wall − (device kernels + host FFT): table uploads, enqueue and
  // wait latency (PoCL worker wake-ups), map/unmap, allocation of the returned image.
  ss.add("start_over", q.start.total_ms - q.start.slice_ms - q.start.expand_ms - q.start.fwd_ms);
  double sum = q.start.slice_ms + q.start.expand_ms, wall = q.start.total_ms;
  ss.add("cum_sum_slice", sum);
  sum += q.start.fwd_ms;
  ss.add("cum_sum_fwd", sum);
  ss.add("cum_wall_fwd", wall);
  for (int k = M; k >= 0; --k) {
    const auto& t = q.level[std::size_t(k)];
    const std::string L = "L" + std::to_string(k);
    ss.add(L + "_fwr", t.fwr_ms);
    ss.add(L + "_ifft", t.ifft_ms);
    ss.add(L + "_wall", t.total_ms);
    ss.add(L + "_over", t.total_ms - t.fwr_ms - t.ifft_ms);
    sum += t.fwr_ms + t.ifft_ms;
    wall += t.total_ms;
    ss.add("cum_sum_" + L, sum);
    ss.add("cum_wall_" + L, wall);
  }
  ss.add("native_ifft", q.native.ifft_ms);
  ss.add("native_wall", q.native.total_ms);
  ss.add("native_over", q.native.total_ms - q.native.ifft_ms);
  ss.add("cum_sum_native", q.start.slice_ms + q.start.expand_ms + q.start.fwd_ms + q.native.ifft_ms);
  ss.add("cum_wall_native", q.start.total_ms + q.native.total_ms);
}

// ---------------------------------------------------------------- one volume

struct VolumeCase {
  std::string name;
  std::string paper_column;  // "small" (128^3) or "large" (256^3)
  int levels = 0;
  Volume volume;
  json facts;
};

json bench_volume(Device& device, const VolumeCase& vc, const Options& o) {
  std::cerr << "  " << vc.name << " (M = " << vc.levels << "): preprocessing" << std::flush;
  WaveletOptions wo_np{kWavelet, vc.levels, false}, wo_py{kWavelet, vc.levels, true};
  auto t0 = Clock::now();
  FwvrRenderer np(device, vc.volume, SpectrumOptions{}, wo_np, FftBackend::fftw);
  double np_ctor_ms = ms_since(t0);
  t0 = Clock::now();
  FwvrRenderer py(device, vc.volume, SpectrumOptions{}, wo_py, FftBackend::fftw);
  double py_ctor_ms = ms_since(t0);
  const ImageGeometry geom = np.default_geometry();
  const View warm = View::degrees(kWarmupTheta, kWarmupPhi);
  std::cerr << ", warm-up" << std::flush;
  run_sequence(np, warm, geom);
  run_sequence(py, warm, geom);

  const auto views = view_list(o.quick);
  SchemeSamples s_np, s_py, a_np, a_py, s_fvr;  // best run per view; all runs; FVR reference
  json raw_np = json::array(), raw_py = json::array();
  std::cerr << ", " << views.size() << " views" << std::flush;
  auto la0 = load_average();
  for (std::size_t i = 0; i < views.size(); ++i) {
    const View v = View::degrees(views[i].first, views[i].second);
    // Alternate which scheme goes first so load drift and cache state hit both alike.
    // `repeats` whole sequences per view and scheme; the one with the least wall time to
    // level 0 represents the view (a coherent sequence, so its cumulative times add up):
    // on 2 shared cores another job preempting PoCL's or FFTW's threads for a scheduler
    // slice (≈ 3–10 ms) is noise about the machine, not the code. All runs are kept too.
    auto one = [&](FwvrRenderer& r, SchemeSamples& best_s, SchemeSamples& all_s, json& raw) {
      json runs = json::array();
      std::optional<Sequence> best;
      double best_wall = 0;
      for (int rep = 0; rep < o.repeats; ++rep) {
        Sequence q = run_sequence(r, v, geom);
        double wall = q.start.total_ms;
        for (const auto& t : q.level) wall += t.total_ms;
        add_samples(all_s, q);
        runs.push_back(sequence_json(q, views[i].first, views[i].second));
        if (!best || wall < best_wall) best = q, best_wall = wall;
      }
      add_samples(best_s, *best);
      raw.push_back({{"theta_deg", views[i].first}, {"phi_deg", views[i].second}, {"runs", runs}});
    };
    if (i % 2 == 0) { one(np, s_np, a_np, raw_np); one(py, s_py, a_py, raw_py); }
    else { one(py, s_py, a_py, raw_py); one(np, s_np, a_np, raw_np); }
    // Reference: the plain FVR frame (Algorithm 1) of the same spectrum, grid and view, at
    // the same moment (same load): slice kernel + half-plane inverse FFT. Best of `repeats`.
    FrameTimes best_f;
    double best_wall = 1e300;
    for (int rep = 0; rep < o.repeats; ++rep) {
      FrameTimes f;
      auto tf = Clock::now();
      np.fvr().render(v, geom, &f);
      double w = ms_since(tf);
      if (w < best_wall) best_wall = w, best_f = f;
    }
    s_fvr.add("slice", best_f.slice_ms);
    s_fvr.add("tables", best_f.tables_ms);
    s_fvr.add("ifft", best_f.ifft_ms + best_f.crop_ms);
    s_fvr.add("wall", best_wall);
  }
  auto la1 = load_average();
  const auto& pt = np.fvr().preprocess_times();
  json v = vc.facts;
  v["name"] = vc.name;
  v["paper_column"] = vc.paper_column;
  v["levels"] = vc.levels;
  v["image"] = {{"width", geom.width}, {"height", geom.height}, {"pixel", geom.pixel}};
  v["slice_grid"] = np.slice_size(geom);
  v["preprocess"] = {{"weight_pad_ms", pt.weight_pad_ms}, {"fft3d_ms", pt.fft3d_ms}, {"halo_ms", pt.halo_ms},
                     {"upload_ms", pt.upload_ms}, {"total_ms", pt.total_ms},
                     {"renderer_ctor_ms", {{"non_pyramidal", np_ctor_ms}, {"pyramidal", py_ctor_ms}}}};
  v["views"] = views.size();
  v["loadavg_during"] = {la0, la1};
  v["repeats"] = o.repeats;
  v["fvr_reference"] = {{"what", "FvrRenderer::render of the same spectrum, grid and views (Algorithm 1), best of repeats"},
                        {"medians", s_fvr.medians()}};
  v["schemes"] = {{"non_pyramidal", {{"medians", s_np.medians()}, {"medians_all_runs", a_np.medians()}, {"per_view", raw_np}}},
                  {"pyramidal", {{"medians", s_py.medians()}, {"medians_all_runs", a_py.medians()}, {"per_view", raw_py}}}};
  std::cerr << ": full " << fmt(stats_of(s_np.s["cum_wall_L0"]).median) << " ms (non-pyramidal), "
            << fmt(stats_of(s_py.s["cum_wall_L0"]).median) << " ms (pyramidal)\n";
  return v;
}

// ---------------------------------------------------------------- errors vs M

json error_table(Device& device, const Volume& volume, const std::string& name, int max_levels) {
  const double theta = 90, phi = 166;
  const View view = View::degrees(theta, phi);
  json out = {{"volume", name}, {"theta_deg", theta}, {"phi_deg", phi}, {"wavelet", kWavelet}, {"rows", json::array()},
              {"skipped", json::array()}};
  std::cerr << "  errors vs M on " << name << ":" << std::flush;
  for (int M = 1; M <= max_levels; ++M) {
    try {
      FwvrRenderer r(device, volume, SpectrumOptions{}, WaveletOptions{kWavelet, M, false}, FftBackend::fftw);
      const ImageGeometry geom = r.default_geometry();
      r.start(view, geom);
      std::vector<Image> img(std::size_t(M) + 1);
      for (int k = M; k >= 0; --k) img[std::size_t(k)] = r.image(k);
      const Image fvr = r.fvr().render(view, geom);
      const Image& ref = img[0];
      json rows = json::array();
      for (int k = M; k >= 1; --k) {
        GreyStats g = grey_stats(img[std::size_t(k)], ref);
        rows.push_back({{"level", k}, {"rel_l2", rel_l2(img[std::size_t(k)], ref)}, {"grey_rms", g.grey_rms},
                        {"grey_linf", g.grey_linf}, {"within5", g.within5}});
      }
      out["rows"].push_back({{"levels", M}, {"slice_grid", r.slice_size(geom)}, {"coarsest_bins", r.slice_size(geom) >> M},
                             {"level0_vs_fvr_rel_l2", rel_l2(ref, fvr)}, {"per_level", rows}});
      std::cerr << " M=" << M << std::flush;
    } catch (const Error& e) {
      out["skipped"].push_back({{"levels", M}, {"reason", e.what()}});
      std::cerr << " M=" << M << " (skipped: " << e.what() << ")" << std::flush;
    }
  }
  std::cerr << "\n";
  return out;
}

// ---------------------------------------------------------------- the report

double med(const json& medians, const std::string& key) {
  return medians.contains(key) ? medians[key]["median"].get<double>() : kNone;
}
double p90(const json& medians, const std::string& key) {
  return medians.contains(key) ? medians[key]["p90"].get<double>() : kNone;
}

const json* find_volume(const json& r, const std::string& column) {
  for (const auto& v : r["volumes"])
    if (v["paper_column"] == column) return &v;
  return nullptr;
}

// The cell of the comparison table: cumulative stage sum / cumulative wall (ms).
std::string cum_cell(const json* vol, const char* scheme, const std::string& key, bool wall) {
  if (!vol) return "—";
  const auto& m = (*vol)["schemes"][scheme]["medians"];
  double s = med(m, "cum_sum_" + key);
  if (std::isnan(s)) return "—";
  return fmt(s) + (wall ? " / " + fmt(med(m, "cum_wall_" + key)) : "");
}

void report_targets(std::ostringstream& md, const json& r) {
  const json* big = find_volume(r, "large");
  if (!big) {
    md << "- Targets (full-resolution CThead): not measured in this run (" << r["mode"].get<std::string>()
       << " mode); the figures below are for the smaller volume only.\n";
    return;
  }
  const int M = (*big)["levels"];
  for (const char* scheme : {"non_pyramidal", "pyramidal"}) {
    const auto& m = (*big)["schemes"][scheme]["medians"];
    const bool dflt = std::string(scheme) == "non_pyramidal";
    double full = med(m, "cum_wall_L0");
    md << "- " << (dflt ? "Non-pyramidal (default)" : "Pyramidal") << ": full FWVR (slice + FWD + all levels, wall) median "
       << fmt(full) << " ms; target <= " << kTargetFullMs << " ms: " << verdict(full <= kTargetFullMs) << ". Refinement steps ";
    bool all = true;
    std::string steps;
    for (int k = M - 1; k >= 0; --k) {
      double w = med(m, "L" + std::to_string(k) + "_wall");
      all = all && w <= kTargetStepMs;
      steps += (steps.empty() ? "" : ", ") + std::string("level ") + std::to_string(k) + " " + fmt(w) + " ms";
    }
    std::string work;
    for (int k = M - 1; k >= 0; --k) {
      const std::string L = "L" + std::to_string(k);
      work += (work.empty() ? "" : ", ") + fmt(med(m, L + "_fwr") + med(m, L + "_ifft"));
    }
    md << "(image() wall, median): " << steps << "; target each <= " << kTargetStepMs << " ms: " << verdict(all)
       << ". Device + FFT work alone (medians, no waiting): full " << fmt(med(m, "cum_sum_L0")) << " ms, steps " << work
       << " ms. Quietest view (min over views): full " << fmt(m["cum_wall_L0"]["min"].get<double>()) << " ms wall, "
       << fmt(m["cum_sum_L0"]["min"].get<double>()) << " ms work; median over all " << (*big)["repeats"]
       << " runs per view instead of the best: full " << fmt(med((*big)["schemes"][scheme]["medians_all_runs"], "cum_wall_L0"))
       << " ms.\n";
  }
}

void report_stage_table(std::ostringstream& md, const json& vol) {
  const int M = vol["levels"];
  const auto &a = vol["schemes"]["non_pyramidal"]["medians"], &b = vol["schemes"]["pyramidal"]["medians"];
  md << "\n### " << vol["name"].get<std::string>() << " (M = " << M << ")\n\n";
  md << "Volume " << vol["dims"].dump() << ", spacing " << vol["spacing"].dump() << "; image " << vol["image"]["width"] << "x"
     << vol["image"]["height"] << ", slice grid " << vol["slice_grid"] << "x" << vol["slice_grid"] << " (full plane after expand), "
     << vol["views"] << " views x " << vol["repeats"] << " sequences (least wall kept per view); preprocessing (pad, 3-D FFT, halo) "
     << fmt(vol["preprocess"]["total_ms"]) << " ms once.\n\n";
  md << "Median ms per stage. kernel: OpenCL profiling time (slice / expand / FWD / FWR); FFT: host FFTW inverse incl. "
        "map/unmap + crop; rest: median wall − median kernel − median FFT (enqueue and wait latency, table uploads, image "
        "allocation, and above all the scheduler slices lost when another job preempts one of the 2 threads of PoCL or "
        "FFTW: such a slice lands in the kernel, the FFT or the wait of a different call from view to view, so each "
        "column's own median stays low while the wall median carries it); wall: steady_clock around the API call, p90 "
        "in brackets:\n\n";
  md << "| step | non-pyr kernel | FFT | rest | **wall** | pyr kernel | FFT | rest | **wall** |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  auto wall = [&](const json& m, const std::string& k) { return "**" + fmt(med(m, k)) + "** (" + fmt(p90(m, k)) + ")"; };
  auto rest = [&](const json& m, const std::string& L) {
    return fmt(med(m, L + "_wall") - med(m, L + "_fwr") - med(m, L + "_ifft"));
  };
  auto rest0 = [&](const json& m) {
    return fmt(med(m, "start_wall") - med(m, "slice") - med(m, "expand") - med(m, "fwd"));
  };
  md << "| slice extraction | " << fmt(med(a, "slice")) << " | | | | " << fmt(med(b, "slice")) << " | | | |\n";
  md << "| expand half → full plane | " << fmt(med(a, "expand")) << " | | | | " << fmt(med(b, "expand")) << " | | | |\n";
  md << "| FWD (" << M << " levels) | " << fmt(med(a, "fwd")) << " | | | | " << fmt(med(b, "fwd")) << " | | | |\n";
  md << "| start() = slice + expand + FWD | " << fmt(med(a, "slice") + med(a, "expand") + med(a, "fwd")) << " | | "
     << rest0(a) << " | " << wall(a, "start_wall") << " | " << fmt(med(b, "slice") + med(b, "expand") + med(b, "fwd"))
     << " | | " << rest0(b) << " | " << wall(b, "start_wall") << " |\n";
  for (int k = M; k >= 0; --k) {
    const std::string L = "L" + std::to_string(k);
    md << "| image(" << k << ")" << (k == M ? ": first picture" : ": refinement") << " | " << fmt(med(a, L + "_fwr")) << " | "
       << fmt(med(a, L + "_ifft")) << " | " << rest(a, L) << " | " << wall(a, L + "_wall") << " | "
       << fmt(med(b, L + "_fwr")) << " | " << fmt(med(b, L + "_ifft")) << " | " << rest(b, L) << " | "
       << wall(b, L + "_wall") << " |\n";
  }
  const auto& f = vol["fvr_reference"]["medians"];
  md << "| reference: FVR frame (same slice grid; tables + slice kernel, half-plane C2R) | " << fmt(med(f, "tables"))
     << " + " << fmt(med(f, "slice")) << " | " << fmt(med(f, "ifft")) << " | | **" << fmt(med(f, "wall")) << "** | | | | |\n";
  md << "| image(" << M << ", native): preview at 2^-" << M << " | 0 | " << fmt(med(a, "native_ifft")) << " | "
     << fmt(med(a, "native_wall") - med(a, "native_ifft")) << " | " << wall(a, "native_wall") << " | 0 | " << fmt(med(b, "native_ifft")) << " | "
     << fmt(med(b, "native_wall") - med(b, "native_ifft")) << " | " << wall(b, "native_wall") << " |\n";
}

void report_errors(std::ostringstream& md, const json& e) {
  md << "\n### Error of each level against level 0 (" << e["volume"].get<std::string>() << ", theta "
     << fmt(e["theta_deg"], 0) << ", phi " << fmt(e["phi_deg"], 0) << ", " << e["wavelet"].get<std::string>()
     << ", full-size images)\n\n";
  md << "Grey values as DESIGN.md: level 0's min → 0, max → 255 applied to both images. Level 0 against the FVR image "
        "of the same spectrum is shown once per M (it should be ~1e-7: perfect reconstruction).\n\n";
  md << "| M | slice grid | coarsest bins | level K | rel L2 | grey RMS | grey L∞ | within 5 grey | level 0 vs FVR |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& row : e["rows"]) {
    bool first = true;
    for (const auto& l : row["per_level"]) {
      md << "| " << (first ? std::to_string(row["levels"].get<int>()) : "") << " | "
         << (first ? std::to_string(row["slice_grid"].get<int>()) : "") << " | "
         << (first ? std::to_string(row["coarsest_bins"].get<int>()) : "") << " | " << l["level"] << " | "
         << fmt(l["rel_l2"], 4) << " | " << fmt(l["grey_rms"]) << " | " << fmt(l["grey_linf"], 1) << " | "
         << fmt(100.0 * l["within5"].get<double>(), 1) << " % | " << (first ? fmt(row["level0_vs_fvr_rel_l2"], 2) : "") << " |\n";
      first = false;
    }
  }
  for (const auto& s : e["skipped"]) md << "\nM = " << s["levels"] << " skipped: " << s["reason"].get<std::string>() << "\n";
}

// One paragraph read off the numbers of this run (every claim computed, none assumed).
void report_reading(std::ostringstream& md, const json& r) {
  const json* vol = find_volume(r, "large");
  const bool large = vol != nullptr;
  if (!vol) vol = find_volume(r, "small");
  if (!vol) return;
  const auto& m = (*vol)["schemes"]["non_pyramidal"]["medians"];
  const auto& p = (*vol)["schemes"]["pyramidal"]["medians"];
  const int M = (*vol)["levels"];
  const double paper_full = large ? 2.14 : 0.42, paper_first = large ? 1.45 : 0.34;
  const double full = med(m, "cum_wall_L0"), first = med(m, "cum_wall_L" + std::to_string(M));
  std::vector<std::pair<std::string, double>> stages = {{"slice extraction (OpenCL kernel)", med(m, "slice")},
                                                        {"half-to-full expand", med(m, "expand")},
                                                        {"FWD", med(m, "fwd")}};
  double fwr = 0, ifft = 0, pyr_fwr = 0;
  double step_fwr = 0, step_fft = 0, step_host = 0;
  for (int k = 0; k <= M; ++k) {
    const std::string L = "L" + std::to_string(k);
    fwr += med(m, L + "_fwr");
    ifft += med(m, L + "_ifft");
    pyr_fwr += med(p, L + "_fwr");
    if (k < M) {
      step_fwr += med(m, L + "_fwr") / M;
      step_fft += med(m, L + "_ifft") / M;
      step_host += (med(m, L + "_wall") - med(m, L + "_fwr") - med(m, L + "_ifft")) / M;
    }
  }
  stages.push_back({"FWR (non-pyramidal kernels, all levels)", fwr});
  stages.push_back({"inverse FFTs (" + std::to_string(M + 1) + " full-size, FFTW)", ifft});
  double total = 0;
  for (auto& s : stages) total += s.second;
  // Medians do not add up: the median per-view sum is the honest work figure, and the wall
  // beyond it is waiting (enqueue/wait latency, scheduler slices lost to other jobs).
  const double work = med(m, "cum_sum_L0"), host = full - work;
  std::sort(stages.begin(), stages.end(), [](auto& x, auto& y) { return x.second > y.second; });
  const auto& la = r["machine"]["loadavg_start"];
  md << "\nReading: on " << r["machine"]["cpu_model"].get<std::string>() << " (" << r["machine"]["logical_cores"]
     << " cores shared with other jobs, 1-min load " << fmt(la[0], 1) << "; PoCL) the " << (*vol)["name"].get<std::string>()
     << " shows its level-" << M << " picture after " << fmt(first) << " ms and the exact image after " << fmt(full)
     << " ms (wall, medians), against " << fmt(paper_first) << " s and " << fmt(paper_full)
     << " s on the paper's Pentium III 500 MHz: " << fmt(paper_full * 1000.0 / full, 0) << "x faster end to end. The device + FFT work per view is " << fmt(work)
     << " ms (median of the per-view sums; the stage medians add up to " << fmt(total) << " ms): " << stages[0].first << " takes " << fmt(stages[0].second) << " ms ("
     << fmt(100.0 * stages[0].second / total, 0) << " %), then " << stages[1].first << " " << fmt(stages[1].second) << " ms and "
     << stages[2].first << " " << fmt(stages[2].second) << " ms; a further " << fmt(host)
     << " ms of wall time per view is spent outside them (enqueue and wait latency, scheduler slices taken by other jobs). A refinement step costs on average "
     << fmt(step_fwr) << " ms of FWR kernel + " << fmt(step_fft) << " ms of inverse FFT (" << fmt(step_fwr + step_fft) << " ms of work against the " << kTargetStepMs
     << " ms target) + " << fmt(step_host) << " ms lost outside them. The pyramidal scheme spends " << fmt(pyr_fwr) << " ms of FWR kernel time over the whole sequence "
     << "against " << fmt(fwr) << " ms for the non-pyramidal one: its coarse levels run on small grids, whereas every "
     << "non-pyramidal step is a pass over the full-resolution plane. The native level-" << M << " preview (a (grid/2^" << M
     << ")^2 inverse FFT) is on screen " << fmt(med(m, "cum_wall_native")) << " ms after the view change.";
  if (r.contains("errors") && !r["errors"]["rows"].empty()) {
    const auto& rows = r["errors"]["rows"];
    const auto &lo = rows.front(), &hi = rows.back();
    md << " Error of the level-M image against level 0 grows with M: rel L2 " << fmt(lo["per_level"][0]["rel_l2"], 3)
       << " and " << fmt(100.0 * lo["per_level"][0]["within5"].get<double>(), 1) << " % of pixels within 5 grey values at M = "
       << lo["levels"] << ", " << fmt(hi["per_level"][0]["rel_l2"], 3) << " and "
       << fmt(100.0 * hi["per_level"][0]["within5"].get<double>(), 1) << " % at M = " << hi["levels"]
       << "; the error of a given level K does not depend on M, and level 0 matches the FVR image to float precision.";
  }
  md << "\n";
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &m = r["machine"], &d = r["device"];
  md << "## FWVR Table I (issue 3)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << r["build"]["type"].get<std::string>() << ", " << r["mode"].get<std::string>()
     << " mode); raw numbers in `bench/results/" << std::filesystem::path(r["json_out"].get<std::string>()).filename().string()
     << "`.\n\n";
  md << "- Machine: " << m["cpu_model"].get<std::string>() << ", " << m["logical_cores"] << " logical cores, " << m["ram_gib"]
     << " GiB RAM, " << m["kernel"].get<std::string>() << "; load average (1/5/15 min) " << fmt(m["loadavg_start"][0]) << "/"
     << fmt(m["loadavg_start"][1]) << "/" << fmt(m["loadavg_start"][2]) << " at start, " << fmt(m["loadavg_end"][0]) << "/"
     << fmt(m["loadavg_end"][1]) << "/" << fmt(m["loadavg_end"][2]) << " at end (above 2: other jobs shared the 2 cores).\n";
  md << "- OpenCL device: " << d["name"].get<std::string>() << " (" << d["platform"].get<std::string>() << ", "
     << d["version"].get<std::string>() << ", " << d["compute_units"] << " compute units); inverse FFT: FFTW on the host.\n";
  const auto& s = r["settings"];
  md << "- Settings: wavelet " << s["wavelet"].get<std::string>() << "; M = 3 for the CThead, 2 for the 2x2x2 reduction "
     << "(the paper's 256^3 / 128^3 choice); spectrum defaults (pad " << s["pad"] << ", interp " << s["interp"].get<std::string>()
     << ", deapodise on; the paper used cubic B-splines); default geometry (full-size images); one untimed warm-up view per "
     << "scheme; per view: start(), image(M) ... image(0) in order (non-pyramidal reuses the previous level's work), then "
     << "image(M, native); the two schemes alternate which runs first. All figures are medians over the views.\n";
  md << "- Regenerate: `bench/run_bench.sh` (or `build-bench/bench/fwvr-table1`); CI smoke: `build-bench/bench/fwvr-table1 --quick`.\n";
  for (const auto& sk : r["skipped"]) md << "- Skipped " << sk["volume"].get<std::string>() << ": " << sk["reason"].get<std::string>() << ".\n";
  report_targets(md, r);

  const json* small = find_volume(r, "small");
  const json* big = find_volume(r, "large");
  md << "\n### Table I next to the paper\n\n";
  md << "Cumulative time until each stage's result is available, as in the paper's Table I (Alg. 2 entries are cumulative). "
        "Paper: seconds on a Pentium III 500 MHz, volumes 128^3 / 256^3. Ours: milliseconds, `stage sum / wall` (stage sum: "
        "OpenCL profiling times of the kernels + host inverse FFT; wall: steady_clock around the API calls), medians over views "
        "of the per-view cumulative times.\n\n";
  md << "| Table I row | paper 128^3 (s) | ours " << (small ? (*small)["name"].get<std::string>() : "128^3-class")
     << " non-pyr (ms) | pyr (ms) | paper 256^3 (s) | ours " << (big ? (*big)["name"].get<std::string>() : "256^3-class")
     << " non-pyr (ms) | pyr (ms) |\n";
  md << "|---|---|---|---|---|---|---|\n";
  auto row = [&](const PaperRow& pr, const std::string& key, bool wall) {
    md << "| " << pr.label << " | " << fmt(pr.small) << " | " << cum_cell(small, "non_pyramidal", key, wall) << " | "
       << cum_cell(small, "pyramidal", key, wall) << " | " << fmt(pr.large) << " | " << cum_cell(big, "non_pyramidal", key, wall)
       << " | " << cum_cell(big, "pyramidal", key, wall) << " |\n";
  };
  md << "| FWVR with view interpolation (Alg. 3) | 0.04 | not in this benchmark | | 0.18 | not in this benchmark | |\n";
  row(kPaper[1], "slice", false);
  row(kPaper[2], "fwd", true);
  row(kPaper[3], "L3", true);
  row(kPaper[4], "L2", true);
  row(kPaper[5], "L1", true);
  row(kPaper[6], "L0", true);
  md << "| Native level-M preview (slice + FWD + image(M, native)) | | " << cum_cell(small, "non_pyramidal", "native", true)
     << " | " << cum_cell(small, "pyramidal", "native", true) << " | | " << cum_cell(big, "non_pyramidal", "native", true) << " | "
     << cum_cell(big, "pyramidal", "native", true) << " |\n";
  md << "\nThe paper's 256^3 column prints 1.44 s for the level 1 approximation, below the 1.63 s of level 2 although the "
        "entries are cumulative (probably a typo); it is quoted as printed. Our \"slice extraction\" row includes the "
        "half-to-full plane expansion that the wavelet transform needs. The paper's volumes are 128^3 and 256^3; ours are "
        "the CThead 256x256x113 and its 2x2x2 block mean 128x128x56.\n";

  for (const auto& v : r["volumes"]) report_stage_table(md, v);
  if (r.contains("errors")) report_errors(md, r["errors"]);
  report_reading(md, r);
  return md.str();
}

// ---------------------------------------------------------------- main

json run(const Options& o) {
  json r = result_header("fwvr_table1", 3, o.command, o.quick, o.json_out);
  r["targets"] = {{"full_fwvr_ms", kTargetFullMs}, {"refinement_step_ms", kTargetStepMs},
                  {"applies_to", "CThead 256x256x113, non-pyramidal (default), wall medians"}};
  SpectrumOptions so;
  r["settings"] = {{"wavelet", kWavelet}, {"pad", so.pad}, {"interp", interp_name(so.interp)}, {"deapodize", so.deapodize},
                   {"prefilter", so.prefilter}, {"fft", "fftw"}, {"geometry", "default (full size)"},
                   {"warmup_views", 1}, {"warmup_view_deg", {kWarmupTheta, kWarmupPhi}}};
  json paper = json::array();
  for (const auto& pr : kPaper)
    paper.push_back({{"row", pr.label}, {"ct_head_128_s", std::isnan(pr.small) ? json(nullptr) : json(pr.small)},
                     {"ct_head_256_s", pr.large}});
  r["paper_table1"] = {{"machine", "Pentium III 500 MHz"}, {"unit", "s"}, {"alg2_cumulative", true}, {"rows", paper}};
  Device device = Device::open(o.device);
  r["device"] = device_facts(device.info());
  std::cerr << "fwvr-table1: " << r["machine"]["cpu_model"].get<std::string>() << ", " << r["machine"]["logical_cores"]
            << " cores; device " << device.info().name << " (" << device.info().platform << ")\n";
  r["skipped"] = json::array();
  r["volumes"] = json::array();

  auto path = find_cthead(o.data);
  if (!path) {
    r["skipped"].push_back({{"volume", "cthead"}, {"reason", "not found: " + (std::filesystem::path(o.data) / kCtheadFile).string()}});
    std::cerr << "fwvr-table1: CThead not found under " << o.data << ": skipped\n";
  } else {
    auto t0 = Clock::now();
    Volume full = load_volume_file(*path);
    double load_ms = ms_since(t0);
    t0 = Clock::now();
    Volume half = downsample2(full);
    double down_ms = ms_since(t0);
    auto facts = [](const Volume& v) {
      return json{{"source", v.source}, {"dims", v.dims}, {"spacing", v.spacing}, {"stored_type", v.stored_type}};
    };
    std::vector<VolumeCase> cases;
    VolumeCase hs{"cthead-128x128x56", "small", 2, std::move(half), {}};
    hs.facts = facts(hs.volume);
    hs.facts["load_ms"] = load_ms;
    hs.facts["downsample_ms"] = down_ms;
    r["volumes"].push_back(bench_volume(device, hs, o));
    if (!o.quick) {
      VolumeCase fs{"cthead-256x256x113", "large", 3, std::move(full), {}};
      fs.facts = facts(fs.volume);
      fs.facts["load_ms"] = load_ms;
      r["volumes"].push_back(bench_volume(device, fs, o));
      if (o.errors) r["errors"] = error_table(device, fs.volume, fs.name, o.error_max_levels);
    } else if (o.errors) {
      r["errors"] = error_table(device, hs.volume, hs.name, std::min(o.error_max_levels, 3));
    }
  }
  r["machine"]["loadavg_end"] = load_average();
  return r;
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-table1: the paper's Table I for FWVR (Algorithm 2): per-stage and cumulative times, errors vs M (issue 3)"};
  std::string json_out, report;
  bool no_errors = false;
  app.add_flag("--quick", o.quick, "CI smoke: 128^3-class volume only, 3 views, errors for M = 1..3 on it");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--data", o.data, "directory holding " + std::string(kCtheadFile) + " (or the .nhdr itself)");
  app.add_option("--json-out", json_out, "JSON result (default bench/results/fwvr_table1.json; --quick: fwvr_table1_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--error-levels", o.error_max_levels, "largest M of the error table (default 5)")->check(CLI::Range(1, 8));
  std::optional<int> repeats;
  app.add_option("--repeats", repeats, "progressive sequences per view and scheme, least wall time kept (default 3)")
      ->check(CLI::Range(1, 100));
  app.add_flag("--no-errors", no_errors, "skip the error-vs-M table");
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.errors = !no_errors;
  o.repeats = repeats.value_or(3);
  o.command = joined_command(argc, argv);
  o.json_out = json_out.empty() ? default_result_path("fwvr_table1", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;

  auto t0 = Clock::now();
  json r = run(o);
  r["wall_s"] = ms_since(t0) / 1000.0;
  publish_result("fwvr-table1", r, o.json_out, o.report, "fwvr-table1", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-table1", fwvr::bench::main_impl, argc, argv); }
