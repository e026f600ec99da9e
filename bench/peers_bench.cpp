// fwvr-peers: FVR against its peers, measured side by side in one run (issue 5).
//
//  1. Accuracy on the Gaussian-blob phantom (exact line integrals): FVR at the library
//     default and the paper's setting, the library's ray caster at several steps; for
//     each FVR setting the cheapest ray-caster setting whose worst error is no larger.
//  2. Speed on the CThead, same views: the FVR frame, that ray caster, and plastimatch's
//     exact (Siddon) DRR in near-parallel geometry; agreement of plastimatch's images
//     with FVR after matching units (cm → world units) and geometry.
//  3. FINUFFT (bench/finufft_peer.py): a type-2 3-D NUFFT evaluating the same slice points
//     as our slice extraction, at tolerances 1e-3…1e-7, against our kernels' time and error.
// A peer that is not installed is reported as skipped, never faked.
// Results: bench/results/peers.json, bench/results/peers.png (bench/plot_peers.py) and the
// `peers` section of bench/results/REPORT.md.
#include <CL/cl.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "bench_support.hpp"
#include "cl/cl_error.hpp"
#include "cl/device_state.hpp"
#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/raycast.hpp"
#include "fwvr/render.hpp"
#include "peers_tools.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kCtheadFile = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
const View kWarmupView = View::degrees(37.0, 11.0);  // outside the spiral: compiles kernels, bakes plans
// plastimatch's near-parallel geometry (measured-facts.md): source 100 m away, detector
// 200 mm behind the isocentre. Rays at the image corner (≈ 300 mm off-axis) tilt by
// 3e-3 rad, so over the head's ±110 mm depth they move ≤ 0.35 mm: the cone-beam residual.
constexpr double kSad = 100000.0, kSid = 100200.0;

struct Options {
  bool quick = false;
  std::string device, data = FWVR_DATA_DIR, json_out, report, chart, work, command;
  std::string python = "python3", plastimatch = "plastimatch";
  int views = 5;
  bool no_plastimatch = false, no_finufft = false;
};

std::string fmt(double v, int prec = 2) {
  char buf[64];
  if (std::fabs(v) > 0 && (std::fabs(v) < 1e-2 || std::fabs(v) >= 1e5)) std::snprintf(buf, sizeof buf, "%.2e", v);
  else std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

SpectrumOptions fvr_options(const std::string& interp, double pad, bool deapodize) {
  SpectrumOptions s;
  s.interp = parse_interp(interp);
  s.pad = pad;
  s.deapodize = deapodize;
  return s;
}

struct FvrSetting {
  std::string label, interp;
  double pad;
  bool deapodize;
};
const FvrSetting kDefault{"default (es4, pad 0.2, deapodised)", "es4", 0.2, true};
const FvrSetting kPaper{"paper (bspline3, pad 0.2, no deapodisation)", "bspline3", 0.2, false};
const FvrSetting kAccurate{"es8, pad 1.0", "es8", 1.0, true};

// ---------------------------------------------------------------- 1. phantom accuracy

// Worst and median rel L2 against the analytic projection over `views`, median wall ms.
json phantom_fvr(Device& device, const Volume& vol, const std::vector<View>& views, const std::vector<Image>& exact,
                 const ImageGeometry& geom, const FvrSetting& s) {
  FvrRenderer r(device, vol, fvr_options(s.interp, s.pad, s.deapodize));
  r.render(kWarmupView, geom);
  std::vector<double> ms, err;
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto t0 = Clock::now();
    Image img = r.render(views[i], geom);
    ms.push_back(ms_since(t0));
    err.push_back(rel_l2(img, exact[i]));
  }
  return {{"label", s.label}, {"interp", s.interp}, {"pad", s.pad}, {"deapodize", s.deapodize},
          {"ms", to_json(stats_of(ms))}, {"rel_l2_worst", stats_of(err).max}, {"rel_l2_median", stats_of(err).median}};
}

json phantom_raycast(Device& device, const Volume& vol, const std::vector<View>& views, const std::vector<Image>& exact,
                     const ImageGeometry& geom, bool cubic, double step) {
  RaycastOptions ro;
  ro.cubic = cubic;
  ro.step = step;
  RayCaster rc(device, vol, ro);
  rc.render(kWarmupView, geom);
  std::vector<double> ms, err;
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto t0 = Clock::now();
    Image img = rc.render(views[i], geom);
    ms.push_back(ms_since(t0));
    err.push_back(rel_l2(img, exact[i]));
  }
  return {{"sampling", cubic ? "cubic" : "trilinear"}, {"step_voxels", step}, {"ms", to_json(stats_of(ms))},
          {"rel_l2_worst", stats_of(err).max}, {"rel_l2_median", stats_of(err).median}};
}

// The cheapest ray-caster setting (phantom time) with worst error ≤ `target`; if none is
// that accurate, the most accurate one, flagged: the speed ratio is then a lower bound.
json choose_raycast(const json& casts, double target) {
  const json* best = nullptr;
  for (const auto& c : casts)
    if (c["rel_l2_worst"].get<double>() <= target &&
        (!best || c["ms"]["median"].get<double>() < (*best)["ms"]["median"].get<double>()))
      best = &c;
  json out;
  if (best) {
    out = *best;
    out["as_accurate"] = true;
    return out;
  }
  for (const auto& c : casts)
    if (!best || c["rel_l2_worst"].get<double>() < (*best)["rel_l2_worst"].get<double>()) best = &c;
  out = *best;
  out["as_accurate"] = false;
  return out;
}

json phantom_part(Device& device, const Options& o) {
  Phantom ph = gaussians_phantom(64.0);
  Volume vol = sample_phantom(ph, {64, 64, 64}, {1.0, 1.0, 1.0});
  auto views = spiral_views(o.quick ? 3 : 12);
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  std::vector<Image> exact;
  for (const auto& v : views) exact.push_back(ph.project(v, geom));
  json p = {{"phantom", "gaussians_phantom(64), seed 1, 64^3, spacing 1"}, {"views", views.size()},
            {"image", {geom.width, geom.height}}};
  p["fvr"] = json::array({phantom_fvr(device, vol, views, exact, geom, kDefault),
                          phantom_fvr(device, vol, views, exact, geom, kPaper)});
  std::vector<std::pair<bool, double>> settings =
      o.quick ? std::vector<std::pair<bool, double>>{{false, 0.5}, {true, 1.0}}
              : std::vector<std::pair<bool, double>>{{false, 1.0}, {false, 0.5}, {false, 0.25},
                                                     {true, 2.0},  {true, 1.0},  {true, 0.5}};
  p["raycast"] = json::array();
  for (auto [cubic, step] : settings) {
    std::cerr << "  phantom: raycast " << (cubic ? "cubic" : "trilinear") << " step " << step << "\n";
    p["raycast"].push_back(phantom_raycast(device, vol, views, exact, geom, cubic, step));
  }
  for (auto& f : p["fvr"]) f["raycast_match"] = choose_raycast(p["raycast"], f["rel_l2_worst"]);
  return p;
}

// ---------------------------------------------------------------- 2. CThead: speed and plastimatch

Volume load_cthead(const Options& o) {
  fs::path p = fs::is_regular_file(o.data) ? fs::path(o.data) : fs::path(o.data) / kCtheadFile;
  if (!fs::is_regular_file(p)) throw Error(ErrorKind::Data, "CThead not found: " + p.string() + " (use --data DIR)");
  Volume v = load_volume_file(p.string());
  return o.quick ? downsample2(v) : v;
}

std::string vec3(const Vec3& a) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.9f %.9f %.9f", a[0], a[1], a[2]);
  return buf;
}

// One plastimatch DRR of `view`: detector normal along d, its top row toward −v (our row 0
// is the ray at −(H−1)/2·Δ·v), pixel Δ at the isocentre (detector pitch Δ·SID/SAD),
// `-P none` so the output is Σ value × length in cm, `-i exact` (Siddon).
std::string plastimatch_command(const Options& o, const std::string& mha, const std::string& prefix, const View& view,
                                const ImageGeometry& g) {
  Vec3 d = view.direction(), v = view.v();
  Vec3 up{-v[0], -v[1], -v[2]};
  double mag = kSid / kSad;
  std::ostringstream c;
  c.precision(12);
  c << shell_quote(o.plastimatch) << " drr -A cpu -i exact -P none --sad " << kSad << " --sid " << kSid << " -z \""
    << g.height * g.pixel * mag << " " << g.width * g.pixel * mag << "\" -r \"" << g.height << " " << g.width
    << "\" --nrm \"" << vec3(d) << "\" --vup \"" << vec3(up) << "\" -t pfm -O " << shell_quote(prefix) << " -I "
    << shell_quote(mha);
  return c.str();
}

double center_rel_l2(const Image& a, const Image& b) {
  double num = 0, den = 0;
  for (int r = b.height / 4; r < b.height * 3 / 4; ++r)
    for (int c = b.width / 4; c < b.width * 3 / 4; ++c) {
      double e = a.at(r, c) - b.at(r, c);
      num += e * e;
      den += double(b.at(r, c)) * b.at(r, c);
    }
  return den > 0 ? std::sqrt(num / den) : 0;
}

json agreement(const Image& a, const Image& ref) {
  GreyStats g = grey_stats(a, ref);
  double ab = 0, bb = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) ab += double(a.pixels[i]) * ref.pixels[i], bb += double(ref.pixels[i]) * ref.pixels[i];
  return {{"rel_l2", rel_l2(a, ref)}, {"rel_l2_center", center_rel_l2(a, ref)}, {"grey_linf", g.grey_linf},
          {"grey_rms", g.grey_rms}, {"within5", g.within5}, {"scale_fit", bb > 0 ? ab / bb : 0.0}};
}

// Worst (largest rel L2, smallest within-5) over the per-view agreements.
json worst_of(const std::vector<json>& per_view) {
  json w = {{"rel_l2", 0.0}, {"rel_l2_center", 0.0}, {"grey_linf", 0.0}, {"grey_rms", 0.0}, {"within5", 1.0}};
  std::vector<double> scales;
  for (const auto& a : per_view) {
    for (const char* k : {"rel_l2", "rel_l2_center", "grey_linf", "grey_rms"}) w[k] = std::max(w[k].get<double>(), a[k].get<double>());
    w["within5"] = std::min(w["within5"].get<double>(), a["within5"].get<double>());
    scales.push_back(a["scale_fit"]);
  }
  if (!scales.empty()) w["scale_fit_median"] = stats_of(scales).median;
  return w;
}

json cthead_part(Device& device, const Options& o, const json& phantom) {
  Volume vol = load_cthead(o);
  auto views = spiral_views(o.views);
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  json c = {{"volume", vol.source}, {"dims", vol.dims}, {"spacing", vol.spacing}, {"views", views.size()},
            {"image", {geom.width, geom.height}}, {"pixel", geom.pixel}};
  c["view_list_deg"] = json::array();
  for (const auto& v : views) c["view_list_deg"].push_back({v.theta * 180 / M_PI, v.phi * 180 / M_PI});

  // FVR at the default and at the accurate setting (the image reference for plastimatch).
  std::vector<Image> fvr_img, ref_img, cast_img;
  // The default renderer stays alive: its frames are timed again between the peers' runs
  // (interleaved view by view), so load from other jobs hits both sides alike.
  FvrRenderer fvr(device, vol, fvr_options(kDefault.interp, kDefault.pad, kDefault.deapodize));
  fvr.render(kWarmupView, geom);
  std::vector<double> fvr_wall, fvr_total;
  auto time_fvr = [&](const View& v, int repeats) {
    Image img;
    for (int k = 0; k < repeats; ++k) {
      FrameTimes t;
      auto t0 = Clock::now();
      img = fvr.render(v, geom, &t);
      fvr_wall.push_back(ms_since(t0));
      fvr_total.push_back(t.total_ms);
    }
    return img;
  };
  for (const auto& v : views) fvr_img.push_back(time_fvr(v, 3));
  {
    FvrRenderer r(device, vol, fvr_options(kAccurate.interp, kAccurate.pad, kAccurate.deapodize));
    for (const auto& v : views) ref_img.push_back(r.render(v, geom));
  }
  // The ray caster at the setting the phantom chose for the default FVR, the step scaled
  // from voxels of the phantom to the CThead's smallest spacing.
  const json& match = phantom["fvr"][0]["raycast_match"];
  {
    RaycastOptions ro;
    ro.cubic = match["sampling"] == "cubic";
    ro.step = match["step_voxels"].get<double>() * *std::min_element(vol.spacing.begin(), vol.spacing.end());
    RayCaster rc(device, vol, ro);
    rc.render(kWarmupView, geom);
    std::vector<double> wall;
    for (const auto& v : views) {
      std::cerr << "  cthead: raycast view " << wall.size() + 1 << "/" << views.size() << "\n";
      auto t0 = Clock::now();
      cast_img.push_back(rc.render(v, geom));
      wall.push_back(ms_since(t0));
    }
    c["raycast"] = {{"sampling", match["sampling"]}, {"step", ro.step}, {"as_accurate_on_phantom", match["as_accurate"]},
                    {"frame_wall_ms", to_json(stats_of(wall))}};
  }

  std::vector<json> a_fvr_ref, a_cast_ref;
  for (std::size_t i = 0; i < views.size(); ++i) {
    a_fvr_ref.push_back(agreement(fvr_img[i], ref_img[i]));
    a_cast_ref.push_back(agreement(cast_img[i], ref_img[i]));
  }
  c["fvr_vs_es8"] = worst_of(a_fvr_ref);
  c["raycast_vs_es8"] = worst_of(a_cast_ref);

  // plastimatch, one process per view (so per-view times exist), minus the start-up of the
  // same command on a 4^3 volume (reading, geometry, writing the image are in both).
  json pl = {{"command_template", ""}};
  if (o.no_plastimatch) {
    pl["skipped"] = "--no-plastimatch";
  } else if (!have_program(o.plastimatch)) {
    pl["skipped"] = o.plastimatch + " not found on PATH (scripts/install-peers.sh installs Debian's plastimatch)";
  } else {
    fs::create_directories(o.work);
    const std::string mha = o.work + "/cthead.mha", tiny = o.work + "/tiny.mha", log = o.work + "/plastimatch.log";
    write_mha_float(mha, vol);
    Volume t;
    t.dims = {4, 4, 4};
    t.spacing = vol.spacing;
    t.voxels.assign(64, 0.0f);
    write_mha_float(tiny, t);
    std::ofstream(log, std::ios::trunc) << "";
    pl["command_template"] = plastimatch_command(o, mha, o.work + "/drr_0", views[0], geom);
    std::vector<double> gross, startup;
    std::vector<json> a_fvr, a_ref, a_cast;
    bool ok = true;
    for (std::size_t i = 0; i < views.size() && ok; ++i) {
      std::string prefix = o.work + "/drr_" + std::to_string(i) + "_";
      auto st = run_process(plastimatch_command(o, tiny, o.work + "/tiny_", views[i], geom), log);
      auto run = run_process(plastimatch_command(o, mha, prefix, views[i], geom), log);
      if (run.status != 0 || st.status != 0) {
        pl["skipped"] = "plastimatch failed (exit " + std::to_string(run.status) + "), see " + log;
        ok = false;
        break;
      }
      gross.push_back(run.wall_ms);
      startup.push_back(st.wall_ms);
      time_fvr(views[i], 3);
      Image img = read_pfm(prefix + "0000.pfm");
      for (float& p : img.pixels) p *= 10.0f;  // Σ value × cm → Σ value × mm (world units)
      if (img.width != geom.width || img.height != geom.height) {
        pl["skipped"] = "plastimatch image has an unexpected size";
        ok = false;
        break;
      }
      a_fvr.push_back(agreement(fvr_img[i], img));
      a_ref.push_back(agreement(ref_img[i], img));
      a_cast.push_back(agreement(cast_img[i], img));
    }
    if (ok) {
      Stats g = stats_of(gross), s = stats_of(startup);
      const double fvr_ms = stats_of(fvr_wall).median;
      pl["version"] = "Debian plastimatch (exact Siddon, -A cpu)";
      pl["gross_ms"] = to_json(g);
      pl["startup_ms"] = to_json(s);
      pl["net_ms_median"] = g.median - s.median;
      pl["fvr_vs_plastimatch"] = worst_of(a_fvr);
      pl["es8_vs_plastimatch"] = worst_of(a_ref);
      pl["raycast_vs_plastimatch"] = worst_of(a_cast);
      pl["ratio_net_over_fvr"] = (g.median - s.median) / fvr_ms;
      pl["ratio_gross_over_fvr"] = g.median / fvr_ms;
    }
  }
  c["plastimatch"] = pl;
  c["fvr"] = {{"setting", kDefault.label}, {"preprocess_ms", fvr.preprocess_times().total_ms},
              {"frame_wall_ms", to_json(stats_of(fvr_wall))}, {"frame_total_ms", to_json(stats_of(fvr_total))},
              {"timing", "3 renders per view before the ray caster and 3 more between the plastimatch runs of each view"}};
  c["ratio_raycast_over_fvr"] = c["raycast"]["frame_wall_ms"]["median"].get<double>() / stats_of(fvr_wall).median;
  return c;
}

// ---------------------------------------------------------------- 3. FINUFFT: the slice points

// For each kernel × pad: our slice of each view, turned back into the plain spectrum
// G(ω) = Σ V e^{-2πi ω·p} by dividing out the centring phases and the line-integral scale
// that the tables fold in, and the kernel's device time. Nyquist row and column are left
// out (there the kernel sums the ±M/2 bins). Writes the .npy files and a manifest.
json dump_slices(Device& device, const Volume& vol, const Options& o, const std::vector<View>& views) {
  detail::DeviceState& s = device.state();
  ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  const std::string dir = o.work + "/finufft";
  fs::create_directories(dir);
  write_npy_f4(dir + "/volume.npy", vol.voxels, {vol.dims[2], vol.dims[1], vol.dims[0]});
  json man = {{"volume", "volume.npy"}, {"spacing", vol.spacing}, {"dims", vol.dims}, {"views", json::array()},
              {"ours", json::array()}};
  struct K { std::string interp; double pad; };
  std::vector<K> ks = o.quick ? std::vector<K>{{"es4", 0.2}, {"es8", 0.2}}
                              : std::vector<K>{{"bspline3", 0.2}, {"es4", 0.2}, {"es6", 0.2}, {"es8", 0.2},
                                               {"es4", 1.0}, {"es8", 1.0}};
  bool points_written = false;
  for (const auto& k : ks) {
    std::cerr << "  finufft dump: " << k.interp << " pad " << k.pad << "\n";
    auto spec = detail::build_device_spectrum(s, vol, fvr_options(k.interp, k.pad, true));
    detail::SliceExtractor ex(s, spec);
    detail::SliceGrid grid{detail::slice_grid_size(spec.geometry, geom), geom};
    const int M = grid.size, mh = M / 2 + 1;
    const std::size_t points = std::size_t(mh) * M;
    cl::Mem out = detail::create_buffer(s, CL_MEM_READ_WRITE, points * sizeof(cl_float2), "peers slice");
    std::vector<std::complex<float>> host(points);
    ex.extract(kWarmupView, grid, out.get());
    std::vector<double> ms;
    json entry = {{"interp", k.interp}, {"pad", k.pad}, {"files", json::array()}, {"slice_points", points}};
    for (std::size_t vi = 0; vi < views.size(); ++vi) {
      for (int rep = 0; rep < 3; ++rep) ms.push_back(ex.extract(views[vi], grid, out.get()));
      cl::check(clEnqueueReadBuffer(s.queue.get(), out.get(), CL_TRUE, 0, points * sizeof(cl_float2), host.data(), 0,
                                    nullptr, nullptr), "clEnqueueReadBuffer(peers slice)");
      auto t = detail::make_slice_tables(spec.geometry, views[vi], grid);
      std::vector<std::complex<float>> g;
      std::vector<double> omega;
      Vec3 u = views[vi].u(), v = views[vi].v();
      for (int n = 0; n < M; ++n) {
        int ns = n < M / 2 ? n : n - M;
        if (n == M / 2) continue;
        for (int m = 0; m < M / 2; ++m) {
          // Only the points the kernel evaluates: beyond the volume's Nyquist band
          // (|ω_a s_a| ≥ 1/2 on some axis) it returns 0 by design (band-limited volume).
          Vec3 w;
          bool in_band = true;
          for (int a = 0; a < 3; ++a) {
            w[a] = grid.step() * (m * u[a] + ns * v[a]);
            in_band = in_band && std::fabs(w[a] * vol.spacing[a]) < 0.5 - 1e-6;
          }
          if (!in_band) continue;
          std::complex<double> pc(t.col_phase[m + M / 2].s[0], t.col_phase[m + M / 2].s[1]);
          std::complex<double> pr(t.row_phase[ns + M / 2].s[0], t.row_phase[ns + M / 2].s[1]);
          g.push_back(std::complex<float>(std::complex<double>(host[std::size_t(n) * mh + m]) / (pc * pr)));
          omega.insert(omega.end(), w.begin(), w.end());
        }
      }
      std::string f = k.interp + "_pad" + fmt(k.pad, 1) + "_view" + std::to_string(vi) + ".npy";
      write_npy_c8(dir + "/" + f, g);
      entry["files"].push_back(f);
      if (!points_written) {
        std::string pf = "omega_view" + std::to_string(vi) + ".npy";
        write_npy_f8(dir + "/" + pf, omega, {g.size(), 3});
        man["views"].push_back({{"theta_deg", views[vi].theta * 180 / M_PI}, {"phi_deg", views[vi].phi * 180 / M_PI},
                                {"omega", pf}, {"points", g.size()}, {"M", M}});
      }
    }
    points_written = true;
    entry["slice_ms"] = to_json(stats_of(ms));
    entry["preprocess_ms"] = spec.times.total_ms;
    man["ours"].push_back(entry);
  }
  write_text_file(dir + "/manifest.json", man.dump(2) + "\n");
  return man;
}

json finufft_part(Device& device, const Options& o) {
  json f;
  if (o.no_finufft) return {{"skipped", "--no-finufft"}};
  if (std::system((shell_quote(o.python) + " -c 'import finufft, numpy' >/dev/null 2>&1").c_str()) != 0)
    return {{"skipped", o.python + " cannot import finufft (scripts/install-peers.sh makes a venv with it; pass --python)"}};
  Volume vol = load_volume_file((fs::is_regular_file(o.data) ? fs::path(o.data) : fs::path(o.data) / kCtheadFile).string());
  // The 128^3-class CThead: FINUFFT's fine grid (2x oversampled, complex128) of the full
  // head is 1 GB and an FFT of it per evaluation; the points and kernels are the same kind.
  vol = downsample2(vol);
  auto views = spiral_views(o.quick ? 1 : 3);
  json man = dump_slices(device, vol, o, views);
  const std::string dir = o.work + "/finufft", out = dir + "/finufft_result.json";
  std::string cmd = shell_quote(o.python) + " " + shell_quote(std::string(FWVR_SOURCE_DIR) + "/bench/finufft_peer.py") + " " +
                    shell_quote(dir + "/manifest.json") + " " + shell_quote(out) + (o.quick ? " --quick" : "");
  std::cerr << "  finufft: " << cmd << "\n";
  auto run = run_process(cmd, dir + "/finufft.log");
  if (run.status != 0) return {{"skipped", "bench/finufft_peer.py failed (exit " + std::to_string(run.status) + "), see " + dir + "/finufft.log"}};
  std::ifstream in(out);
  f = json::parse(in);
  f["volume"] = {{"dims", vol.dims}, {"spacing", vol.spacing}, {"name", "cthead-128x128x56"}};
  f["ours"] = man["ours"];
  f["script_wall_s"] = run.wall_ms / 1000.0;
  return f;
}

// ---------------------------------------------------------------- report

// One paragraph reading the chart, from the numbers of this run.
std::string reading(const json& r) {
  const auto &ct = r["cthead"], &pl = ct["plastimatch"], &fn = r["finufft"];
  std::ostringstream s;
  s << "Reading the chart: on the right, one CThead image costs " << fmt(ct["fvr"]["frame_wall_ms"]["median"]) << " ms by FVR, "
    << fmt(ct["ratio_raycast_over_fvr"], 0) << "x that by the ray caster at the accuracy FVR has on the phantom";
  if (!pl.contains("skipped"))
    s << ", and " << fmt(pl["ratio_net_over_fvr"], 0) << "x (" << fmt(pl["ratio_gross_over_fvr"], 0)
      << "x with process start-up) by plastimatch's exact DRR, O(N^3) per view against FVR's O(N^2 log N)";
  s << ". ";
  if (!fn.contains("skipped")) {
    const json* best_fn = nullptr;
    for (const auto& e : fn["runs"])
      if (e["precision"] == "double" && (!best_fn || std::fabs(std::log10(e["eps"].get<double>()) + 6) < 0.5)) best_fn = &e;
    const json* es8 = nullptr;
    for (const auto& e : fn["ours_errors"])
      if (e["interp"] == "es8" && (!es8 || e["pad"].get<double>() > (*es8)["pad"].get<double>())) es8 = &e;
    s << "On the left, every FINUFFT evaluation pays for spreading onto and transforming a 2x oversampled 3-D grid, so "
         "its time per slice hardly changes with the tolerance and only batching many slices amortises it";
    if (best_fn && es8)
      s << "; at eps " << fmt((*best_fn)["eps"]) << " it takes " << fmt((*best_fn)["ms_single"]) << " ms per slice for error "
        << fmt((*best_fn)["rel_err"]) << ", while our " << (*es8)["interp"].get<std::string>() << " kernel on a spectrum padded "
        << fmt((*es8)["pad"].get<double>(), 1) << " takes " << fmt((*es8)["slice_ms"]) << " ms for " << fmt((*es8)["rel_err"])
        << " (after a one-off " << fmt((*es8)["preprocess_ms"]) << " ms preprocessing)";
    double lo = 1, hi = 0;
    for (const auto& e : fn["ours_errors"])
      if (e["pad"].get<double>() < 0.5) lo = std::min(lo, e["rel_err"].get<double>()), hi = std::max(hi, e["rel_err"].get<double>());
    if (hi > 0)
      s << ". At the paper's 20 % padding our kernels are fastest but, on this CT volume with energy up to its Nyquist "
           "band, their errors are " << fmt(lo) << " … " << fmt(hi) << " (8-wide … 4-wide and B-spline): on real data "
           "the padding limits the accuracy more than the kernel width";
    s << ".";
  }
  return s.str();
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &ph = r["phantom"], &ct = r["cthead"], &pl = ct["plastimatch"], &fn = r["finufft"];
  md << "## Peers: plastimatch DRR, the library's ray caster, FINUFFT (issue 5)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << fmt(r["wall_s"].get<double>(), 1)
     << " s); raw numbers in `bench/results/" << fs::path(r["json_out"].get<std::string>()).filename().string()
     << "`. Device: " << r["device"]["name"].get<std::string>() << " (" << r["device"]["platform"].get<std::string>()
     << "); machine " << r["machine"]["cpu_model"].get<std::string>() << ", " << r["machine"]["logical_cores"]
     << " cores, load average " << fmt(r["machine"]["loadavg_start"][0]) << " at start.\n\n";
  if (r["chart"]["written"].get<bool>())
    md << "![FINUFFT and our slice kernels: time per slice vs error](" << fs::path(r["chart"]["path"].get<std::string>()).filename().string() << ")\n\n";
  if (!ct.contains("skipped")) md << reading(r) << "\n\n";

  if (ct.contains("skipped")) {
    md << "CThead parts skipped: " << ct["skipped"].get<std::string>() << ".\n";
    return md.str();
  }
  md << "**Acceptance, measured in this run** (CThead " << ct["dims"].dump() << ", " << ct["views"] << " spiral views, image "
     << ct["image"][0] << "x" << ct["image"][1] << "; frame = wall time of one `render` call, median over the views):\n\n";
  double fvr_ms = ct["fvr"]["frame_wall_ms"]["median"];
  md << "| | median ms per view | / FVR frame | target | verdict |\n|---|---|---|---|---|\n";
  md << "| FVR, " << ct["fvr"]["setting"].get<std::string>() << " | " << fmt(fvr_ms) << " | 1 | | |\n";
  double rc = ct["ratio_raycast_over_fvr"];
  md << "| ray caster, " << ct["raycast"]["sampling"].get<std::string>() << ", step " << fmt(ct["raycast"]["step"].get<double>())
     << " world units" << (ct["raycast"]["as_accurate_on_phantom"].get<bool>() ? " (as accurate as FVR on the phantom)" : " (less accurate than FVR even so: ratio is a lower bound)")
     << " | " << fmt(ct["raycast"]["frame_wall_ms"]["median"]) << " | " << fmt(rc, 1) << "x | >= 5x | "
     << (rc >= 5 ? "**met**" : "**not met**") << " |\n";
  if (pl.contains("skipped")) {
    md << "| plastimatch exact DRR | skipped: " << pl["skipped"].get<std::string>() << " | | >= 10x | not measured |\n";
  } else {
    double net = pl["ratio_net_over_fvr"];
    md << "| plastimatch exact DRR, process wall time minus start-up (" << fmt(pl["startup_ms"]["median"]) << " ms on a 4^3 volume) | "
       << fmt(pl["net_ms_median"]) << " | " << fmt(net, 1) << "x | >= 10x | " << (net >= 10 ? "**met**" : "**not met**") << " |\n";
    md << "| plastimatch, whole process | " << fmt(pl["gross_ms"]["median"]) << " | " << fmt(pl["ratio_gross_over_fvr"], 1)
       << "x | | |\n";
  }
  md << "\nAccuracy that chose the ray caster (Gaussian-blob phantom 64^3, " << ph["views"]
     << " spiral views, worst relative L2 against the analytic projection):\n\n";
  md << "| method | worst rel L2 | median rel L2 | median ms | cheapest ray caster at <= that error |\n|---|---|---|---|---|\n";
  for (const auto& f : ph["fvr"]) {
    const auto& m = f["raycast_match"];
    md << "| FVR " << f["label"].get<std::string>() << " | " << fmt(f["rel_l2_worst"]) << " | " << fmt(f["rel_l2_median"]) << " | "
       << fmt(f["ms"]["median"]) << " | " << m["sampling"].get<std::string>() << " step " << fmt(m["step_voxels"].get<double>())
       << " voxel (" << fmt(m["rel_l2_worst"]) << ", " << fmt(m["ms"]["median"]) << " ms" << (m["as_accurate"].get<bool>() ? "" : "; none is as accurate")
       << ") |\n";
  }
  for (const auto& c : ph["raycast"])
    md << "| ray caster " << c["sampling"].get<std::string>() << " step " << fmt(c["step_voxels"].get<double>()) << " voxel | "
       << fmt(c["rel_l2_worst"]) << " | " << fmt(c["rel_l2_median"]) << " | " << fmt(c["ms"]["median"]) << " | |\n";

  if (!pl.contains("skipped")) {
    md << "\nplastimatch against FVR on the CThead (worst over the views; plastimatch's output x 10 for cm -> mm; "
          "grey metrics of DESIGN.md with plastimatch as the reference; centre = the middle half of the image in each axis; "
          "scale = least-squares factor image / plastimatch, median over the views):\n\n";
    md << "| image vs plastimatch | rel L2 | rel L2 centre | grey Linf | grey RMS | within 5 | scale |\n|---|---|---|---|---|---|---|\n";
    auto row = [&](const std::string& name, const json& a) {
      md << "| " << name << " | " << fmt(a["rel_l2"]) << " | " << fmt(a["rel_l2_center"]) << " | " << fmt(a["grey_linf"]) << " | "
         << fmt(a["grey_rms"]) << " | " << fmt(100 * a["within5"].get<double>(), 1) << " % | " << fmt(a["scale_fit_median"], 4) << " |\n";
    };
    row("FVR default (es4, pad 0.2)", pl["fvr_vs_plastimatch"]);
    row("FVR es8, pad 1.0", pl["es8_vs_plastimatch"]);
    row("ray caster (setting above)", pl["raycast_vs_plastimatch"]);
    md << "\nFor scale, FVR default against FVR es8 pad 1.0: rel L2 " << fmt(ct["fvr_vs_es8"]["rel_l2"]) << ", ray caster against it "
       << fmt(ct["raycast_vs_es8"]["rel_l2"]) << ". Geometry: plastimatch renders a cone beam with SAD " << kSad / 1000
       << " m (near-parallel; its rays at the image corner are off parallel by <= 0.35 mm across the head), on the same pixel "
          "grid (pixel centres at (c-(W-1)/2) Delta, checked: the unflipped image matches, any flip gives rel L2 > 0.4), and "
          "it integrates the voxels as constant boxes (Siddon), while FVR integrates the band-limited (sinc) interpolant and "
          "the ray caster the trilinear/cubic one: at the CThead's sharp skull edges these models differ by a few 1e-3, which is "
          "the floor all three images share against plastimatch. Command per view (one process each): `"
       << pl["command_template"].get<std::string>() << "`.\n";
  }

  md << "\n**FINUFFT** (type-2 3-D NUFFT of the same volume at the same slice points):\n\n";
  if (fn.contains("skipped")) {
    md << "Skipped: " << fn["skipped"].get<std::string>() << ".\n";
  } else {
    md << "Volume " << fn["volume"]["name"].get<std::string>() << ", " << fn["views"] << " view(s), " << fn["points_per_view"]
       << " points per slice (the (M/2+1) x M half-plane less its Nyquist lines and the points outside the volume's Nyquist band, where the kernel returns 0 by design). Error = ||G - G_ref|| / ||G_ref|| over all "
          "points, G_ref from FINUFFT in double at eps 1e-12, itself checked against a direct sum over every voxel at "
       << fn["reference_check"]["points"] << " points (rel diff " << fmt(fn["reference_check"]["rel_diff"]) << "). FINUFFT "
       << fn["finufft_version"].get<std::string>() << ", " << fn["nthreads"] << " threads; its time per slice is setpts + "
          "execute (each execute spreads onto and FFTs its 2x oversampled grid again: the 3-D FFT FVR pays once); 'batched' "
          "puts all views' points in one call and divides by the views. Our time: the slice kernel's profiling-event time, "
          "median over views x 3; our 3-D FFT is the one-off preprocessing.\n\n";
    md << "| method | tolerance / setting | precision | ms per slice | ms per slice batched | rel error |\n|---|---|---|---|---|---|\n";
    for (const auto& e : fn["runs"])
      md << "| FINUFFT | eps " << fmt(e["eps"]) << " | " << e["precision"].get<std::string>() << " | " << fmt(e["ms_single"]) << " | "
         << fmt(e["ms_batched"]) << " | " << fmt(e["rel_err"]) << " |\n";
    for (const auto& e : fn["ours_errors"])
      md << "| fwvr slice kernel | " << e["interp"].get<std::string>() << ", pad " << fmt(e["pad"].get<double>(), 1)
         << " (preprocessing " << fmt(e["preprocess_ms"]) << " ms once) | float32 | " << fmt(e["slice_ms"]) << " | | " << fmt(e["rel_err"]) << " |\n";
  }
  for (const auto& s : r["skipped"]) md << "\n- Skipped: " << s.get<std::string>() << "\n";
  return md.str();
}

// ---------------------------------------------------------------- main

void run_chart(const Options& o, const std::string& json_path, json& chart) {
  chart = {{"path", o.chart}, {"written", false}};
  if (o.chart == "none") return;
  run_plot_script("fwvr-peers", "/usr/bin/python3", "plot_peers.py", {json_path, o.chart}, chart);
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-peers: FVR against plastimatch's DRR, the library's ray caster and FINUFFT (issue 5)"};
  std::optional<int> views;
  std::string json_out, report, chart;
  app.add_flag("--quick", o.quick, "CI smoke: 128^3-class CThead, 2 views, 2 ray-caster settings, 1 FINUFFT view");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--data", o.data, "directory holding " + std::string(kCtheadFile) + " (or the .nhdr itself)");
  app.add_option("--views", views, "CThead views (default 5; --quick 2)")->check(CLI::Range(1, 1000));
  app.add_option("--json-out", json_out, "JSON result (default bench/results/peers.json; --quick: peers_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--chart", chart, "PNG chart, or 'none' (default bench/results/peers.png; --quick: peers_quick.png)");
  app.add_option("--work", o.work, "scratch directory for the peers' files (default: a temporary directory)");
  app.add_option("--python", o.python, "Python with numpy and finufft (default python3; env FWVR_PEERS_PYTHON)");
  app.add_option("--plastimatch", o.plastimatch, "plastimatch executable (default plastimatch)");
  app.add_flag("--no-plastimatch", o.no_plastimatch, "skip plastimatch");
  app.add_flag("--no-finufft", o.no_finufft, "skip FINUFFT");
  if (const char* py = std::getenv("FWVR_PEERS_PYTHON")) o.python = py;
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.command = joined_command(argc, argv);
  o.views = views.value_or(o.quick ? 2 : 5);
  o.json_out = json_out.empty() ? default_result_path("peers", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  o.chart = chart.empty() ? default_result_path("peers", o.quick, "png") : chart;
  if (o.work.empty()) o.work = (fs::temp_directory_path() / ("fwvr-peers-" + std::to_string(::getpid()))).string();

  auto t0 = Clock::now();
  json r = result_header("peers", 5, o.command, o.quick, o.json_out);
  Device device = Device::open(o.device);
  r["device"] = device_facts(device.info());
  r["skipped"] = json::array();
  std::cerr << "fwvr-peers: device " << device.info().name << "; phantom accuracy\n";
  r["phantom"] = phantom_part(device, o);
  fs::path cthead = fs::is_regular_file(o.data) ? fs::path(o.data) : fs::path(o.data) / kCtheadFile;
  if (!fs::is_regular_file(cthead)) {  // like fwvr-bench: no real data, no real-data parts
    std::string why = "CThead not found: " + cthead.string() + " (use --data DIR)";
    std::cerr << "fwvr-peers: " << why << ": CThead parts skipped\n";
    r["cthead"] = {{"skipped", why}, {"plastimatch", {{"skipped", why}}}};
    r["finufft"] = {{"skipped", why}};
  } else {
    std::cerr << "fwvr-peers: CThead speed and plastimatch\n";
    r["cthead"] = cthead_part(device, o, r["phantom"]);
    std::cerr << "fwvr-peers: FINUFFT\n";
    r["finufft"] = finufft_part(device, o);
  }
  if (r["cthead"].contains("skipped")) r["skipped"].push_back("CThead speed: " + r["cthead"]["skipped"].get<std::string>());
  if (r["cthead"]["plastimatch"].contains("skipped"))
    r["skipped"].push_back("plastimatch: " + r["cthead"]["plastimatch"]["skipped"].get<std::string>());
  if (r["finufft"].contains("skipped")) r["skipped"].push_back("FINUFFT: " + r["finufft"]["skipped"].get<std::string>());
  r["machine"]["loadavg_end"] = load_average();
  r["wall_s"] = ms_since(t0) / 1000.0;
  // The chart reads the JSON, so it is written first and the result rewritten after.
  write_text_file(o.json_out, r.dump(2) + "\n");
  run_chart(o, o.json_out, r["chart"]);
  publish_result("fwvr-peers", r, o.json_out, o.report, "peers", render_markdown(r));
  std::error_code ec;
  if (o.work.find("fwvr-peers-") != std::string::npos) fs::remove_all(o.work, ec);  // only our own temporary directory
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-peers", fwvr::bench::main_impl, argc, argv); }
