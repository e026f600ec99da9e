// fwvr-stability (issue 5): where the methods fail, each failure with the number that
// shows it, measured with DESIGN.md's metrics:
//   ghosts   no zero padding: replicas of the volume alias into the image. Number: the
//            fraction of image energy (Σ value²) outside the volume's shadow (rays that miss
//            the volume's bounding box), pad 0 / 0.2 / 1.0, on the Gaussian phantom and the CThead;
//   dishing  no deapodisation: the kernel's transform multiplies the image. Number: the
//            profile of a uniform slab's projection across its shadow over the exact one;
//   depth    M too deep: the library's refusal, and the error of the deepest allowed level vs M;
//   grid     coarse angle grids: bilinear view interpolation error vs Δ (worst-view within-5, RMS);
//   pole     views with θ < Δθ: pole refinement 1 (the paper's regular grid) vs 2.
// Results: bench/results/stability.json, charts bench/results/stability_*.png
// (bench/plot_stability.py) and the `stability` section of bench/results/REPORT.md.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/render.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;
constexpr double kDeg = 180.0 / 3.14159265358979323846;

std::string fmt(double v, int prec = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}
std::string pct(double v, int prec = 3) { return fmt(100.0 * v, prec) + " %"; }

json view_json(const View& v) { return {v.theta * kDeg, v.phi * kDeg}; }

struct Options {
  bool quick = false;
  std::string device, json_out, report, chart_dir, suffix, command, python = "/usr/bin/python3";
};

// ---------------------------------------------------------------- ghosts (no padding)

// Pixels whose ray meets the volume's bounding box grown by `margin` voxels per side: the
// exact projection is zero everywhere else. The margin keeps the blur of a voxel-sampled
// edge (one voxel wide) from counting as a ghost.
std::vector<char> shadow_mask(const Volume& vol, const View& view, const ImageGeometry& g, double margin = 1.0) {
  const Vec3 d = view.direction(), u = view.u(), v = view.v();
  std::array<double, 3> h{};
  for (int a = 0; a < 3; ++a) h[a] = (double(vol.dims[a]) / 2.0 + margin) * vol.spacing[a];
  std::vector<char> mask(std::size_t(g.width) * std::size_t(g.height), 0);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      double co = g.column_offset(c), ro = g.row_offset(r);
      double tmin = -1e300, tmax = 1e300;
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        double s = co * u[a] + ro * v[a];
        if (std::fabs(d[a]) < 1e-12) {
          hit = std::fabs(s) <= h[a];
        } else {
          double t1 = (-h[a] - s) / d[a], t2 = (h[a] - s) / d[a];
          tmin = std::max(tmin, std::min(t1, t2));
          tmax = std::min(tmax, std::max(t1, t2));
          hit = tmin <= tmax;
        }
      }
      mask[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] = hit ? 1 : 0;
    }
  return mask;
}

// The largest |value| outside the shadow over the image's largest |value|: how bright the
// brightest ghost is, in the units of a display window (×255 = grey values).
double peak_outside(const Image& img, const std::vector<char>& mask) {
  double out = 0, all = 0;
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    double a = std::fabs(double(img.pixels[i]));
    all = std::max(all, a);
    if (!mask[i]) out = std::max(out, a);
  }
  return all > 0 ? out / all : 0.0;
}

double energy_outside(const Image& img, const std::vector<char>& mask) {
  double out = 0, all = 0;
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    double e = double(img.pixels[i]) * double(img.pixels[i]);
    all += e;
    if (!mask[i]) out += e;
  }
  return all > 0 ? out / all : 0.0;
}

struct Config {
  Interp interp;
  bool deapodize;
  std::string label;
};

// One volume: for each config × pad, the ghost fraction per view (and rel L2 against the
// reference images: analytic for the phantom, a fine FVR for the CThead).
json ghosts_on(Device& device, const Volume& vol, const std::vector<View>& views, const std::vector<Image>& refs,
               const std::string& ref_name, const std::vector<Config>& configs, const std::vector<double>& pads) {
  ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  std::vector<std::vector<char>> masks;
  for (const View& v : views) masks.push_back(shadow_mask(vol, v, g));
  json out = {{"image", {g.width, g.height}}, {"reference", ref_name}, {"runs", json::array()}};
  json ref_frac = json::array(), ref_peak = json::array();
  for (std::size_t i = 0; i < views.size(); ++i) {
    ref_frac.push_back(energy_outside(refs[i], masks[i]));
    ref_peak.push_back(peak_outside(refs[i], masks[i]));
  }
  out["reference_ghost_fraction"] = ref_frac;
  out["reference_ghost_peak"] = ref_peak;
  for (const Config& c : configs)
    for (double pad : pads) {
      SpectrumOptions so;
      so.interp = c.interp;
      so.deapodize = c.deapodize;
      so.pad = pad;
      json run = {{"config", c.label}, {"interp", interp_name(c.interp)}, {"deapodize", c.deapodize}, {"pad", pad}};
      try {
        FvrRenderer r(device, vol, so);
        run["padded"] = r.spectrum().padded;
        std::vector<double> frac, err, peak;
        for (std::size_t i = 0; i < views.size(); ++i) {
          Image img = r.render(views[i], g);
          frac.push_back(energy_outside(img, masks[i]));
          peak.push_back(peak_outside(img, masks[i]));
          err.push_back(rel_l2(img, refs[i]));
        }
        run["ghost_peak"] = peak;
        run["ghost_peak_max"] = *std::max_element(peak.begin(), peak.end());
        run["ghost_fraction"] = frac;
        run["ghost_fraction_max"] = *std::max_element(frac.begin(), frac.end());
        run["ghost_fraction_median"] = stats_of(frac).median;
        run["rel_l2"] = err;
        run["rel_l2_max"] = *std::max_element(err.begin(), err.end());
        std::cerr << "    " << c.label << " pad " << pad << ": ghost energy max " << pct(run["ghost_fraction_max"].get<double>())
                  << ", brightest ghost " << pct(run["ghost_peak_max"].get<double>()) << " of the peak, rel L2 max "
                  << fmt(run["rel_l2_max"].get<double>()) << "\n";
      } catch (const Error& e) {
        run["error"] = e.what();
      }
      out["runs"].push_back(run);
    }
  return out;
}

json study_ghosts(Device& device, const Options& o) {
  std::vector<View> views = {View::degrees(90, 0), View::degrees(90, 30), View::degrees(45, 30), View::degrees(60, 120),
                             View::degrees(20, 200), View::degrees(0, 0)};
  if (o.quick) views = {View::degrees(90, 30), View::degrees(45, 30)};
  std::vector<Config> configs = {{Interp::es4, true, "es4 deapodised (default)"}, {Interp::bspline3, false, "bspline3 no deapodisation (paper)"}};
  std::vector<double> pads = o.quick ? std::vector<double>{0.0, 0.2} : std::vector<double>{0.0, 0.2, 1.0};
  json j = {{"views", json::array()}, {"pads", pads}, {"margin_voxels", 1.0}};
  for (const View& v : views) j["views"].push_back(view_json(v));

  std::cerr << "fwvr-stability: ghosts (no padding), Gaussian phantom 64^3\n";
  Phantom ph;
  Volume vol;
  parse_phantom_spec("phantom:gaussians:64", ph, vol);
  ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  std::vector<Image> exact;
  for (const View& v : views) exact.push_back(ph.project(v, g));
  j["phantom"] = ghosts_on(device, vol, views, exact, "analytic projection", configs, pads);
  j["phantom"]["volume"] = "phantom:gaussians:64";

  const std::string path = std::string(FWVR_DATA_DIR) + "/ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
  if (o.quick) {
    j["cthead"] = {{"skipped", "quick mode: the CThead part runs in the full mode only"}};
  } else if (!std::filesystem::exists(path)) {
    j["cthead"] = {{"skipped", "CThead not found at " + path + " (see shared/data/README.md)"}};
    std::cerr << "fwvr-stability: " << j["cthead"]["skipped"].get<std::string>() << "\n";
  } else {
    std::cerr << "fwvr-stability: ghosts, CThead 256x256x113\n";
    Volume ct = load_volume_file(path);
    // No analytic image exists; the reference is FVR with es8 and 100 % padding (kernel
    // error ≈ 1e-8 in the 1-D model, ghosts pushed a full volume away).
    SpectrumOptions fine;
    fine.interp = Interp::es8;
    fine.pad = 1.0;
    std::vector<Image> refs;
    {
      FvrRenderer ref(device, ct, fine);
      for (const View& v : views) refs.push_back(ref.render(v, ref.default_geometry()));
    }
    j["cthead"] = ghosts_on(device, ct, views, refs, "FVR es8, pad 1.0, deapodised", configs, pads);
    j["cthead"]["volume"] = path;
  }
  return j;
}

// ---------------------------------------------------------------- dishing (no deapodisation)

// A uniform ball of radius R = 0.4 N whose edge is a linear ramp 2 voxels wide (a hard,
// point-sampled edge would add staircase noise and Gibbs ringing unrelated to dishing).
constexpr double kRamp = 2.0;
double ball_value(double dist, double radius) { return std::clamp((radius - dist) / kRamp + 0.5, 0.0, 1.0); }

Volume ball_volume(std::size_t n, double radius) {
  Volume v;
  v.dims = {n, n, n};
  v.voxels.assign(v.count(), 0.0f);
  v.source = "uniform ball, radius 0.4 N, 2-voxel linear edge";
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i) {
        double x = v.world(0, double(i)), y = v.world(1, double(j)), z = v.world(2, double(k));
        v.at(i, j, k) = float(ball_value(std::sqrt(x * x + y * y + z * z), radius));
      }
  return v;
}

// Exact line integral of the ball at distance r from its centre (any view: it is round):
// composite Simpson over the chord, 4000 intervals, error ≪ 1e-6 of the value.
double ball_projection(double r, double radius) {
  const double reach = radius + kRamp;
  if (r >= reach) return 0.0;
  const double half = std::sqrt(reach * reach - r * r);
  const int steps = 4000;
  const double h = 2 * half / steps;
  double sum = 0;
  for (int i = 0; i <= steps; ++i) {
    double t = -half + i * h;
    double w = (i == 0 || i == steps) ? 1 : (i % 2 ? 4 : 2);
    sum += w * ball_value(std::sqrt(r * r + t * t), radius);
  }
  return sum * h / 3.0;
}

json study_dishing(Device& device, const Options& o) {
  const std::size_t n = 64;
  const double radius = 0.4 * double(n);
  std::cerr << "fwvr-stability: dishing (no deapodisation), uniform ball " << n << "^3\n";
  Volume vol = ball_volume(n, radius);
  ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);  // odd W: the middle row passes through the centre
  const int row = g.height / 2;
  std::vector<double> pos, exact;
  for (int c = 0; c < g.width; ++c) {
    pos.push_back(g.column_offset(c));
    exact.push_back(ball_projection(std::hypot(g.column_offset(c), g.row_offset(row)), radius));
  }
  // Oblique: every axis of the spectrum is interpolated (the chart). Axis-aligned: the slice
  // lies on a grid plane of the spectrum, where an interpolating kernel (trilinear, Keys,
  // prefiltered B-spline) returns the samples unchanged along that axis, so dividing the
  // volume by its transform there over-corrects — the table's second number.
  const View oblique = View::degrees(55, 30), aligned = View::degrees(0, 0);
  std::vector<Interp> kernels = {Interp::trilinear, Interp::keys, Interp::bspline3, Interp::es4};
  if (o.quick) kernels = {Interp::trilinear, Interp::bspline3};
  json j = {{"volume", vol.source}, {"n", n}, {"radius", radius}, {"view", view_json(oblique)}, {"aligned_view", view_json(aligned)},
            {"pad", 0.2}, {"row", row}, {"position", pos}, {"exact", exact}, {"runs", json::array()},
            {"edge_window", "|s| in [0.6 R, 0.75 R]"}, {"centre_window", "|s| <= 2"}};
  struct Profile {
    std::vector<double> ratio;
    double centre = 0, edge = 0, worst = 0;
  };
  auto profile_of = [&](const Image& img) {
    Profile p;
    int nc = 0, ne = 0;
    for (int c = 0; c < g.width; ++c) {
      double s = std::fabs(pos[std::size_t(c)]), e = exact[std::size_t(c)], a = img.at(row, c);
      p.ratio.push_back(s <= radius ? a / e : std::nan(""));
      if (s <= 0.75 * radius) p.worst = std::max(p.worst, std::fabs(a / e - 1.0));
      if (s <= 2.0) p.centre += a / e, ++nc;
      if (s >= 0.6 * radius && s <= 0.75 * radius) p.edge += a / e, ++ne;
    }
    p.centre /= nc;
    p.edge /= ne;
    return p;
  };
  for (Interp k : kernels)
    for (bool deap : {true, false}) {
      SpectrumOptions so;
      so.interp = k;
      so.deapodize = deap;
      so.pad = 0.2;
      FvrRenderer r(device, vol, so);
      Profile p = profile_of(r.render(oblique, g)), q = profile_of(r.render(aligned, g));
      std::vector<json> ratio;
      for (double x : p.ratio) ratio.push_back(std::isnan(x) ? json(nullptr) : json(x));
      json run = {{"interp", interp_name(k)}, {"deapodize", deap}, {"ratio", ratio}, {"centre_ratio", p.centre},
                  {"edge_ratio", p.edge}, {"dishing", 1.0 - p.edge / p.centre}, {"max_deviation", p.worst},
                  {"aligned", {{"centre_ratio", q.centre}, {"edge_ratio", q.edge}, {"dishing", 1.0 - q.edge / q.centre},
                               {"max_deviation", q.worst}}}};
      std::cerr << "    " << interp_name(k) << (deap ? " deapodised" : " raw") << ": centre " << fmt(p.centre, 4) << ", edge "
                << fmt(p.edge, 4) << ", dishing " << pct(run["dishing"].get<double>()) << "; axis-aligned centre "
                << fmt(q.centre, 4) << ", max deviation " << pct(q.worst) << "\n";
      j["runs"].push_back(run);
    }
  return j;
}

// ---------------------------------------------------------------- depth (M too deep)

json study_depth(Device& device, const Options& o) {
  std::cerr << "fwvr-stability: M too deep, Gaussian phantom 64^3, bspline4\n";
  Phantom ph;
  Volume vol;
  parse_phantom_spec("phantom:gaussians:64", ph, vol);
  ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  std::vector<View> views = {View::degrees(90, 30), View::degrees(45, 30), View::degrees(20, 200)};
  if (o.quick) views.resize(1);
  std::vector<Image> exact;
  for (const View& v : views) exact.push_back(ph.project(v, g));
  json j = {{"volume", "phantom:gaussians:64"}, {"wavelet", "bspline4"}, {"image", {g.width, g.height}},
            {"default_levels", default_levels(vol)}, {"views", json::array()}, {"runs", json::array()}};
  for (const View& v : views) j["views"].push_back(view_json(v));
  const int mmax = o.quick ? 6 : 9;
  for (int m = 1; m <= mmax; ++m) {
    json run = {{"levels", m}};
    try {
      FwvrRenderer fw(device, vol, {}, WaveletOptions{"bspline4", m});
      run["slice_size"] = fw.slice_size(g);
      run["coef_bins"] = fw.slice_size(g) >> m;
      double worst = 0, worst0 = 0, w5 = 1, rms = 0;
      for (std::size_t i = 0; i < views.size(); ++i) {
        fw.start(views[i], g);
        Image coarse = fw.image(m, false);  // from C^M alone, full size
        Image level0 = fw.image(0, false);
        worst = std::max(worst, rel_l2(coarse, exact[i]));
        worst0 = std::max(worst0, rel_l2(level0, exact[i]));
        GreyStats gs = grey_stats(coarse, exact[i]);
        w5 = std::min(w5, gs.within5);
        rms = std::max(rms, gs.grey_rms);
      }
      run["allowed"] = true;
      run["rel_l2_level_M_max"] = worst;
      run["rel_l2_level_0_max"] = worst0;
      run["within5_level_M_worst"] = w5;
      run["grey_rms_level_M_max"] = rms;
      std::cerr << "    M=" << m << ": level-M rel L2 " << fmt(worst) << ", within-5 " << pct(w5) << "\n";
    } catch (const Error& e) {
      run["allowed"] = false;
      run["refusal"] = e.what();
      run["refusal_kind"] = int(e.kind());
      std::cerr << "    M=" << m << ": refused: " << e.what() << "\n";
    }
    j["runs"].push_back(run);
  }
  return j;
}

// ---------------------------------------------------------------- grid and pole (view interpolation)

struct Errors {
  double within5 = 1, grey_rms = 0, grey_linf = 0, rel_l2 = 0;
};
Errors compare(const Image& a, const Image& ref) {
  GreyStats gs = grey_stats(a, ref);
  return {gs.within5, gs.grey_rms, gs.grey_linf, rel_l2(a, ref)};
}

json errors_over(ViewStack& stack, const std::vector<View>& views, const std::vector<Image>& refs) {
  json per = json::array();
  double w5 = 1, rms = 0, rel = 0;
  std::size_t worst = 0;
  std::vector<double> rms_all;
  for (std::size_t i = 0; i < views.size(); ++i) {
    Errors e = compare(stack.render(views[i], false), refs[i]);
    per.push_back({{"view", view_json(views[i])}, {"within5", e.within5}, {"grey_rms", e.grey_rms}, {"grey_linf", e.grey_linf},
                   {"rel_l2", e.rel_l2}});
    if (e.within5 < w5) w5 = e.within5, worst = i;
    rms = std::max(rms, e.grey_rms);
    rel = std::max(rel, e.rel_l2);
    rms_all.push_back(e.grey_rms);
  }
  return {{"within5_worst", w5}, {"worst_view", view_json(views[worst])}, {"grey_rms_max", rms},
          {"grey_rms_median", stats_of(rms_all).median}, {"rel_l2_max", rel}, {"per_view", per}};
}

json study_interp(Device& device, const Options& o) {
  const std::string path = std::string(FWVR_DATA_DIR) + "/ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
  Volume vol;
  std::string name;
  if (!o.quick && std::filesystem::exists(path)) {
    vol = downsample2(load_volume_file(path));
    name = "CThead 2x2x2 block mean (128x128x56, spacing 2:2:4)";
  } else {
    Phantom ph;
    const int n = o.quick ? 64 : 128;
    parse_phantom_spec("phantom:shepp-logan:" + std::to_string(n), ph, vol);
    name = "phantom:shepp-logan:" + std::to_string(n) + (o.quick ? " (quick mode)" : " (CThead not found)");
  }
  std::cerr << "fwvr-stability: view interpolation on " << name << "\n";
  FwvrRenderer fw(device, vol, {}, WaveletOptions{"bspline4", 0});
  const int M = fw.levels();
  ImageGeometry g = fw.default_geometry();
  // Test views: the spiral (all directions), the pole cap θ < 10° (mid-cell in φ) and the
  // equator band as the pole's control; references are direct FWVR level-M images (full
  // size), the image interpolation tries to reproduce.
  std::vector<View> spiral = spiral_views(o.quick ? 8 : 24);
  std::vector<View> pole, equator;
  const std::vector<double> pole_thetas = o.quick ? std::vector<double>{3, 7} : std::vector<double>{1, 3, 5, 7, 9};
  const std::vector<double> phis = o.quick ? std::vector<double>{15, 195} : std::vector<double>{15, 75, 135, 195, 255, 315};
  for (double t : pole_thetas)
    for (double p : phis) pole.push_back(View::degrees(t, p));
  for (double t : {45.0, 85.0})
    for (double p : phis) equator.push_back(View::degrees(t, p));
  auto refs_of = [&](const std::vector<View>& vs) {
    std::vector<Image> out;
    for (const View& v : vs) {
      fw.start(v, g);
      out.push_back(fw.image(M, false));
    }
    return out;
  };
  auto spiral_ref = refs_of(spiral), pole_ref = refs_of(pole), equator_ref = refs_of(equator);

  json grid = {{"volume", name}, {"levels", M}, {"image", {g.width, g.height}}, {"scheme", "bilinear"},
               {"pole_refine", StackOptions{}.pole_refine}, {"views", "Fibonacci spiral, " + std::to_string(spiral.size()) + " views"},
               {"reference", "direct FWVR, level M, full size"}, {"runs", json::array()}};
  json pole_j = {{"volume", name}, {"levels", M}, {"dtheta_deg", 10.0}, {"scheme", "bilinear"}, {"pole_thetas_deg", pole_thetas},
                 {"phis_deg", phis}, {"equator_thetas_deg", {45.0, 85.0}}, {"runs", json::array()}};
  // Increments must divide 90° (ViewStack refuses others): 22.5° stands in for 20°.
  std::vector<double> deltas = o.quick ? std::vector<double>{10, 30} : std::vector<double>{5, 10, 15, 22.5, 30};
  for (double delta : deltas) {
    StackOptions so;
    so.dtheta_deg = so.dphi_deg = delta;
    auto t0 = Clock::now();
    std::optional<ViewStack> built;
    try {
      built.emplace(ViewStack::build(fw, vol, g, so));
    } catch (const Error& e) {
      grid["runs"].push_back({{"delta_deg", delta}, {"error", e.what()}});
      std::cerr << "    grid " << delta << " deg: " << e.what() << "\n";
      continue;
    }
    ViewStack& stack = *built;
    json run = errors_over(stack, spiral, spiral_ref);
    run["delta_deg"] = delta;
    run["nodes"] = stack.info().nodes;
    run["build_s"] = ms_since(t0) / 1000.0;
    std::cerr << "    grid " << delta << " deg: " << stack.info().nodes << " nodes built in " << fmt(run["build_s"].get<double>())
              << " s, worst within-5 " << pct(run["within5_worst"].get<double>())
              << ", max grey RMS " << fmt(run["grey_rms_max"].get<double>()) << "\n";
    grid["runs"].push_back(run);
    if (delta == 10.0) {  // the default refinement (2) at 10°: the pole study's second arm
      json p = {{"pole_refine", so.pole_refine}, {"nodes", stack.info().nodes}, {"pole", errors_over(stack, pole, pole_ref)},
                {"equator", errors_over(stack, equator, equator_ref)}};
      pole_j["runs"].push_back(p);
    }
  }
  {
    StackOptions so;
    so.dtheta_deg = so.dphi_deg = 10.0;
    so.pole_refine = 1;
    ViewStack stack = ViewStack::build(fw, vol, g, so);
    json p = {{"pole_refine", 1}, {"nodes", stack.info().nodes}, {"pole", errors_over(stack, pole, pole_ref)},
              {"equator", errors_over(stack, equator, equator_ref)}};
    pole_j["runs"].insert(pole_j["runs"].begin(), p);
  }
  for (const auto& p : pole_j["runs"])
    std::cerr << "    pole refine " << p["pole_refine"] << ": pole worst within-5 " << pct(p["pole"]["within5_worst"].get<double>())
              << ", equator " << pct(p["equator"]["within5_worst"].get<double>()) << "\n";
  return {{"grid", grid}, {"pole", pole_j}};
}

// ---------------------------------------------------------------- output

void run_charts(const Options& o, json& chart) {
  chart = {{"dir", o.chart_dir}, {"suffix", o.suffix}, {"written", false}};
  if (o.chart_dir == "none") {
    chart["message"] = "charts skipped (--chart-dir none)";
    return;
  }
  run_plot_script("fwvr-stability", o.python, "plot_stability.py", {o.json_out, o.chart_dir, o.suffix}, chart);
}

const json* find_ghost(const json& runs, const std::string& interp, double pad) {
  for (const auto& r : runs)
    if (r["interp"] == interp && std::fabs(r["pad"].get<double>() - pad) < 1e-9 && !r.contains("error")) return &r;
  return nullptr;
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &m = r["machine"], &d = r["device"];
  const bool charts = r["chart"]["written"].get<bool>();
  const std::string sfx = r["chart"].value("suffix", "");
  auto img = [&](const std::string& part, const std::string& alt) {
    if (charts) md << "![" << alt << "](stability_" << part << sfx << ".png)\n\n";
  };
  md << "## Stability: where the methods fail (issue 5)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << r["build"]["type"].get<std::string>() << ", " << r["mode"].get<std::string>()
     << " mode, " << fmt(r["wall_s"].get<double>()) << " s); raw numbers in `bench/results/"
     << std::filesystem::path(r["json_out"].get<std::string>()).filename().string() << "`, charts by `bench/plot_stability.py`"
     << (charts ? "" : " (not drawn: " + r["chart"]["message"].get<std::string>() + ")") << ". Machine: " << m["cpu_model"].get<std::string>()
     << ", " << m["logical_cores"] << " logical cores; OpenCL device: " << d["name"].get<std::string>() << " (" << d["platform"].get<std::string>()
     << "). Errors are deterministic; no timings are reported here.\n\n";

  // Ghosts.
  const auto& gh = r["ghosts"];
  md << "### No zero padding: aliasing ghosts\n\n";
  img("ghosts", "energy outside the volume's shadow vs padding");
  md << "| volume | configuration | pad | padded size | ghost energy, worst view | median view | brightest ghost / image peak | "
        "worst rel L2 (vs reference) |\n|---|---|---|---|---|---|---|---|\n";
  for (const char* part : {"phantom", "cthead"}) {
    if (!gh.contains(part) || gh[part].contains("skipped")) continue;
    for (const auto& run : gh[part]["runs"]) {
      md << "| " << (std::string(part) == "phantom" ? "Gaussians 64^3" : "CThead") << " | " << run["config"].get<std::string>() << " | "
         << run["pad"].get<double>() << " | ";
      if (run.contains("error")) {
        md << "failed: " << run["error"].get<std::string>() << " | | | | |\n";
        continue;
      }
      md << run["padded"][0] << "x" << run["padded"][1] << "x" << run["padded"][2] << " | " << pct(run["ghost_fraction_max"].get<double>())
         << " | " << pct(run["ghost_fraction_median"].get<double>()) << " | " << pct(run["ghost_peak_max"].get<double>()) << " | "
         << fmt(run["rel_l2_max"].get<double>()) << " |\n";
    }
  }
  if (gh["cthead"].contains("skipped")) md << "\nCThead part skipped: " << gh["cthead"]["skipped"].get<std::string>() << ".\n";
  {
    const auto& pr = gh["phantom"]["runs"];
    const json *p0 = find_ghost(pr, "es4", 0.0), *p2 = find_ghost(pr, "es4", 0.2);
    const json *b0 = find_ghost(pr, "bspline3", 0.0), *b2 = find_ghost(pr, "bspline3", 0.2);
    md << "\nReading: the exact projection has no energy outside the shadow of the volume's box (grown by one voxel), so every bit "
          "there is a ghost, a replica of the volume aliased in by the kernel's sidelobes. ";
    auto grey = [](const json& run) { return fmt(255.0 * run["ghost_peak_max"].get<double>(), 2) + " grey values"; };
    if (p0 && p2)
      md << "On the phantom, whose blobs sit well inside the volume, the default es4 kernel puts "
         << pct((*p0)["ghost_fraction_max"].get<double>()) << " of the energy outside the shadow without padding (brightest ghost "
         << grey(*p0) << " in a 0..255 window) and " << pct((*p2)["ghost_fraction_max"].get<double>()) << " with the paper's 20 % ("
         << grey(*p2) << "); ";
    if (b0 && b2)
      md << "the paper's B-spline without correction " << pct((*b0)["ghost_fraction_max"].get<double>()) << " (" << grey(*b0) << ") and "
         << pct((*b2)["ghost_fraction_max"].get<double>()) << " (" << grey(*b2) << "). ";
    if (gh["cthead"].contains("runs")) {
      const auto& cr = gh["cthead"]["runs"];
      const json *c0 = find_ghost(cr, "es4", 0.0), *c2 = find_ghost(cr, "es4", 0.2);
      const json *cb0 = find_ghost(cr, "bspline3", 0.0), *cb2 = find_ghost(cr, "bspline3", 0.2);
      if (c0 && c2)
        md << "The CThead fills its volume to the edges, so its replicas touch: es4 gives "
           << pct((*c0)["ghost_fraction_max"].get<double>()) << " unpadded (" << grey(*c0) << ") and "
           << pct((*c2)["ghost_fraction_max"].get<double>()) << " at 20 % (" << grey(*c2) << "), worst rel L2 against "
           << gh["cthead"]["reference"].get<std::string>() << " " << fmt((*c0)["rel_l2_max"].get<double>()) << " and "
           << fmt((*c2)["rel_l2_max"].get<double>());
      if (cb0 && cb2)
        md << "; the paper's B-spline " << pct((*cb0)["ghost_fraction_max"].get<double>()) << " (" << grey(*cb0) << ") and "
           << pct((*cb2)["ghost_fraction_max"].get<double>()) << " (" << grey(*cb2) << ")";
      if (c0 && c2) md << ". ";
    }
    if (gh["cthead"].contains("reference_ghost_fraction")) {
      std::vector<double> f = gh["cthead"]["reference_ghost_fraction"], pk = gh["cthead"]["reference_ghost_peak"];
      md << "The CThead reference itself has " << pct(*std::max_element(f.begin(), f.end())) << " of its energy (brightest "
         << fmt(255.0 * *std::max_element(pk.begin(), pk.end()), 2) << " grey values) outside the shadow: the ringing of a "
            "band-limited image of a volume cut off at its faces, a floor that padding cannot remove; above that floor, "
            "the energy outside the shadow is aliasing. ";
    }
    md << "Padding is what keeps the replicas out; its cost is the spectrum's size ((1 + pad)^3), not the frame time.\n\n";
  }

  // Dishing.
  const auto& di = r["dishing"];
  md << "### No deapodisation: dishing\n\n";
  img("dishing", "ball projection profile over exact, per kernel, deapodised vs not");
  md << "| kernel | deapodised | centre / exact (s within 2 voxels of 0) | edge / exact (abs(s) in [0.6 R, 0.75 R]) | dishing 1 - edge/centre | "
        "max deviation, abs(s) <= 0.75 R | axis-aligned view: centre / exact | axis-aligned: max deviation |\n"
        "|---|---|---|---|---|---|---|---|\n";
  double worst_raw = 0, worst_deap = 0, worst_aligned = 0;
  std::string worst_raw_k, worst_aligned_k;
  for (const auto& run : di["runs"]) {
    const bool deap = run["deapodize"].get<bool>();
    md << "| " << run["interp"].get<std::string>() << " | " << (deap ? "yes" : "no") << " | " << fmt(run["centre_ratio"].get<double>(), 5)
       << " | " << fmt(run["edge_ratio"].get<double>(), 5) << " | " << pct(run["dishing"].get<double>()) << " | "
       << pct(run["max_deviation"].get<double>()) << " | " << fmt(run["aligned"]["centre_ratio"].get<double>(), 5) << " | "
       << pct(run["aligned"]["max_deviation"].get<double>()) << " |\n";
    if (deap) {
      worst_deap = std::max(worst_deap, run["max_deviation"].get<double>());
      if (run["aligned"]["max_deviation"].get<double>() > worst_aligned)
        worst_aligned = run["aligned"]["max_deviation"], worst_aligned_k = run["interp"];
    } else if (run["max_deviation"].get<double>() > worst_raw) {
      worst_raw = run["max_deviation"], worst_raw_k = run["interp"];
    }
  }
  md << "\nReading: the projection of a uniform ball (" << di["n"] << "^3, radius " << fmt(di["radius"].get<double>())
     << " voxels, 2-voxel edge ramp, pad " << di["pad"].get<double>() << ") is compared with its exact projection along the middle "
        "row of an oblique view (theta, phi) = (" << fmt(di["view"][0].get<double>()) << ", " << fmt(di["view"][1].get<double>())
     << ") deg. Interpolating the spectrum multiplies the volume by the kernel's transform, so without deapodisation the profile "
        "sags away from the centre: up to " << pct(worst_raw) << " (" << worst_raw_k << ") inside 0.75 R";
  for (const auto& run : di["runs"])
    if (run["interp"] == "bspline3" && !run["deapodize"].get<bool>())
      md << "; the paper's prefiltered cubic B-spline, whose transform is flat near the centre, loses "
         << pct(run["dishing"].get<double>()) << " from the centre to the edge window";
  md << ". Dividing the volume by "
        "the kernel's per-axis transform before the FFT brings every kernel within " << pct(worst_deap) << ". ";
  if (worst_aligned > 3 * worst_deap)
    md << "Caveat, measured in the last two columns: at an axis-aligned view (theta = 0) the slice lies on a grid plane of the "
          "spectrum, where an interpolating kernel does not interpolate along that axis, so the division over-corrects: the "
          "deapodised " << worst_aligned_k << " image is off by up to " << pct(worst_aligned) << " there";
  for (const auto& run : di["runs"])
    if (run["interp"] == "es4" && run["deapodize"].get<bool>())
      md << ", while es4, which does not interpolate (its weights at grid points are not 0/1), stays within "
         << pct(run["aligned"]["max_deviation"].get<double>()) << " at that view";
  if (worst_aligned > 3 * worst_deap) md << ".";
  md << "\n\n";

  // Depth.
  const auto& de = r["depth"];
  md << "### M too deep\n\n";
  img("depth", "error of the level-M image vs M, refusals marked");
  md << "| M | allowed | slice grid | C^M bins per side | level-M rel L2 (worst view) | level-M within-5 (worst) | level-0 rel L2 | refusal |\n"
        "|---|---|---|---|---|---|---|---|\n";
  int deepest = 0;
  std::string first_refusal;
  for (const auto& run : de["runs"]) {
    md << "| " << run["levels"] << " | " << (run["allowed"].get<bool>() ? "yes" : "**no**") << " | ";
    if (run["allowed"].get<bool>()) {
      deepest = run["levels"];
      md << run["slice_size"] << " | " << run["coef_bins"] << " | " << fmt(run["rel_l2_level_M_max"].get<double>()) << " | "
         << pct(run["within5_level_M_worst"].get<double>()) << " | " << fmt(run["rel_l2_level_0_max"].get<double>()) << " | |\n";
    } else {
      if (first_refusal.empty()) first_refusal = run["refusal"];
      md << " | | | | | exit " << run["refusal_kind"] << ": " << run["refusal"].get<std::string>() << " |\n";
    }
  }
  md << "\nReading: on " << de["volume"].get<std::string>() << " (default image " << de["image"][0] << "^2, " << de["wavelet"].get<std::string>()
     << ", the paper's M would be " << de["default_levels"] << ") the deepest level the library accepts is M = " << deepest
     << "; beyond it, it refuses with one line naming the cause and the largest valid level";
  if (!first_refusal.empty()) md << " (\"" << first_refusal << "\")";
  md << " instead of filtering a grid shorter than the wavelet's support. Each level deeper halves the image resolution, so the "
        "level-M error against the exact projection grows with M while level 0 stays exact: M is an accuracy/speed choice, and "
        "the library's limit is where the filters stop being valid, not where the images become useless.\n\n";

  // Grid.
  const auto& gr = r["interp"]["grid"];
  md << "### Coarse angle grids (view interpolation, bilinear)\n\n";
  img("grid", "interpolation error vs angular increment");
  md << "| increment | nodes | build | worst-view within-5 | worst view (theta, phi) | max grey RMS | median grey RMS | max rel L2 |\n"
        "|---|---|---|---|---|---|---|---|\n";
  json ok_runs = json::array();
  for (const auto& run : gr["runs"]) {
    if (run.contains("error")) {
      md << "| " << run["delta_deg"].get<double>() << " deg | failed: " << run["error"].get<std::string>() << " | | | | | | |\n";
      continue;
    }
    ok_runs.push_back(run);
    md << "| " << run["delta_deg"].get<double>() << " deg | " << run["nodes"] << " | " << fmt(run["build_s"].get<double>()) << " s | "
       << pct(run["within5_worst"].get<double>()) << " | (" << fmt(run["worst_view"][0].get<double>()) << ", "
       << fmt(run["worst_view"][1].get<double>()) << ") | " << fmt(run["grey_rms_max"].get<double>()) << " | "
       << fmt(run["grey_rms_median"].get<double>()) << " | " << fmt(run["rel_l2_max"].get<double>()) << " |\n";
  }
  if (!ok_runs.empty()) {
    const auto& runs = ok_runs;
    md << "\nReading: on " << gr["volume"].get<std::string>() << " (M = " << gr["levels"] << ", " << gr["views"].get<std::string>()
       << ", reference " << gr["reference"].get<std::string>() << ") the worst view keeps "
       << pct(runs.front()["within5_worst"].get<double>()) << " of its pixels within 5 grey values at "
       << runs.front()["delta_deg"].get<double>() << " deg and " << pct(runs.back()["within5_worst"].get<double>()) << " at "
       << runs.back()["delta_deg"].get<double>() << " deg (paper, Fig. 4: 98 % at 5 deg, 93 % at 10 deg on its CThead). ";
    if (runs.size() >= 2) {
      // Log-log slopes of the worst-view RMS and of the node count against the increment.
      auto slope = [&](const char* key) {
        double sx = 0, sy = 0, sxx = 0, sxy = 0, k = double(runs.size());
        for (const auto& x : runs) {
          double lx = std::log(x["delta_deg"].get<double>()), ly = std::log(x[key].get<double>());
          sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
        }
        return (k * sxy - sx * sy) / (k * sxx - sx * sx);
      };
      md << "The worst-view grey RMS grows like delta^" << fmt(slope("grey_rms_max"), 2) << " (a linear interpolation of a smooth "
            "function would give delta^2; the coefficients of neighbouring views also differ by an in-plane rotation, which "
            "bilinear blending turns into blur) while the stack's node count (hence its memory and build time) falls like delta^"
         << fmt(slope("nodes"), 2) << ": the grid is a memory/accuracy trade-off";
      double coarsest_ok = 0;
      for (const auto& x : runs)
        if (x["within5_worst"].get<double>() >= 0.95) coarsest_ok = std::max(coarsest_ok, x["delta_deg"].get<double>());
      if (coarsest_ok > 0)
        md << ", and " << fmt(coarsest_ok) << " deg is the coarsest increment tested at which the worst view keeps 95 % of its "
              "pixels within 5 grey values";
      md << ".";
    }
    md << "\n\n";
  }

  // Pole.
  const auto& po = r["interp"]["pole"];
  md << "### Near the pole (theta < delta theta)\n\n";
  img("pole", "error of views near the pole, pole refinement 1 vs 2");
  md << "| pole refinement | nodes | pole views: worst within-5 | pole: max grey RMS | equator (45, 85 deg): worst within-5 | equator: max grey RMS |\n"
        "|---|---|---|---|---|---|\n";
  for (const auto& run : po["runs"])
    md << "| " << run["pole_refine"] << (run["pole_refine"].get<int>() == 1 ? " (paper's regular grid)" : " (library default)") << " | "
       << run["nodes"] << " | " << pct(run["pole"]["within5_worst"].get<double>()) << " | " << fmt(run["pole"]["grey_rms_max"].get<double>())
       << " | " << pct(run["equator"]["within5_worst"].get<double>()) << " | " << fmt(run["equator"]["grey_rms_max"].get<double>()) << " |\n";
  if (po["runs"].size() == 2) {
    const auto &a = po["runs"][0], &b = po["runs"][1];
    md << "\nReading: with a 10 deg grid, views with theta in {";
    for (std::size_t i = 0; i < po["pole_thetas_deg"].size(); ++i) md << (i ? ", " : "") << po["pole_thetas_deg"][i].get<double>();
    md << "} deg (phi mid-cell) are interpolated between azimuth neighbours whose images differ by an in-plane rotation of about "
          "cos(theta) x 10 deg. On the paper's regular grid the worst pole view keeps "
       << pct(a["pole"]["within5_worst"].get<double>()) << " within 5 grey values (max grey RMS " << fmt(a["pole"]["grey_rms_max"].get<double>())
       << ") against " << pct(a["equator"]["within5_worst"].get<double>()) << " at the equator; refining the rings near the pole ("
       << b["nodes"] << " nodes instead of " << a["nodes"] << ") gives " << pct(b["pole"]["within5_worst"].get<double>()) << " (RMS "
       << fmt(b["pole"]["grey_rms_max"].get<double>()) << "), against " << pct(b["equator"]["within5_worst"].get<double>())
       << " at its equator: "
       << (b["pole"]["within5_worst"].get<double>() >= b["equator"]["within5_worst"].get<double>() - 0.005
               ? "with the refinement the pole is no worse than the equator."
               : "the refinement helps but the pole stays worse than the equator.")
       << "\n";
  }
  md << "\n- Regenerate: `build-bench1/bench/fwvr-stability` (`--quick`: smaller sets, phantoms only, not written to the report). "
        "Charts only: `/usr/bin/python3 bench/plot_stability.py bench/results/stability.json bench/results`.\n";
  return md.str();
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-stability: where the methods fail — padding, deapodisation, depth, angle grids, the pole (issue 5)"};
  std::string json_out, report, chart_dir, republish;
  app.add_flag("--quick", o.quick, "CI smoke: fewer views, kernels, levels and grids; phantoms only");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--json-out", json_out, "JSON result (default bench/results/stability.json; --quick: stability_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--chart-dir", chart_dir, "folder for stability_*.png, or 'none' (default bench/results)");
  app.add_option("--python", o.python, "Python with matplotlib (default /usr/bin/python3)");
  app.add_option("--republish", republish, "redraw the charts and rewrite the report section from an existing result JSON (no measuring)")
      ->check(CLI::ExistingFile);
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.command = joined_command(argc, argv);
  o.json_out = json_out.empty() ? default_result_path("stability", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  o.chart_dir = chart_dir.empty() ? std::string(FWVR_SOURCE_DIR) + "/bench/results" : chart_dir;
  o.suffix = o.quick ? "_quick" : "";
  if (!republish.empty()) {
    std::ifstream in(republish);
    json r = json::parse(in);
    o.json_out = republish;
    if (r.value("mode", "") == "quick") {
      o.suffix = "_quick";
      if (report.empty()) o.report = "none";
    }
    run_charts(o, r["chart"]);
    publish_result("fwvr-stability", r, o.json_out, o.report, "stability", render_markdown(r));
    return 0;
  }

  auto t0 = Clock::now();
  json r = result_header("stability", 5, o.command, o.quick, o.json_out);
  Device device = Device::open(o.device);
  const auto& di = device.info();
  r["device"] = device_facts(di);
  std::cerr << "fwvr-stability: device " << di.name << " (" << di.platform << ")\n";
  r["ghosts"] = study_ghosts(device, o);
  r["dishing"] = study_dishing(device, o);
  r["depth"] = study_depth(device, o);
  r["interp"] = study_interp(device, o);
  r["machine"]["loadavg_end"] = load_average();
  r["wall_s"] = ms_since(t0) / 1000.0;
  r["chart"] = json::object();
  write_text_file(o.json_out, r.dump(2) + "\n");  // the plot script reads it
  run_charts(o, r["chart"]);
  publish_result("fwvr-stability", r, o.json_out, o.report, "stability", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-stability", fwvr::bench::main_impl, argc, argv); }
