// interp: Algorithm 3 (view interpolation) against direct FWVR, the paper's Figs. 3-5, on the CThead at M = 3
// and its 2x reduction at M = 2. For each stack (Δθ, Δφ, pole refinement K, whole sphere or the paper's hemisphere) and
// scheme, over two sweeps (θ = 90° around φ, and φ = 45° through the poles): grey L∞, RMS and within-5 per view; at the
// worst view the cumulative histogram and the difference image (.npy in $TMPDIR/fwvr-interp-diff); and the frame times
// (native, full size) beside direct FWVR's.
#include "harness.hpp"

namespace fwvr::bench {
namespace {

struct StackConfig {
  std::string label;
  double dtheta, dphi;
  int refine;
  bool hemisphere;
  std::vector<ViewScheme> schemes;
  bool timed;  // measure native frame times too
};

// a − b in docs/contract.md grey values (min(b) → 0, max(b) → 255), for the difference images.
Image grey_difference(const Image& a, const Image& b) {
  auto [lo, hi] = std::minmax_element(b.pixels.begin(), b.pixels.end());
  const double scale = *hi > *lo ? 255.0 / (*hi - *lo) : 1.0;
  Image d(a.width, a.height);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) d.pixels[i] = float((a.pixels[i] - b.pixels[i]) * scale);
  return d;
}

json run_dataset(Context& ctx, const std::string& name, const Volume& volume, int levels,
                 const std::vector<StackConfig>& configs, double step) {
  const std::string diff_dir = (std::filesystem::temp_directory_path() / "fwvr-interp-diff").string();
  std::filesystem::create_directories(diff_dir);
  auto t0 = Clock::now();
  FwvrRenderer fwvr(ctx.device, volume, {}, WaveletOptions{"bspline4", levels});
  const double preprocess_ms = ms_since(t0);
  const ImageGeometry g = fwvr.default_geometry();
  const int M = fwvr.levels();
  std::vector<std::pair<std::string, std::vector<View>>> sweeps = {{"phi_sweep_theta90", {}},
                                                                   {"theta_sweep_phi45", {}}};
  for (double p = 0; p < 360 - 1e-9; p += step) sweeps[0].second.push_back(View::degrees(90, p));
  for (double t = 0; t <= 180 + 1e-9; t += step) sweeps[1].second.push_back(View::degrees(t, 45));
  // The references (direct FWVR at level M, full size) and the time of such a direct frame.
  std::vector<std::vector<Image>> exact;
  std::vector<double> direct_full_ms;
  for (const auto& [sweep_name, views] : sweeps) {
    ViewSweep s = sweep(
        views, [&](const View& v) { return fwvr.render(v, g, M, false); }, nullptr, true);
    exact.push_back(std::move(s.images));
    direct_full_ms.insert(direct_full_ms.end(), s.ms.begin(), s.ms.end());
  }
  std::vector<View> off_sweep;  // views off the sweeps, for the native frame times
  for (int r = 0; r < 100; ++r) off_sweep.push_back(View::degrees(90 - 0.7 * r, 3.3 * r));
  const std::vector<View> direct_views(off_sweep.begin(), off_sweep.begin() + 20);
  const double direct_native =
      stats_of(sweep(direct_views, [&](const View& v) { return fwvr.render(v, g, M, true); }).ms).median;
  json runs = json::array();
  for (const StackConfig& c : configs) {
    ViewStack stack = ViewStack::build(fwvr, volume, g, {c.dtheta, c.dphi, c.refine, c.hemisphere});
    std::cerr << "  " << name << " stack " << c.label << ": " << stack.info().nodes << " nodes\n";
    for (ViewScheme scheme : c.schemes) {
      json run = {{"stack", c.label}, {"dtheta_deg", c.dtheta}, {"dphi_deg", c.dphi}, {"pole_refine", c.refine}};
      run.update({{"hemisphere", c.hemisphere}, {"scheme", view_scheme_name(scheme)}, {"nodes", stack.info().nodes}});
      run.update({{"stack_bytes", stack.info().bytes}, {"build_ms", stack.info().build_ms}});
      std::vector<double> full_ms;
      for (std::size_t k = 0; k < sweeps.size(); ++k) {
        const auto& [sweep_name, views] = sweeps[k];
        ErrorSeries e;
        for (std::size_t i = 0; i < views.size(); ++i) {
          InterpTimes t;
          e.add(stack.render(views[i], false, scheme, &t), exact[k][i]);
          full_ms.push_back(t.total_ms);
        }
        const std::size_t worst = e.worst();
        const Image worst_image = stack.render(views[worst], false, scheme);     // untimed: the same image again
        const GreyStats worst_stats = grey_stats(worst_image, exact[k][worst]);  // and its cumulative histogram
        const std::string npy =
            diff_dir + "/" + name + "_" + c.label + "_" + view_scheme_name(scheme) + "_" + sweep_name + ".npy";
        write_npy(npy, grey_difference(worst_image, exact[k][worst]));
        json& r = run[sweep_name];
        r = {{"grey_linf", e.grey_linf}, {"grey_rms", e.grey_rms}, {"within5", e.within5}};
        r.update({{"worst_difference_npy", npy}, {"worst_view_deg", views[worst]}});
        r["max_grey_linf"] = stats_of(e.grey_linf).max;
        r.update({{"max_grey_rms", stats_of(e.grey_rms).max}, {"worst_within5", worst_stats.within5}});
        r.update({{"worst_grey_linf", worst_stats.grey_linf}, {"worst_grey_rms", worst_stats.grey_rms}});
        r["worst_cumulative"] = worst_stats.cumulative;
      }
      run["frame_full_ms_median"] = stats_of(full_ms).median;
      if (c.timed) {
        std::vector<double> native_ms;
        for (const View& v : off_sweep) {
          InterpTimes t;
          stack.render(v, true, scheme, &t);
          native_ms.push_back(t.total_ms);
        }
        const double native = stats_of(native_ms).median;
        run.update({{"frame_native_ms_median", native}, {"speedup_native", direct_native / native}});
        run["speedup_full"] = stats_of(direct_full_ms).median / stats_of(full_ms).median;
      }
      runs.push_back(run);
    }
  }
  const char* halved = "2x2x2 block means of the CThead: 128x128x56, spacing 2:2:4 mm";
  json d = {{"dataset", name}, {"dims", volume.dims}, {"spacing", volume.spacing}, {"levels", M}, {"image", g}};
  d.update({{"downsampling", name == "cthead128" ? halved : "none"}, {"slice_size", fwvr.slice_size(g)}});
  d.update({{"coef_size", fwvr.slice_size(g) >> M}, {"preprocess_ms", preprocess_ms}, {"step_deg", step}});
  d.update({{"direct_full_ms_median", stats_of(direct_full_ms).median}, {"direct_native_ms_median", direct_native}});
  d["runs"] = runs;
  return d;
}

}  // namespace

json study_interp(Context& ctx) {
  if (!ctx.cthead()) return {{"interp_cthead_M3", {{"skipped", ctx.cthead_missing()}}}};
  const ViewScheme bl = ViewScheme::bilinear, cr = ViewScheme::cubic;
  // d10 / d5: the default whole-sphere stacks (K = 2); d10-hemisphere: the paper's layout (mirrored beyond 90°);
  // d10-K1: the paper's regular grid at the pole; d10x5: what finer azimuths alone buy on the φ sweep, against memory;
  // d15..d30: coarser grids, for the error against the increment (increments must divide 90°: 22.5° stands in for 20°).
  const StackConfig k1{"d10-K1", 10, 10, 1, false, {bl, cr}, false}, d10x5{"d10x5", 10, 5, 2, false, {bl, cr}, false};
  const StackConfig d15{"d15", 15, 15, 2, false, {bl}, false}, d30{"d30", 30, 30, 2, false, {bl}, false};
  const StackConfig d22{"d22.5", 22.5, 22.5, 2, false, {bl}, false};
  if (ctx.quick())  // 7° view steps: off the 10° nodes
    return {
        {"interp_cthead128_M2",
         run_dataset(ctx, "cthead128", *ctx.cthead_half(), 2,
                     {{"d10", 10, 10, 2, false, {bl}, true}, {"d10-K1", 10, 10, 1, false, {bl}, false}, d30}, 7.0)}};
  const StackConfig d10{"d10", 10, 10, 2, false, {bl, cr}, true}, d5{"d5", 5, 5, 2, false, {bl, cr}, true};
  const StackConfig hemisphere{"d10-hemisphere", 10, 10, 2, true, {bl}, false};
  json r = {{"interp_cthead_M3", run_dataset(ctx, "cthead", *ctx.cthead(), 3, {d10, hemisphere, k1, d10x5, d5}, 1.0)}};
  r["interp_cthead128_M2"] = run_dataset(ctx, "cthead128", *ctx.cthead_half(), 2, {d10, d5, d15, d22, d30}, 1.0);
  return r;
}

}  // namespace fwvr::bench
