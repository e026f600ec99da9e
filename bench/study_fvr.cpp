// fvr: per-stage timings of Fourier volume rendering on the CThead and its 2x
// reduction, for every interpolation kernel and both inverse-FFT backends, and the device
// slice kernel side by side with the library's C++ reference loop on the same spectrum.
#include "fwvr/experimental/slice_stage.hpp"
#include "harness.hpp"

namespace fwvr::bench {
namespace {

// The paper's zero padding, deapodised (the library default).
SpectrumOptions options_for(SpectrumKernel interp) { return spectrum_options(spectrum_kernel_name(interp)); }

// Frames through the public API: preprocessing once, one warm-up frame, then the views.
json measure_frames(Device& device, const Volume& volume, SpectrumKernel interp, FftBackend fft,
                    const std::vector<View>& views, NamedSamples& prep) {
  FvrRenderer renderer(device, volume, options_for(interp), fft);
  add(prep, stage_times(renderer.preprocess_times()));
  ImageGeometry geom = renderer.default_geometry();
  auto tw = Clock::now();
  renderer.render(kWarmupView, geom);
  double warmup_ms = ms_since(tw);
  NamedSamples frame;
  for (const View& v : views) {
    FrameTimes t;
    renderer.render(v, geom, &t);
    add(frame, stage_times(t));
  }
  const auto& sg = renderer.spectrum();
  json image = geom;
  image["fft_size"] = renderer.plan_info(geom).fft_size;
  const int w = spectrum_kernel_width(interp);
  json j = {
      {"interp", spectrum_kernel_name(interp)}, {"fft", fft_backend_name(renderer.fft_backend())}, {"image", image}};
  j.update({{"taps", w * w * w}, {"warmup_frame_ms", warmup_ms}, {"frame", stats_json(frame)}});
  j["spectrum"] = {{"box", sg.box}, {"padded", sg.padded}, {"stored", sg.stored}, {"halo", sg.halo}};
  j["spectrum"]["device_mib"] = double(sg.device_bytes()) / (1024.0 * 1024.0);
  return j;
}

// max|a-b| / max|b|: relative to the slice's peak (per-bin relative errors are meaningless
// at the spectrum's many near-zero bins).
double max_rel_diff(const std::vector<std::complex<float>>& a, const std::vector<std::complex<float>>& b) {
  double diff = 0, peak = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff = std::max(diff, double(std::abs(a[i] - b[i]))), peak = std::max(peak, double(std::abs(b[i])));
  return peak > 0 ? diff / peak : diff;
}

// The device kernel against the C++ loop, interleaved view by view so that load drift hits both alike. Per view and
// path: one untimed run (threads awake, caches hot, as frames run back to back in a render loop; on 2 shared cores a
// cold start costs a scheduler slice to whichever side wakes its threads last), then the best of `repeats` (another job
// preempting a thread is noise about the machine, not the code); the order alternates.
json compare_slice(Device& device, const Volume& volume, SpectrumKernel interp, const ImageGeometry& geom,
                   const std::vector<View>& views, int repeats, NamedSamples& prep) {
  experimental::SliceStage stage(device, volume, options_for(interp));
  add(prep, stage_times(stage.preprocess_times()));
  stage.run_device(kWarmupView, geom);
  stage.run_reference(kWarmupView, geom);
  std::vector<double> cl_ms, cl_wall_ms, host_ms, ratios;
  double worst = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto run_cl = [&] {
      stage.run_device(views[i], geom);
      cl_ms.push_back(1e300), cl_wall_ms.push_back(1e300);
      for (int r = 0; r < repeats; ++r) {
        auto t0 = Clock::now();
        cl_ms.back() = std::min(cl_ms.back(), stage.run_device(views[i], geom));
        cl_wall_ms.back() = std::min(cl_wall_ms.back(), ms_since(t0));
      }
    };
    auto run_cpp = [&] {
      stage.run_reference(views[i], geom);
      host_ms.push_back(1e300);
      for (int r = 0; r < repeats; ++r) host_ms.back() = std::min(host_ms.back(), stage.run_reference(views[i], geom));
    };
    in_turn(i, run_cl, run_cpp);
    ratios.push_back(cl_ms.back() / host_ms.back());
    worst = std::max(worst, max_rel_diff(stage.device_slice(), stage.reference_slice()));
  }
  Stats c = stats_of(cl_ms), h = stats_of(host_ms);
  const int M = stage.slice_size(geom);
  json j = {{"interp", spectrum_kernel_name(interp)}, {"taps", stage.taps()}, {"fft_size", M}, {"repeats", repeats}};
  j.update({{"points", std::size_t(M / 2 + 1) * std::size_t(M)}, {"max_rel_diff", worst}});
  j.update({{"opencl_kernel_ms", c}, {"opencl_wall_ms", stats_json(cl_wall_ms)}, {"cpp_ms", h}});
  j["ratio_opencl_over_cpp"] = h.median > 0 ? c.median / h.median : 0.0;
  j["ratio_of_min"] = h.min > 0 ? c.min / h.min : 0.0;  // best of all views: each path unpreempted
  j["ratio_per_view"] = stats_json(ratios);             // back-to-back pairs: slow load drifts cancel
  return j;
}

json bench_volume(Context& ctx, const std::string& name, const Volume& volume) {
  const auto views = spiral_views(ctx.views(30, 5));
  const std::vector<std::string> kernels =
      ctx.quick() ? std::vector<std::string>{"bspline3", "es4"}
                  : std::vector<std::string>{"bspline3", "nearest", "trilinear", "keys", "es4", "es6", "es8"};
  json configs = json::array(), compares = json::array();
  for (const auto& k : kernels) {
    const SpectrumKernel interp = parse_spectrum_kernel(k);
    std::cerr << "  " << name << " " << k << ": frames, slice OpenCL vs C++\n";
    NamedSamples prep;
    json cfg = measure_frames(ctx.device, volume, interp, FftBackend::fftw, views, prep);
    ImageGeometry geom{cfg["image"]["width"], cfg["image"]["height"], cfg["image"]["pixel"]};
    compares.push_back(compare_slice(ctx.device, volume, interp, geom, views, 3, prep));
    while (prep["total_ms"].size() < (ctx.quick() ? 2u : 3u))  // the median of preprocessing rests on 3 builds
      add(prep, stage_times(experimental::SliceStage(ctx.device, volume, options_for(interp)).preprocess_times()));
    cfg["preprocess"] = stats_json(prep);
    configs.push_back(cfg);
    // clFFT bakes plans for seconds when PoCL's cache is cold: full mode only.
    if (interp == SpectrumKernel::bspline3 && !ctx.quick()) {
      NamedSamples unused;  // the same spectrum: its preprocessing is the row above's
      configs.push_back(measure_frames(ctx.device, volume, interp, FftBackend::clfft, views, unused));
      configs.back()["preprocess"] = cfg["preprocess"];
    }
  }
  json v = volume;
  v.update({{"name", name}, {"views", views.size()}, {"configs", configs}, {"slice_compare", compares}});
  v["load_ms"] = {{"median", ctx.load_ms}};
  if (&volume == ctx.cthead_half()) v["downsample_ms"] = ctx.downsample_ms;
  return v;
}

// The per-frame benchmark (FFT backend chosen per device, as a user gets it) on every OpenCL
// device found; a device that cannot run it is listed with the error.
json all_devices(Context& ctx, const std::vector<std::pair<std::string, const Volume*>>& volumes) {
  json rows = json::array();
  const auto views = spiral_views(ctx.views(30, 5));
  for (const DeviceInfo& info : list_devices()) {
    json d = {{"index", info.index}, {"name", info.name}, {"platform", info.platform}, {"type", info.type}};
    d["frames"] = json::array();
    try {
      Device device = Device::open(std::to_string(info.index));
      for (const auto& [name, vol] : volumes)
        for (const char* k : {"bspline3", "es4"}) {
          NamedSamples prep;
          json f = measure_frames(device, *vol, parse_spectrum_kernel(k), FftBackend::automatic, views, prep);
          json row = {{"volume", name}, {"interp", k}, {"fft", f["fft"]}, {"frame", f["frame"]["total_ms"]}};
          row["preprocess_ms"] = stats_of(prep["total_ms"]).median;
          d["frames"].push_back(row);
        }
    } catch (const std::exception& e) {
      d["error"] = e.what();
    }
    rows.push_back(d);
  }
  return rows;
}

}  // namespace

json study_fvr(Context& ctx) {
  json r = {{"skipped", json::array()}, {"volumes", json::array()}};
  r["settings"] = {{"pad", 0.2}, {"deapodize", SpectrumOptions{}.deapodize}, {"warmup_frames", 1}};
  if (ctx.lacks_cthead(r)) return r;
  std::vector<std::pair<std::string, const Volume*>> volumes;
  if (!ctx.quick()) volumes.push_back({"cthead-256x256x113", ctx.cthead()});
  volumes.push_back({"cthead-128x128x56", ctx.cthead_half()});
  for (const auto& [name, vol] : volumes) r["volumes"].push_back(bench_volume(ctx, name, *vol));
  if (ctx.opt.all_devices) r["all_devices"] = all_devices(ctx, volumes);
  return r;
}

}  // namespace fwvr::bench
