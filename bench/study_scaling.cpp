// scaling: how preprocessing, frame time and memory grow with the volume size N for every method (FVR, FWVR
// at level 0 full size and native level M, view interpolation native and full size, the ray caster) on the
// Gaussian-blob phantom N^3, N = 64 ... 512. Every (N, method group) runs in a fresh child process, so the peak RSS of
// one measurement is not hidden by the freed heap of another: RSS values are deltas from the child's VmRSS after
// sampling the phantom and opening the device, peaks from VmHWM reset through /proc/self/clear_refs. The growth
// exponents are fitted by bench/summarize.py (scaling_series) from these runs.
#include "harness.hpp"

namespace fwvr::bench {
namespace {

constexpr double kStackDeg = 30.0;  // a coarse stack grid, so it builds in seconds at 512^3

struct Baseline {
  std::size_t rss = proc_status_bytes("VmRSS:");
  bool peak_reset = bool(std::ofstream("/proc/self/clear_refs") << "5");  // VmHWM := VmRSS (Linux >= 4.0)
  std::size_t delta(const char* key) const {
    std::size_t now = proc_status_bytes(key);
    return now > rss ? now - rss : 0;
  }
};

// Frame times of one method, and the first view's error against the exact projection (a
// check that larger N did not break accuracy; not for images that are not comparable).
template <class Render>
json frames(const std::vector<View>& views, const Phantom& ph, const ImageGeometry& g, Render&& render,
            bool error = true, bool warm_up = true) {
  ViewSweep s = sweep(views, render, nullptr, error, warm_up);
  json j = {{"frame_ms", s.timing()}, {"ms_median", stats_of(s.ms).median}};
  if (error) j["rel_l2_first_view"] = rel_l2(s.images[0], ph.project(views[0], g));
  return j;
}

// The spectrum-based methods for one N, all from one FwvrRenderer (its fvr() is the FVR plan
// on the same spectrum, so preprocessing is paid and measured once).
json child_spectral(Context& ctx, const Volume& vol, const Phantom& ph, const std::vector<View>& views) {
  const ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  const SpectrumOptions so;  // library defaults: es4, pad 0.2, deapodised
  json j = {{"plan", plan_memory(vol, so, g, ctx.device.info())}};
  Baseline base;
  auto t0 = Clock::now();
  FwvrRenderer fw(ctx.device, vol, so, WaveletOptions{});  // bspline4, M = log2 N - 5 as the paper
  const auto& pt = fw.fvr().preprocess_times();
  const int M = fw.levels();
  j.update({{"preprocess_ms", ms_since(t0)}, {"peak_reset", base.peak_reset}, {"rss_baseline_bytes", base.rss}});
  j["preprocess"] = {{"planes_ms", pt.plane_stage_ms}, {"columns_ms", pt.column_fft_ms}, {"upload_ms", pt.upload_ms}};
  j.update(
      {{"peak_preprocess_bytes", base.delta("VmHWM:")}, {"resident_after_preprocess_bytes", base.delta("VmRSS:")}});
  j.update({{"padded", fw.fvr().spectrum().padded}, {"levels", M}, {"slice_size", fw.slice_size(g)}});
  // The native level-M image is centred on level-0 pixel (2^M r, 2^M c), not on its own grid centre: no error for it.
  j["fvr"] = frames(views, ph, g, [&](const View& v) { return fw.fvr().render(v, g); });
  j["fwvr_full_l0"] = frames(views, ph, g, [&](const View& v) { return fw.render(v, g, 0, false); });
  j["fwvr_native_lM"] = frames(
      views, ph, g, [&](const View& v) { return fw.render(v, g, M, true); }, false);
  j.update({{"peak_render_bytes", base.delta("VmHWM:")}, {"resident_render_bytes", base.delta("VmRSS:")}});
  t0 = Clock::now();
  ViewStack stack = ViewStack::build(fw, vol, g, StackOptions{kStackDeg, kStackDeg});
  j["stack"] = {{"build_ms", ms_since(t0)}, {"nodes", stack.info().nodes}, {"bytes", stack.info().bytes}};
  j["stack"]["coef_size"] = stack.info().coef_size;
  // Full size on a 30° grid is far from the exact image by construction (the interp study's subject).
  j["interp_native"] = frames(
      views, ph, g, [&](const View& v) { return stack.render(v, true); }, false);
  j["interp_full"] = frames(
      views, ph, g, [&](const View& v) { return stack.render(v, false); }, false);
  j.update({{"peak_total_bytes", base.delta("VmHWM:")}, {"resident_total_bytes", base.delta("VmRSS:")}});
  return j;
}

// The ray caster (default: trilinear, half-voxel step) for one N; its frames cost O(N^3), so
// fewer views at large N and the warm-up on a 16^2 image.
json child_raycast(Context& ctx, const Volume& vol, const Phantom& ph, const std::vector<View>& views) {
  const ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  Baseline base;
  auto t0 = Clock::now();
  RayCaster rc(ctx.device, vol);
  json j = {{"preprocess_ms", ms_since(t0)}, {"upload_ms", rc.upload_ms()}, {"step", rc.step()}};
  j.update({{"peak_reset", base.peak_reset}, {"peak_preprocess_bytes", base.delta("VmHWM:")}});
  rc.render(kWarmupView, ImageGeometry{16, 16, g.pixel});
  j["raycast"] = frames(
      views, ph, g, [&](const View& v) { return rc.render(v, g); }, true, false);
  j["raycast"]["views"] = views.size();
  j["peak_total_bytes"] = base.delta("VmHWM:");
  return j;
}

}  // namespace

json study_scaling(Context& ctx) {
  const int views = ctx.views(5, 3);
  if (!ctx.opt.child.empty()) {
    Phantom ph;
    const Volume vol = Context::phantom("phantom:gaussians:" + std::to_string(ctx.opt.n), &ph);
    json j = ctx.opt.child == "raycast" ? child_raycast(ctx, vol, ph, spiral_views(views))
                                        : child_spectral(ctx, vol, ph, spiral_views(views));
    j.update({{"n", ctx.opt.n}, {"group", ctx.opt.child}, {"voxels", vol.count()}});
    return j;
  }
  const std::vector<int> sizes = ctx.quick() ? std::vector<int>{64, 128} : std::vector<int>{64, 128, 256, 384, 512};
  json runs = json::array();
  for (int n : sizes) {
    std::cerr << "  N = " << n << "\n";
    const int ray_views = n <= 128 ? std::min(views, 3) : n <= 256 ? std::min(views, 2) : 1;
    for (auto [group, v] : {std::pair{"spectral", views}, {"raycast", ray_views}}) {
      json j = ctx.child(group, n, v);
      j.update({{"n", n}, {"group", group}});
      runs.push_back(j);
    }
  }
  const json stack = {{"dtheta_deg", kStackDeg}, {"dphi_deg", kStackDeg}};
  json settings = {{"sizes", sizes}, {"views", views}, {"raycast_max", sizes.back()}, {"stack", stack}};
  settings["phantom"] = "phantom:gaussians:N";
  return {{"settings", settings}, {"runs", runs}};
}

}  // namespace fwvr::bench
