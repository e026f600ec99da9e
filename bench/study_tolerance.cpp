// tolerance: the accuracy planner (--tol) against a brute-force sweep over (kernel, pad) on each
// volume: the sweep's cheapest setting that meets each ε (measured error, measured cost = median
// frame + preprocessing / views), the plan's setting, its measured error and cost, and their ratio.
// On the Gaussian-blob phantom (exact line integrals) the sweep is also the accuracy-speed chart: every kernel x pad
// x deapodisation on/off and the ray caster (trilinear/cubic, three steps); bench/summarize.py marks its Pareto front.
#include "fwvr/accuracy.hpp"
#include "harness.hpp"

namespace fwvr::bench {
namespace {

struct Run {
  json j;
  double error = 0, cost = 0;
};
// One setting's frame times and errors over the views (or the error that stopped it), as a sweep entry.
template <class Renderer>
Run measure(Renderer& r, json j, const ImageGeometry& g, const std::vector<View>& views, const std::vector<Image>& refs,
            double preprocess_ms, double amortise) {
  const ViewSweep s = sweep_of(r, views, g, &refs);
  Run run{std::move(j), s.worst(), stats_of(s.ms).median + preprocess_ms / amortise};
  run.j.update({{"error", run.error}, {"rel_l2_worst", run.error}, {"rel_l2_median", s.median_error()}});
  run.j.update({{"frame_ms", s.timing()}, {"ms_median", stats_of(s.ms).median}, {"preprocess_ms", preprocess_ms}});
  run.j["cost_ms"] = run.cost;
  return run;
}
Run measure(Context& c, const Volume& v, const SpectrumOptions& o, const std::vector<View>& views,
            const std::vector<Image>& refs, double amortise) {
  // The cost of a setting in steady state: the first renderer of a new padded size measures its FFTW plans
  // (seconds, once per size and machine, then read from the wisdom cache), which is no property of the setting.
  FvrRenderer(c.device, v, o);
  FvrRenderer f(c.device, v, o);
  char label[96];
  std::snprintf(label, sizeof label, "%s pad %.2g %s", spectrum_kernel_name(o.kernel).c_str(), o.pad,
                o.deapodize ? "deap" : "no-deap");
  json j = {{"method", "fvr"}, {"interp", spectrum_kernel_name(o.kernel)}, {"pad_axes", o.pad_axes}, {"pad", o.pad}};
  j.update({{"es_beta", f.spectrum().es_beta}, {"deapodize", o.deapodize}, {"label", label}});
  j.update({{"paper", o.kernel == SpectrumKernel::bspline3 && o.pad == 0.2 && !o.deapodize}});
  j["default"] = o.kernel == SpectrumOptions{}.kernel && o.pad == SpectrumOptions{}.pad && o.deapodize;
  return measure(f, j, default_image_geometry(v.dims, v.spacing), views, refs, f.preprocess_times().total_ms, amortise);
}
// The ray caster at its two samplings and three steps (world units) on the same views.
void raycast_sweep(Context& c, const Volume& v, const std::vector<View>& views, const std::vector<Image>& refs,
                   json& out) {
  for (bool cubic : {false, true})
    for (double step : c.quick() ? std::vector<double>{0.5} : std::vector<double>{1.0, 0.5, 0.25}) {
      char label[96];
      std::snprintf(label, sizeof label, "raycast %s step %.2f", cubic ? "cubic" : "trilinear", step);
      json j = {{"method", "raycast"}, {"interp", cubic ? "cubic" : "trilinear"}, {"step", step}, {"label", label}};
      j.update({{"paper", false}, {"default", false}});
      RayCaster rc(c.device, v, RaycastOptions{step, cubic});
      out.push_back(measure(rc, j, default_image_geometry(v.dims, v.spacing), views, refs, 0, 1).j);
    }
}

}  // namespace

json study_tolerance(Context& c) {
  const std::vector<View> views = spiral_views(c.views(12, 3));
  const double amortise = 100;  // views per preprocessing, as an interactive session
  const std::vector<double> eps_list{1e-2, 1e-3, 1e-4, 1e-5};
  std::vector<std::string> kernels{"bspline3", "es4", "es6", "es8"}, all{"nearest", "trilinear", "keys"};
  std::vector<double> pads{0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0};
  if (c.quick()) kernels = {"es4", "es8"}, all = {"bspline3"}, pads = {0.1, 0.3, 1.0};
  all.insert(all.end(), kernels.begin(), kernels.end());
  json r = {{"settings", {{"views", views.size()}, {"expected_views", amortise}, {"tolerances", eps_list}}}};
  r["volumes"] = json::array();
  struct Case {
    std::string name;
    Volume v;
    Phantom p;
    bool analytic;
  };
  std::vector<Case> cases;
  {
    Phantom p;
    Volume v = Context::phantom("phantom:gaussians:64", &p);
    cases.push_back({"gaussians-64", v, p, true});
  }
  Volume noise;
  noise.dims = {48, 44, 40};
  noise.voxels.resize(noise.count());
  for (std::size_t i = 0; i < noise.voxels.size(); ++i)
    noise.voxels[i] = float(double(i * 2654435761u % 65536) / 65536.0);
  cases.push_back({"white-noise-48x44x40", noise, {}, false});
  if (const Volume* ct = c.cthead_half()) cases.push_back({"cthead-128x128x56", *ct, {}, false});
  for (auto& k : cases) {
    const ImageGeometry g = default_image_geometry(k.v.dims, k.v.spacing);
    std::vector<Image> refs;  // analytic, or es8 at pad 1.5 (its predicted error is below 1e-6 here)
    FvrRenderer ref(c.device, k.v, spectrum_options("es8", 1.5));
    for (const View& w : views) refs.push_back(k.analytic ? k.p.project(w, g) : ref.render(w, g));
    json vol = {{"volume", k.name}, {"sweep", json::array()}, {"plans", json::array()}};
    std::vector<Run> sweep;  // the planner's candidates (deapodised), then the phantom's chart-only settings
    for (const auto& kernel : kernels)
      for (double pad : pads) sweep.push_back(measure(c, k.v, spectrum_options(kernel, pad), views, refs, amortise));
    for (const Run& s : sweep) vol["sweep"].push_back(s.j);
    for (const auto& kernel : all)
      for (double pad : pads)
        for (bool deap : {true, false})
          if (k.analytic && (!deap || std::find(kernels.begin(), kernels.end(), kernel) == kernels.end()))
            vol["sweep"].push_back(measure(c, k.v, spectrum_options(kernel, pad, deap), views, refs, amortise).j);
    if (k.analytic) raycast_sweep(c, k.v, views, refs, vol["sweep"]);
    for (double eps : eps_list) {
      SpectrumOptions o;
      o.tolerance = eps, o.plan_kernel = o.plan_pad = true, o.expected_views = amortise;
      const AccuracyPlan plan = plan_accuracy(k.v, o, g, c.device.info());
      json row = {{"tolerance", eps}, {"predicted_error", plan.predicted_error}, {"problem", plan.problem}};
      const Run* best = nullptr;
      for (const Run& s : sweep)
        if (s.error <= eps && (!best || s.cost < best->cost)) best = &s;
      if (best) row["sweep_optimum"] = best->j;
      if (plan.problem.empty()) {
        const Run p = measure(c, k.v, plan.options, views, refs, amortise);
        row["plan"] = p.j;
        if (best) row["cost_ratio"] = p.cost / best->cost;
      }
      vol["plans"].push_back(row);
    }
    r["volumes"].push_back(vol);
  }
  return r;
}

}  // namespace fwvr::bench
