// tolerance: the accuracy planner (--tol) against a brute-force sweep over (kernel, pad) on each
// volume: the sweep's cheapest setting that meets each ε (measured error, measured cost = median
// frame + preprocessing / views), the plan's setting, its measured error and cost, and their ratio.
#include "fwvr/accuracy.hpp"
#include "harness.hpp"

namespace fwvr::bench {
namespace {

struct Run {
  json j;
  double error = 0, cost = 0;
};
Run measure(Context& c, const Volume& v, const SpectrumOptions& o, const std::vector<View>& views,
            const std::vector<Image>& refs, double amortise) {
  // The cost of a setting in steady state: the first renderer of a new padded size measures its FFTW plans
  // (seconds, once per size and machine, then read from the wisdom cache), which is no property of the setting.
  FvrRenderer(c.device, v, o);
  FvrRenderer f(c.device, v, o);
  const ViewSweep s = sweep_of(f, views, default_image_geometry(v.dims, v.spacing), &refs);
  const double frame = stats_of(s.ms).median, pre = f.preprocess_times().total_ms;
  Run r{
      {{"interp", interp_name(o.interp)}, {"pad_axes", o.pad_axes}, {"pad", o.pad}, {"es_beta", f.spectrum().es_beta}},
      s.worst(),
      frame + pre / amortise};
  r.j.update({{"error", r.error}, {"frame_ms", frame}, {"preprocess_ms", pre}, {"cost_ms", r.cost}});
  return r;
}

}  // namespace

json study_tolerance(Context& c) {
  const std::vector<View> views = spiral_views(c.views(6, 3));
  const double amortise = 100;  // views per preprocessing, as an interactive session
  const std::vector<double> eps_list{1e-2, 1e-3, 1e-4, 1e-5};
  std::vector<std::string> kernels{"bspline3", "es4", "es6", "es8"};
  std::vector<double> pads{0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0};
  if (c.quick()) kernels = {"es4", "es8"}, pads = {0.1, 0.3, 1.0};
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
  for (std::size_t i = 0; i < noise.voxels.size(); ++i) noise.voxels[i] = float((i * 2654435761u % 65536) / 65536.0);
  cases.push_back({"white-noise-48x44x40", noise, {}, false});
  if (const Volume* ct = c.cthead_half()) cases.push_back({"cthead-128x128x56", *ct, {}, false});
  for (auto& k : cases) {
    const ImageGeometry g = default_image_geometry(k.v.dims, k.v.spacing);
    std::vector<Image> refs;  // analytic, or es8 at pad 1.5 (its predicted error is below 1e-6 here)
    FvrRenderer ref(c.device, k.v, spectrum_options("es8", 1.5));
    for (const View& w : views) refs.push_back(k.analytic ? k.p.project(w, g) : ref.render(w, g));
    json vol = {{"volume", k.name}, {"sweep", json::array()}, {"plans", json::array()}};
    std::vector<Run> sweep;
    for (const auto& kernel : kernels)
      for (double pad : pads) sweep.push_back(measure(c, k.v, spectrum_options(kernel, pad), views, refs, amortise));
    for (const Run& s : sweep) vol["sweep"].push_back(s.j);
    for (double eps : eps_list) {
      SpectrumOptions o;
      o.tolerance = eps, o.plan_interp = o.plan_pad = true, o.expected_views = amortise;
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
