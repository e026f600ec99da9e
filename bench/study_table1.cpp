// table1: the paper's Table I for Algorithm 2 (FWVR). Per view, on the CThead (M = 3) and its 2x reduction (M
// = 2): the slice extraction (+ half-to-full expansion), the Fourier-wavelet decomposition, then each level K = M..0 of
// the progressive refinement, with the non-pyramidal (default) and the pyramidal reconstruction, plus the native
// level-M preview; then the error of each level against level 0 for M = 1..5 at the paper's worst view.
#include "harness.hpp"

namespace fwvr::bench {
namespace {

constexpr const char* kWavelet = "bspline4";  // the paper's fourth-order (cubic) B-spline wavelet

// One progressive sequence as a viewer runs it: start, image(M) ... image(0), then the native
// image(M) (it reads only C^M and does not touch the accumulated reconstruction).
struct Sequence {
  WaveletTimes start, native;
  std::vector<WaveletTimes> level;  // level[K]
  double wall() const {
    double w = start.total_ms;
    for (const auto& t : level) w += t.total_ms;
    return w;
  }
};

Sequence run_sequence(FwvrRenderer& r, const View& view, const ImageGeometry& geom) {
  Sequence s;
  s.level.resize(std::size_t(r.levels()) + 1);
  s.start = r.start(view, geom);
  for (int k = r.levels(); k >= 0; --k) r.image(k, false, &s.level[std::size_t(k)]);
  r.image(r.levels(), true, &s.native);
  return s;
}

// Per-stage and cumulative samples over the views of one scheme. Stages: slice, expand, fwd,
// start_wall, start_over, L{K}_fwr/_ifft/_wall/_over, native_*; cumulative: cum_sum_* (device +
// host FFT) and cum_wall_* to the FWD and to each level in refinement order M ... 0.
struct SchemeSamples {
  NamedSamples s;
  void add(const Sequence& q) {
    auto& t = q.start;
    s["slice"].push_back(t.slice_ms), s["expand"].push_back(t.expand_ms), s["fwd"].push_back(t.fwd_ms);
    s["start_wall"].push_back(t.total_ms);
    s["start_over"].push_back(t.total_ms - t.slice_ms - t.expand_ms - t.fwd_ms);  // uploads, enqueue/wait latency
    double sum = t.slice_ms + t.expand_ms, wall = t.total_ms;
    s["cum_sum_slice"].push_back(sum);
    s["cum_sum_fwd"].push_back(sum += t.fwd_ms);
    s["cum_wall_fwd"].push_back(wall);
    for (int k = int(q.level.size()) - 1; k >= 0; --k) {
      const auto& l = q.level[std::size_t(k)];
      const std::string L = std::string(1, 'L').append(std::to_string(k));
      s[L + "_fwr"].push_back(l.fwr_ms), s[L + "_ifft"].push_back(l.ifft_ms), s[L + "_wall"].push_back(l.total_ms);
      s[L + "_over"].push_back(l.total_ms - l.fwr_ms - l.ifft_ms);
      s["cum_sum_" + L].push_back(sum += l.fwr_ms + l.ifft_ms);
      s["cum_wall_" + L].push_back(wall += l.total_ms);
    }
    s["native_ifft"].push_back(q.native.ifft_ms), s["native_wall"].push_back(q.native.total_ms);
    s["native_over"].push_back(q.native.total_ms - q.native.ifft_ms);
    s["cum_sum_native"].push_back(t.slice_ms + t.expand_ms + t.fwd_ms + q.native.ifft_ms);
    s["cum_wall_native"].push_back(t.total_ms + q.native.total_ms);
  }
  json medians() const { return stats_json(s); }
};

// The measured views: the paper's Fig. 3 orbit (theta 90), its worst view and a few oblique ones.
std::vector<View> view_list(bool quick) {
  if (quick) return {View::degrees(90, 0), View::degrees(90, 166), View::degrees(60, 200)};
  std::vector<View> v;
  for (int i = 0; i < 10; ++i) v.push_back(View::degrees(90, 36.0 * i));
  for (auto [t, p] : {std::pair{90, 166}, {45, 30}, {60, 200}, {120, 110}, {30, 300}}) v.push_back(View::degrees(t, p));
  return v;
}

json bench_volume(Context& ctx, const std::string& name, const char* column, int levels, const Volume& volume) {
  std::cerr << "  " << name << " (M = " << levels << ")\n";
  FwvrRenderer np(ctx.device, volume, {}, WaveletOptions{kWavelet, levels, false}, FftBackend::fftw);
  FwvrRenderer py(ctx.device, volume, {}, WaveletOptions{kWavelet, levels, true}, FftBackend::fftw);
  const ImageGeometry geom = np.default_geometry();
  run_sequence(np, kWarmupView, geom), run_sequence(py, kWarmupView, geom);
  const int repeats = 3;
  SchemeSamples best_np, best_py, all_np, all_py;
  NamedSamples fvr;
  json raw_np = json::array(), raw_py = json::array();
  const auto views = view_list(ctx.quick());
  auto la0 = load_average();
  for (std::size_t i = 0; i < views.size(); ++i) {
    // `repeats` whole sequences per view and scheme; the one with the least wall time represents
    // the view (coherent, so its cumulative times add up): a scheduler slice lost to another job
    // is noise about the machine. The schemes alternate which goes first.
    auto one = [&](FwvrRenderer& r, SchemeSamples& best_s, SchemeSamples& all_s, json& raw) {
      std::optional<Sequence> best;
      json walls = json::array();
      for (int k = 0; k < repeats; ++k) {
        Sequence q = run_sequence(r, views[i], geom);
        all_s.add(q);
        walls.push_back(q.wall());
        if (!best || q.wall() < best->wall()) best = q;
      }
      best_s.add(*best);
      raw.push_back({{"view_deg", views[i]}, {"sequence_wall_ms", walls}});
    };
    in_turn(
        i, [&] { one(np, best_np, all_np, raw_np); }, [&] { one(py, best_py, all_py, raw_py); });
    // Reference: the plain FVR frame of the same spectrum, grid and view, at the same moment.
    FrameTimes best_f;
    double best_wall = 1e300;
    for (int k = 0; k < repeats; ++k) {
      FrameTimes f;
      auto t0 = Clock::now();
      np.fvr().render(views[i], geom, &f);
      if (double w = ms_since(t0); w < best_wall) best_wall = w, best_f = f;
    }
    fvr["slice"].push_back(best_f.slice_ms), fvr["tables"].push_back(best_f.tables_ms);
    fvr["ifft"].push_back(best_f.ifft_ms + best_f.crop_ms), fvr["wall"].push_back(best_wall);
  }
  auto scheme = [](const SchemeSamples& best, const SchemeSamples& all, const json& raw) {
    return json{{"medians", best.medians()}, {"medians_all_runs", all.medians()}, {"per_view", raw}};
  };
  json v = volume;
  v.update({{"name", name}, {"paper_column", column}, {"levels", levels}, {"views", views.size()}});
  v.update({{"repeats", repeats}, {"image", geom}, {"slice_grid", np.slice_size(geom)}});
  v["preprocess"] = {{"total_ms", np.fvr().preprocess_times().total_ms}};
  v["loadavg_during"] = {la0, load_average()};
  v["fvr_reference"] = {{"medians", stats_json(fvr)}};
  v["schemes"] = {{"non_pyramidal", scheme(best_np, all_np, raw_np)}, {"pyramidal", scheme(best_py, all_py, raw_py)}};
  return v;
}

// The error of each level against level 0 (and level 0 against FVR) for M = 1..max_levels.
json error_table(Context& ctx, const Volume& volume, const std::string& name, int max_levels) {
  const View view = View::degrees(90, 166);
  json out = {{"volume", name}, {"theta_deg", 90}, {"phi_deg", 166}, {"wavelet", kWavelet}};
  out.update({{"rows", json::array()}, {"skipped", json::array()}});
  for (int M = 1; M <= max_levels; ++M) {
    try {
      FwvrRenderer r(ctx.device, volume, {}, WaveletOptions{kWavelet, M, false}, FftBackend::fftw);
      const ImageGeometry geom = r.default_geometry();
      r.start(view, geom);
      std::vector<Image> img(std::size_t(M) + 1);
      for (int k = M; k >= 0; --k) img[std::size_t(k)] = r.image(k);
      json rows = json::array();
      for (int k = M; k >= 1; --k) {
        json row = grey_stats(img[std::size_t(k)], img[0]);
        row.update({{"level", k}, {"rel_l2", rel_l2(img[std::size_t(k)], img[0])}});
        rows.push_back(row);
      }
      const int grid = r.slice_size(geom);
      json row = {{"levels", M}, {"slice_grid", grid}, {"coarsest_bins", grid >> M}, {"per_level", rows}};
      row["level0_vs_fvr_rel_l2"] = rel_l2(img[0], r.fvr().render(view, geom));
      out["rows"].push_back(row);
    } catch (const Error& e) {
      out["skipped"].push_back({{"levels", M}, {"reason", e.what()}});
    }
  }
  return out;
}

}  // namespace

json study_table1(Context& ctx) {
  SpectrumOptions so;
  json r = {{"skipped", json::array()}, {"volumes", json::array()}};
  r["settings"] = {
      {"wavelet", kWavelet}, {"pad", so.pad}, {"interp", spectrum_kernel_name(so.kernel)}, {"fft", "fftw"}};
  r["settings"].update({{"geometry", "default (full size)"}, {"warmup_view_deg", kWarmupView}});
  if (ctx.lacks_cthead(r)) return r;
  r["volumes"].push_back(bench_volume(ctx, "cthead-128x128x56", "small", 2, *ctx.cthead_half()));
  if (!ctx.quick()) r["volumes"].push_back(bench_volume(ctx, "cthead-256x256x113", "large", 3, *ctx.cthead()));
  r["errors"] = ctx.quick() ? error_table(ctx, *ctx.cthead_half(), "cthead-128x128x56", 3)
                            : error_table(ctx, *ctx.cthead(), "cthead-256x256x113", 5);
  return r;
}

}  // namespace fwvr::bench
