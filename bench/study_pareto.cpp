// pareto: on the Gaussian-blob phantom (64^3, exact line integrals), every slice
// kernel x zero padding x deapodisation on/off and the ray caster (trilinear/cubic, three
// steps): median frame time over a spiral of views and the worst and median relative L2 error
// against the analytic projection. The Pareto front is marked by bench/summarize.py.
#include "harness.hpp"

namespace fwvr::bench {
namespace {

// One configuration: its frame times and errors, or the error that stopped it.
template <class Make>
json measure(json c, Make&& make) {
  try {
    ViewSweep s = make(c);
    c.update({{"frame_ms", s.timing()}, {"ms_median", stats_of(s.ms).median}, {"rel_l2", stats_json(s.rel_l2)}});
    c.update({{"rel_l2_worst", s.worst()}, {"rel_l2_median", s.median_error()}});
    std::cerr << "  " << c["label"].get<std::string>() << ": " << c["ms_median"] << " ms, worst " << c["rel_l2_worst"]
              << "\n";
  } catch (const std::exception& e) {
    c["error"] = e.what();
  }
  return c;
}

}  // namespace

json study_pareto(Context& ctx) {
  const PhantomCase ph;
  const auto views = spiral_views(ctx.views(24, 3));
  const std::vector<Image> exact = ph.exact(views);
  std::vector<std::string> kernels = {"nearest", "trilinear", "keys", "bspline3", "es4", "es6", "es8"};
  std::vector<double> pads = {0.0, 0.1, 0.2, 0.5, 1.0}, steps = {1.0, 0.5, 0.25};
  if (ctx.quick()) kernels = {"bspline3", "es4"}, pads = {0.2, 0.5}, steps = {0.5};
  const SpectrumOptions def{};
  json configs = json::array();
  for (const auto& k : kernels)
    for (double pad : pads)
      for (bool deap : {true, false}) {
        char label[96];
        std::snprintf(label, sizeof label, "%s pad %.1f %s", k.c_str(), pad, deap ? "deap" : "no-deap");
        json c = {{"method", "fvr"}, {"interp", k}, {"pad", pad}, {"deapodize", deap}, {"prefilter", true}};
        c.update({{"label", label}, {"paper", k == "bspline3" && pad == 0.2 && !deap}});
        c["default"] = parse_interp(k) == def.interp && pad == def.pad && deap == def.deapodize;
        configs.push_back(measure(c, [&](json& out) {
          FvrRenderer r(ctx.device, ph.volume, spectrum_options(k, pad, deap));
          out.update({{"fft", fft_backend_name(r.fft_backend())}, {"padded", r.spectrum().padded}});
          out.update({{"preprocess_ms", r.preprocess_times().total_ms}, {"fft_size", r.plan_info(ph.geom).fft_size}});
          return sweep_of(r, views, ph.geom, &exact);
        }));
      }
  for (bool cubic : {false, true})
    for (double step : steps) {
      char label[96];
      std::snprintf(label, sizeof label, "raycast %s step %.2f", cubic ? "cubic" : "trilinear", step);
      json c = {{"method", "raycast"}, {"interp", cubic ? "cubic" : "trilinear"}, {"step", step}, {"label", label}};
      c.update({{"paper", false}, {"default", false}});
      configs.push_back(measure(c, [&](json&) {
        RayCaster rc(ctx.device, ph.volume, RaycastOptions{step, cubic});
        return sweep_of(rc, views, ph.geom, &exact);
      }));
    }
  json settings = {{"phantom", "gaussians_phantom(64.0), seed 1"}, {"volume_dims", ph.volume.dims}};
  settings.update({{"views", views.size()}, {"image", ph.geom}});
  settings["frame_time"] = "wall time of one render call (FVR and ray caster alike)";
  return {{"settings", settings}, {"configs", configs}};
}

}  // namespace fwvr::bench
