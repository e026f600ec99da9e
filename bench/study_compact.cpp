// compact: what a compact spectrum costs and saves. The int16 error against float32 on
// the CThead for several scale-block shapes, next to the interpolation error (es4 vs es8); the
// crop and per-axis padding sizes; and resident bytes per voxel, peak RSS and timings of a 512^3
// phantom, float32 and int16, each in a fresh child process (so their peaks do not mix).
#include "harness.hpp"

namespace fwvr::bench {
namespace {

json big_run(Context& ctx, const std::string& precision, int n, int views) {
  SpectrumOptions o;
  o.precision = parse_precision(precision);
  // The runtime's own footprint (OpenCL, compiled kernels, FFT libraries) does not grow with the
  // volume: measured first with a tiny volume through the same pipeline.
  {
    FvrRenderer warm(ctx.device, Context::phantom("phantom:gaussians:32"), o, FftBackend::fftw);
    warm.render(kWarmupView, warm.default_geometry());
  }
  const std::size_t rss_baseline = proc_status_bytes("VmRSS:");
  Volume vol = Context::phantom("phantom:gaussians:" + std::to_string(n));
  const std::size_t voxels = vol.count();
  MemoryPlan plan = plan_memory(vol, o, default_image_geometry(vol.dims, vol.spacing), ctx.device.info());
  auto t0 = Clock::now();
  FvrRenderer fvr(ctx.device, vol, o, FftBackend::fftw);
  const double pre_ms = ms_since(t0);
  std::vector<float>().swap(vol.voxels);  // the renderer keeps nothing of the volume
  const std::size_t rss_after = proc_status_bytes("VmRSS:");
  const ImageGeometry geo = fvr.default_geometry();
  std::vector<double> slice;
  ViewSweep s = sweep(spiral_views(views), [&](const View& v) {
    FrameTimes t;
    Image img = fvr.render(v, geo, &t);
    slice.push_back(t.slice_ms);
    return img;
  });
  slice.erase(slice.begin());  // the warm-up frame
  const double nv = double(voxels);
  json j = {{"n", n}, {"precision", precision}, {"voxels", voxels}, {"preprocess_ms", pre_ms}};
  j.update({{"rss_after_preprocess_bytes", rss_after}, {"rss_runtime_baseline_bytes", rss_baseline}});
  j.update({{"peak_rss_bytes", proc_status_bytes("VmHWM:")}, {"resident_bytes_per_voxel", double(rss_after) / nv}});
  j["resident_above_runtime_bytes_per_voxel"] = double(rss_after - std::min(rss_after, rss_baseline)) / nv;
  j["plan"] = {{"spectrum_bytes", plan.spectrum_device}, {"host_peak_bytes", plan.host_peak}};
  j["plan"]["spectrum_bytes_per_voxel"] = double(plan.spectrum_device) / nv;
  j.update({{"image", {geo.width, geo.height}}, {"slice_size", fvr.plan_info(geo).fft_size}});
  j.update({{"frame_ms", s.timing()}, {"slice_ms", stats_json(slice)}});
  return j;
}

json cthead_errors(Context& ctx, const Volume& vol) {
  std::vector<View> views = {View::degrees(90, 0),  View::degrees(90, 90), View::degrees(0, 0),
                             View::degrees(45, 30), View::degrees(63, 27), View::degrees(120, 200),
                             View::degrees(15, 300)};
  FvrRenderer ref(ctx.device, vol, {}, FftBackend::fftw);
  const ImageGeometry geo = ref.default_geometry();
  const std::vector<Image> f32 = sweep_of(ref, views, geo, nullptr, true).images;
  json out = {{"dims", vol.dims}, {"views", views}, {"int16", json::array()}};
  out["float32_spectrum_bytes"] = ref.spectrum().device_bytes();
  using Block = std::array<int, 3>;
  for (auto [name, block] : {std::pair{"block 4x4x4", Block{4, 4, 4}},
                             {"block 8x8x8", Block{8, 8, 8}},
                             {"block 16x16x16", Block{16, 16, 16}},
                             {"per z-plane", Block{0, 0, 1}},
                             {"global", Block{0, 0, 0}}}) {
    SpectrumOptions o;
    o.precision = Precision::int16, o.quant_block = block;
    FvrRenderer r(ctx.device, vol, o, FftBackend::fftw);
    ErrorSeries e;
    for (std::size_t i = 0; i < views.size(); ++i) e.add(r.render(views[i], geo), f32[i]);
    double mean = 0;
    for (double x : e.rel_l2) mean += x / double(e.rel_l2.size());
    json q = {{"scheme", name}, {"block", block}, {"max_rel_l2", stats_of(e.rel_l2).max}, {"mean_rel_l2", mean}};
    q.update({{"max_grey_linf", stats_of(e.grey_linf).max}, {"max_grey_rms", stats_of(e.grey_rms).max}});
    q["spectrum_bytes"] = r.spectrum().device_bytes();
    out["int16"].push_back(q);
  }
  SpectrumOptions crop, cubic;
  crop.crop = true, cubic.cubic_padding = true;
  FvrRenderer r8(ctx.device, vol, spectrum_options("es8"), FftBackend::fftw);
  double worst = 0;  // the interpolation error for scale: es4 (the default) against es8 (about exact)
  for (std::size_t i = 0; i < views.size(); ++i) worst = std::max(worst, rel_l2(f32[i], r8.render(views[i], geo)));
  out.update({{"interp_es4_vs_es8_max_rel_l2", worst}, {"padded_per_axis", ref.spectrum().padded}});
  out["crop_box"] = FvrRenderer(ctx.device, vol, crop, FftBackend::fftw).spectrum().box;
  out["spectrum_bytes_per_axis_padding"] = ref.spectrum().device_bytes();
  out["spectrum_bytes_cubic_padding"] = plan_memory(vol, cubic, geo, ctx.device.info()).spectrum_float32;
  return out;
}

}  // namespace

json study_compact(Context& ctx) {
  const int n = ctx.opt.n > 0 ? ctx.opt.n : ctx.quick() ? 64 : 512, views = ctx.views(9, 3);
  if (!ctx.opt.child.empty()) return big_run(ctx, ctx.opt.child, n, views);
  json r;
  if (const Volume* ct = ctx.quick() ? ctx.cthead_half() : ctx.cthead())
    r["cthead"] = cthead_errors(ctx, *ct);
  else
    r["cthead"] = {{"skipped", ctx.cthead_missing()}};
  r["big"] = json::array();
  for (const char* p : {"float32", "int16"}) r["big"].push_back(ctx.child(p, n, views, true));
  return r;
}

}  // namespace fwvr::bench
