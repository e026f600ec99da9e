// stability: where the methods fail, each failure with the number that shows it:
//   ghosts   no zero padding: replicas of the volume alias into the image; the fraction of
//            image energy outside the volume's shadow, pad 0 / 0.2 / 1.0 (phantom and CThead);
//   dishing  no deapodisation: the kernel's transform multiplies the image; a uniform ball's
//            projection profile over the exact one;
//   depth    M too deep: the library's refusal, and the error of the deepest allowed level.
// Coarse angle grids and views near the pole are measured by the interp study (its stacks of Δ = 5°..30° and
// pole refinement K = 1 vs 2); the REPORT's stability section shows them from its JSON.
#include "harness.hpp"

namespace fwvr::bench {
namespace {

// Pixels whose ray meets the volume's box grown by one voxel per side (the blur of a sampled
// edge is not a ghost): the exact projection is zero everywhere else.
std::vector<char> shadow_mask(const Volume& vol, const View& view, const ImageGeometry& g) {
  const Vec3 d = view.direction(), u = view.u(), v = view.v();
  std::vector<char> mask(std::size_t(g.width) * std::size_t(g.height), 0);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      double tmin = -1e300, tmax = 1e300;
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        const double h = (double(vol.dims[a]) / 2.0 + 1.0) * vol.spacing[a];
        const double s = g.column_offset(c) * u[a] + g.row_offset(r) * v[a];
        const double t0 = (-h - s) / d[a], t1 = (h - s) / d[a];  // the ray's entry and exit of the slab
        if (std::fabs(d[a]) < 1e-12)
          hit = std::fabs(s) <= h;
        else
          tmin = std::max(tmin, std::min(t0, t1)), tmax = std::min(tmax, std::max(t0, t1)), hit = tmin <= tmax;
      }
      mask[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] = hit;
    }
  return mask;
}

// Outside the shadow: the fraction of the image's energy, and the brightest |value| over the
// image's brightest (×255 = grey values of a display window).
std::pair<double, double> ghost(const Image& img, const std::vector<char>& mask) {
  double out = 0, all = 0, peak_out = 0, peak = 0;
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    const double e = double(img.pixels[i]) * img.pixels[i], a = std::fabs(img.pixels[i]);
    all += e, peak = std::max(peak, a);
    if (!mask[i]) out += e, peak_out = std::max(peak_out, a);
  }
  return {all > 0 ? out / all : 0.0, peak > 0 ? peak_out / peak : 0.0};
}

json ghosts_on(Context& ctx, const Volume& vol, const std::vector<View>& views, const std::vector<Image>& refs,
               const std::string& ref_name, const std::vector<double>& pads) {
  const ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);
  std::vector<std::vector<char>> masks;
  json out = {{"image", {g.width, g.height}}, {"reference", ref_name}, {"runs", json::array()}};
  out.update({{"reference_ghost_fraction", json::array()}, {"reference_ghost_peak", json::array()}});
  for (std::size_t i = 0; i < views.size(); ++i) {
    masks.push_back(shadow_mask(vol, views[i], g));
    auto [frac, peak] = ghost(refs[i], masks[i]);
    out["reference_ghost_fraction"].push_back(frac), out["reference_ghost_peak"].push_back(peak);
  }
  for (auto [interp, deap, label] :
       {std::tuple{"es4", true, "es4 deapodised (default)"}, {"bspline3", false, "bspline3 no deapodisation (paper)"}})
    for (double pad : pads) {
      json run = {{"config", label}, {"interp", interp}, {"deapodize", deap}, {"pad", pad}};
      try {
        FvrRenderer r(ctx.device, vol, spectrum_options(interp, pad, deap));
        std::vector<double> frac, peak, err;
        for (std::size_t i = 0; i < views.size(); ++i) {
          Image img = r.render(views[i], g);
          auto [f, p] = ghost(img, masks[i]);
          frac.push_back(f), peak.push_back(p), err.push_back(rel_l2(img, refs[i]));
        }
        run.update({{"padded", r.spectrum().padded}, {"ghost_fraction", frac}, {"ghost_peak", peak}, {"rel_l2", err}});
        run.update({{"ghost_fraction_max", stats_of(frac).max}, {"ghost_fraction_median", stats_of(frac).median}});
        run.update({{"ghost_peak_max", stats_of(peak).max}, {"rel_l2_max", stats_of(err).max}});
      } catch (const Error& e) {
        run["error"] = e.what();
      }
      out["runs"].push_back(run);
    }
  return out;
}

json study_ghosts(Context& ctx) {
  std::vector<View> views = {View::degrees(90, 0),   View::degrees(90, 30),  View::degrees(45, 30),
                             View::degrees(60, 120), View::degrees(20, 200), View::degrees(0, 0)};
  if (ctx.quick()) views = {View::degrees(90, 30), View::degrees(45, 30)};
  const std::vector<double> pads = ctx.quick() ? std::vector<double>{0.0, 0.2} : std::vector<double>{0.0, 0.2, 1.0};
  json j = {{"views", views}, {"pads", pads}, {"margin_voxels", 1.0}};
  const PhantomCase ph;
  j["phantom"] = ghosts_on(ctx, ph.volume, views, ph.exact(views), "analytic projection", pads);
  j["phantom"]["volume"] = PhantomCase::kSpec;
  if (ctx.quick() || !ctx.cthead()) {
    j["cthead"]["skipped"] =
        ctx.quick() ? "quick mode: the CThead part runs in the full mode only" : ctx.cthead_missing();
    return j;
  }
  // No analytic image: the reference is FVR with es8 and 100 % padding (kernel error about 1e-8,
  // ghosts pushed a whole volume away).
  FvrRenderer ref(ctx.device, *ctx.cthead(), spectrum_options("es8", 1.0));
  const auto refs = sweep_of(ref, views, ref.default_geometry(), nullptr, true).images;
  j["cthead"] = ghosts_on(ctx, *ctx.cthead(), views, refs, "FVR es8, pad 1.0, deapodised", pads);
  j["cthead"]["volume"] = ctx.cthead()->source;
  return j;
}

// A uniform ball of radius R = 0.4 N whose edge is a linear ramp 2 voxels wide (a hard sampled
// edge would add staircase noise and Gibbs ringing unrelated to dishing).
constexpr double kRamp = 2.0;
double ball_value(double dist, double radius) { return std::clamp((radius - dist) / kRamp + 0.5, 0.0, 1.0); }

// Its exact line integral at distance r from the centre (any view): Simpson over the chord.
double ball_projection(double r, double radius) {
  const double reach = radius + kRamp;
  if (r >= reach) return 0.0;
  const double half = std::sqrt(reach * reach - r * r), h = 2 * half / 4000;
  double sum = 0;
  for (int i = 0; i <= 4000; ++i)
    sum += (i == 0 || i == 4000 ? 1 : i % 2 ? 4 : 2) * ball_value(std::hypot(r, -half + i * h), radius);
  return sum * h / 3.0;
}

json study_dishing(Context& ctx) {
  const std::size_t n = 64;
  const double radius = 0.4 * double(n);
  Volume vol;
  vol.dims = {n, n, n}, vol.voxels.assign(vol.count(), 0.0f);
  vol.source = "uniform ball, radius 0.4 N, 2-voxel linear edge";
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i)
        vol.at(i, j, k) = float(
            ball_value(std::hypot(vol.world(0, double(i)), vol.world(1, double(j)), vol.world(2, double(k))), radius));
  const ImageGeometry g = default_image_geometry(vol.dims, vol.spacing);  // odd W: the middle row crosses the centre
  const int row = g.height / 2;
  std::vector<double> pos, exact;
  for (int c = 0; c < g.width; ++c) {
    pos.push_back(g.column_offset(c));
    exact.push_back(ball_projection(std::hypot(g.column_offset(c), g.row_offset(row)), radius));
  }
  // Oblique: every axis of the spectrum is interpolated. Axis-aligned: the slice lies on a grid plane, where an
  // interpolating kernel returns the samples unchanged along that axis, so the deapodisation over-corrects there.
  const View oblique = View::degrees(55, 30), aligned = View::degrees(0, 0);
  auto profile_of = [&](const Image& img) {
    json ratio = json::array();
    double centre = 0, edge = 0, worst = 0;
    int nc = 0, ne = 0;
    for (int c = 0; c < g.width; ++c) {
      const double s = std::fabs(pos[std::size_t(c)]), q = img.at(row, c) / exact[std::size_t(c)];
      ratio.push_back(s <= radius ? json(q) : json(nullptr));
      if (s <= 0.75 * radius) worst = std::max(worst, std::fabs(q - 1.0));
      if (s <= 2.0) centre += q, ++nc;
      if (s >= 0.6 * radius && s <= 0.75 * radius) edge += q, ++ne;
    }
    centre /= nc, edge /= ne;
    json p = {{"ratio", ratio}, {"centre_ratio", centre}, {"edge_ratio", edge}, {"dishing", 1.0 - edge / centre}};
    p["max_deviation"] = worst;
    return p;
  };
  json j = {{"volume", vol.source}, {"n", n},     {"radius", radius}, {"view", oblique}, {"aligned_view", aligned},
            {"pad", 0.2},           {"row", row}, {"position", pos},  {"exact", exact},  {"runs", json::array()}};
  for (const char* k : ctx.quick() ? std::vector<const char*>{"trilinear", "bspline3"}
                                   : std::vector<const char*>{"trilinear", "keys", "bspline3", "es4"})
    for (bool deap : {true, false}) {
      FvrRenderer r(ctx.device, vol, spectrum_options(k, 0.2, deap));
      json run = profile_of(r.render(oblique, g)), on_axis = profile_of(r.render(aligned, g));
      on_axis.erase("ratio");
      run.update({{"interp", k}, {"deapodize", deap}, {"aligned", on_axis}});
      j["runs"].push_back(run);
    }
  return j;
}

json study_depth(Context& ctx) {
  const PhantomCase ph;
  const ImageGeometry& g = ph.geom;
  std::vector<View> views = {View::degrees(90, 30), View::degrees(45, 30), View::degrees(20, 200)};
  if (ctx.quick()) views.resize(1);
  const std::vector<Image> exact = ph.exact(views);
  json j = {{"volume", PhantomCase::kSpec}, {"wavelet", "bspline4"}, {"image", {g.width, g.height}}, {"views", views}};
  j.update({{"default_levels", default_levels(ph.volume)}, {"runs", json::array()}});
  for (int m = 1; m <= (ctx.quick() ? 6 : 9); ++m) {
    json run = {{"levels", m}};
    try {
      FwvrRenderer fw(ctx.device, ph.volume, {}, WaveletOptions{"bspline4", m});
      ErrorSeries coarse, fine;  // coarse: the level-M image from C^M alone, full size
      for (std::size_t i = 0; i < views.size(); ++i) {
        fw.start(views[i], g);
        coarse.add(fw.image(m, false), exact[i]), fine.add(fw.image(0, false), exact[i]);
      }
      run.update({{"allowed", true}, {"slice_size", fw.slice_size(g)}, {"coef_bins", fw.slice_size(g) >> m}});
      run.update(
          {{"rel_l2_level_M_max", stats_of(coarse.rel_l2).max}, {"rel_l2_level_0_max", stats_of(fine.rel_l2).max}});
      run["within5_level_M_worst"] = stats_of(coarse.within5).min;
    } catch (const Error& e) {
      run.update({{"allowed", false}, {"refusal", e.what()}, {"refusal_kind", int(e.kind())}});
    }
    j["runs"].push_back(run);
  }
  return j;
}

// taper: the CThead, cut by its box, with taper_planes N = 0, 2, ... (es4, pad 0.2): min/peak inside the shadow per
// view; at θ = 0 rel L2 vs the exact Σ_z V·s_z, and vs it plus the taper's gain N/2·s_z·(V_first + V_last).
json study_taper(Context& ctx) {
  if (!ctx.cthead()) return {{"skipped", ctx.cthead_missing()}};
  const Volume& v = *ctx.cthead();
  const std::vector<View> views = {View::degrees(100, 90), View::degrees(90, 0)};  // quick or not: the cost is the FFT
  const ImageGeometry axis{int(v.dims[1]), int(v.dims[0]), v.spacing[0]}, g = default_image_geometry(v.dims, v.spacing);
  Image exact(axis.width, axis.height), ends = exact;  // Σ_z V·s_z, and over the first and last plane only
  for (std::size_t i = 0, z = 0; i < v.count(); z = ++i / (v.dims[0] * v.dims[1])) {
    const std::size_t p = i % v.dims[0] * v.dims[1] + i / v.dims[0] % v.dims[1];  // pixel (x, y) of voxel (x, y, z)
    exact.pixels[p] += float(v.voxels[i] * v.spacing[2]);
    if (z == 0 || z + 1 == v.dims[2]) ends.pixels[p] += float(v.voxels[i] * v.spacing[2]);
  }
  json j = {{"volume", v.source}, {"views", views}, {"runs", json::array()}};
  for (int planes : ctx.quick() ? std::vector<int>{0, 8} : std::vector<int>{0, 2, 4, 8, 16}) {
    SpectrumOptions o = spectrum_options("es4", 0.2);
    o.taper_planes = planes;
    FvrRenderer r(ctx.device, v, o);
    json run = {{"taper_planes", planes}, {"min_over_peak", json::array()}};
    for (const View& view : views) {
      const Image img = r.render(view, g);
      const auto mask = shadow_mask(v, view, g);
      double lo = 0, peak = *std::max_element(img.pixels.begin(), img.pixels.end());
      for (std::size_t i = 0; i < img.pixels.size(); ++i) lo = mask[i] ? std::min(lo, double(img.pixels[i])) : lo;
      run["min_over_peak"].push_back(lo / peak);
    }
    const Image a = r.render(View::degrees(0, 0), axis);
    Image tapered = exact;
    for (std::size_t p = 0; p < tapered.pixels.size(); ++p) tapered.pixels[p] += float(planes / 2.0) * ends.pixels[p];
    run.update({{"rel_l2_axis_exact", rel_l2(a, exact)}, {"rel_l2_axis_tapered_sum", rel_l2(a, tapered)}});
    j["runs"].push_back(run);
  }
  return j;
}

}  // namespace

json study_stability(Context& ctx) {
  json r;
  using Part = json (*)(Context&);
  for (auto [part, run] :
       {std::pair<const char*, Part>{"ghosts", study_ghosts}, {"dishing", study_dishing}, {"depth", study_depth}}) {
    std::cerr << "  " << part << "\n";
    r[part] = run(ctx);
  }
  r["taper"] = study_taper(ctx);
  return r;
}

}  // namespace fwvr::bench
