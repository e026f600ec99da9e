// peers: FVR against its peers, measured side by side in one run.
//  1. FINUFFT (bench/finufft_peer.py): a type-2 3-D NUFFT at the same slice points as our
//     slice kernels, against their time and error.
//  2. Whole processes: fwvr (FVR and its ray caster) and plastimatch's exact (Siddon) DRR in near-parallel geometry
//     against the number of views, and how their images of one orbit agree.
// A peer that is not installed is reported as skipped, never faked.
#include <unistd.h>
#include <bit>
#include <functional>

#include "fwvr/experimental/slice_stage.hpp"
#include "harness.hpp"

namespace fwvr::bench {
namespace {

namespace fs = std::filesystem;

struct FvrSetting {
  std::string label, kernel;
  double pad;
  bool deapodize;
  SpectrumOptions options() const { return spectrum_options(kernel, pad, deapodize); }
};
const FvrSetting kDefault{"default (es4, pad 0.2, deapodised)", "es4", 0.2, true};
const FvrSetting kAccurate{"es8, pad 1.0", "es8", 1.0, true};
// plastimatch's near-parallel geometry: source 100 m away, detector 200 mm behind the
// isocentre; rays at the image corner move <= 0.35 mm over the head's depth (cone residual).
constexpr double kSad = 100000.0, kSid = 100200.0;
constexpr const char* kNoPlastimatch = "plastimatch not found on PATH (scripts/install-peers.sh installs Debian's)";
bool has_plastimatch() { return std::system("command -v plastimatch >/dev/null 2>&1") == 0; }

template <class T>
void write_raw(const std::string& path, const std::vector<T>& data, const std::string& header = "") {
  write_text_file(path, header + std::string(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T)));
}

// MetaImage with the Offset that puts the volume's centre at the world origin (DESIGN.md).
void write_mha(const std::string& path, const Volume& v) {
  std::ostringstream h;
  h.precision(17);
  h << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n"
    << "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = " << v.world(0, 0) << " " << v.world(1, 0) << " " << v.world(2, 0)
    << "\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\nElementSpacing = " << v.spacing[0] << " "
    << v.spacing[1] << " " << v.spacing[2] << "\nDimSize = " << v.dims[0] << " " << v.dims[1] << " " << v.dims[2]
    << "\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
  write_raw(path, v.voxels, h.str());
}

// A grey PFM as plastimatch writes it: top row first (checked: only the unflipped image
// matches FVR), big-endian when the scale is positive; Σ value × cm → Σ value × mm (world units).
Image read_plastimatch(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  f >> magic >> w >> h >> scale;
  f.get();
  if (magic != "Pf" || w <= 0 || h <= 0) throw std::runtime_error(path + ": not a grey PFM");
  Image img(w, h);
  f.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size() * sizeof(float)));
  if (scale > 0)  // big-endian
    for (float& p : img.pixels) p = std::bit_cast<float>(__builtin_bswap32(std::bit_cast<std::uint32_t>(p)));
  for (float& p : img.pixels) p *= 10.0f;
  return img;
}

// plastimatch's exact (Siddon) DRR at image geometry g, `-P none` (output Σ value × cm), written as PFM.
std::string plastimatch_base(const ImageGeometry& g) {
  std::ostringstream c;
  c.precision(12);
  c << "plastimatch drr -A cpu -i exact -P none --sad " << kSad << " --sid " << kSid << " -z \""
    << g.height * g.pixel * kSid / kSad << " " << g.width * g.pixel * kSid / kSad << "\" -r \"" << g.height << " "
    << g.width << "\" -t pfm";
  return c.str();
}

// How images agree with their references, worst over the views (largest errors, smallest within-5): rel L2 of the whole
// image and of its middle half, grey metrics, and the median least-squares scale image / reference.
json worst_of(const std::vector<Image>& images, const std::vector<Image>& refs) {
  ErrorSeries e;
  std::vector<double> centre, scales;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image &a = images[i], &ref = refs[i];
    e.add(a, ref);
    double num = 0, den = 0, ab = 0, bb = 0;
    for (int r = ref.height / 4; r < ref.height * 3 / 4; ++r)
      for (int c = ref.width / 4; c < ref.width * 3 / 4; ++c)
        num += std::pow(a.at(r, c) - ref.at(r, c), 2), den += double(ref.at(r, c)) * ref.at(r, c);
    for (std::size_t k = 0; k < a.pixels.size(); ++k)
      ab += double(a.pixels[k]) * ref.pixels[k], bb += double(ref.pixels[k]) * ref.pixels[k];
    centre.push_back(den > 0 ? std::sqrt(num / den) : 0.0), scales.push_back(bb > 0 ? ab / bb : 0.0);
  }
  json w = {{"rel_l2", stats_of(e.rel_l2).max}, {"rel_l2_center", stats_of(centre).max}};
  w.update({{"grey_linf", stats_of(e.grey_linf).max}, {"grey_rms", stats_of(e.grey_rms).max}});
  w.update({{"within5", stats_of(e.within5).min}, {"scale_fit_median", stats_of(scales).median}});
  return w;
}

// Whole processes as users run them: plastimatch renders an orbit of N views in one process (`-a N`), the fwvr CLI N
// views from a file (`--views`), by FVR (its default) and by its ray caster. Both orbits are plastimatch's gantry
// circle, θ = 90° and φ = 360° k / N. Every (N, tool) runs once per round, the tools in a rotating order so that load
// drift hits all alike; per extra view = (median T(N) - median T(1)) / (N - 1), N the largest count a tool ran.
// The images of the last round's orbit of counts[1] views give the agreement with plastimatch.
json process_part(Context& ctx, const Volume& vol, const std::string& work) {
  const std::vector<int> counts = ctx.quick() ? std::vector<int>{1, 4} : std::vector<int>{1, 10, 100, 1000};
  const int agree_n = counts[1];
  const int rounds = ctx.quick() ? 2 : 3, raycast_max = ctx.quick() ? 4 : 100;  // the ray caster: ~0.3 s a view
  const ImageGeometry g{512, 512, 1.0};
  const std::string mha = work + "/cthead_full.mha", out = work + "/views", log = work + "/processes.log";
  write_mha(mha, vol);
  auto orbit = [&](int n) {
    std::string text, file = work + "/orbit_" + std::to_string(n) + ".txt";
    for (int k = 0; k < n; ++k) text += "90 " + std::to_string(360.0 * k / n) + "\n";
    write_text_file(file, text);
    return shell_quote(file);
  };
  std::string cli = shell_quote(FWVR_CLI) + " render " + shell_quote(mha) + " -o " + shell_quote(out + "/");
  if (!ctx.opt.device.empty()) cli += " --device " + shell_quote(ctx.opt.device);  // the device of the other parts
  auto command = [&](const std::string& tool, int n) {
    if (tool == "plastimatch")
      return plastimatch_base(g) + " -y 0 -N " + std::to_string(360.0 / n) + " -a " + std::to_string(n) + " -O " +
             shell_quote(out + "/drr") + " -I " + shell_quote(mha);
    return cli + " --size 512x512" + (tool == "raycast" ? " --method raycast" : "") + " --views " + orbit(n);
  };
  json r = {{"volume", vol.source}, {"image", g}, {"counts", counts}, {"rounds", rounds}};
  r["orbit"] = "theta 90, phi 360 k / N";
  r["settings"] =
      "fwvr defaults (FVR: kernel and padding planned for --tol 1e-3 and the N views of the run, see "
      "fwvr_plans; ray caster: trilinear, step half the smallest spacing); plastimatch -A cpu -i exact -P none, "
      "near-parallel (SAD 100 m)";
  std::vector<std::string> tools = {"fwvr", "raycast", "plastimatch"};
  if (!has_plastimatch()) tools.pop_back(), r["plastimatch"] = {{"skipped", kNoPlastimatch}};
  std::map<std::string, std::map<int, std::vector<double>>> ms;
  std::vector<double> frames;                        // fwvr's own per-frame times (timings.json) of its largest runs
  std::map<std::string, std::vector<Image>> images;  // per tool, of the agreement orbit
  std::size_t step = 0;
  for (int round = 0; round < rounds; ++round)
    for (int n : counts)
      for (std::size_t t = 0, shift = step++; t < tools.size(); ++t) {
        const std::string& tool = tools[(t + shift) % tools.size()];
        if ((tool == "raycast" && n > raycast_max) || r.contains(tool)) continue;  // r[tool] holds a failure
        fs::remove_all(out), fs::create_directories(out);
        const ProcessRun run = run_process(command(tool, n), log);
        if (run.status != 0) {
          r[tool] = {{"skipped", "exit " + std::to_string(run.status) + " of " + command(tool, n) + ", see " + log}};
          continue;
        }
        ms[tool][n].push_back(run.wall_ms);
        // plastimatch's gantry turns the other way: its image j is at phi = -360 j / N, so view k is its (N - k) % N
        // (checked on the CThead: rel L2 0.03 so paired, 0.35-0.7 against the other views of the orbit).
        for (int k = 0; round == rounds - 1 && n == agree_n && k < n; ++k) {
          char name[32];
          const bool pl = tool == "plastimatch";
          std::snprintf(name, sizeof name, pl ? "/drr%04d.pfm" : "/view_%04d.npy", pl ? (n - k) % n : k);
          images[tool].push_back(pl ? read_plastimatch(out + name) : read_npy_image(out + name));
        }
        std::ifstream timings(out + "/timings.json");
        if (tool != "fwvr" || !timings) continue;
        const json written = json::parse(timings);
        if (written.contains("accuracy_plan")) {  // what the planner chose for N views
          const json& a = written["accuracy_plan"];
          r["fwvr_plans"][std::to_string(n)] = {{"interp", a["interp"]}, {"pad_axes", a["pad_axes"]}};
        }
        if (n == counts.back())
          for (const json& f : written.value("frames", json::array()))
            if (f.contains("total_ms")) frames.push_back(f["total_ms"]);
      }
  fs::remove_all(out);
  for (const auto& [tool, per_n] : ms) {
    if (r.contains(tool)) continue;
    const int n = per_n.rbegin()->first;
    const double one = stats_of(per_n.at(1)).median, many = stats_of(per_n.at(n)).median;
    json j = {{"command", command(tool, n)}, {"total_ms", json::object()}};
    for (const auto& [count, sample] : per_n) j["total_ms"][std::to_string(count)] = stats_of(sample);
    j.update({{"one_view_ms", one}, {"per_extra_view_ms", (many - one) / (n - 1)}, {"per_view_from", n}});
    r[tool] = j;
  }
  if (images.size() == 3) {  // all three tools ran: the reference FVR es8 renders the same orbit in process
    std::vector<Image> ref;
    FvrRenderer es8(ctx.device, vol, kAccurate.options());
    for (int k = 0; k < agree_n; ++k) ref.push_back(es8.render(View::degrees(90, 360.0 * k / agree_n), g));
    const std::vector<Image>& drr = images["plastimatch"];
    r["agreement"] = {{"views", agree_n}, {"fvr_vs_plastimatch", worst_of(images["fwvr"], drr)}};
    r["agreement"].update(
        {{"es8_vs_plastimatch", worst_of(ref, drr)}, {"raycast_vs_plastimatch", worst_of(images["raycast"], drr)}});
  }
  json& f = r["fwvr"];
  auto ratio = [&](const std::string& peer, const char* key) {
    return r[peer][key].get<double>() / f[key].get<double>();
  };
  if (!f.contains("skipped") && !frames.empty())
    f.update({{"frame_ms", stats_of(frames)},
              {"per_extra_view_over_frame", f["per_extra_view_ms"].get<double>() / stats_of(frames).median}});
  for (const char* peer : {"plastimatch", "raycast"})
    if (!f.contains("skipped") && !r[peer].contains("skipped"))
      r["ratio_" + std::string(peer) + "_over_fwvr"] = {{"per_extra_view", ratio(peer, "per_extra_view_ms")},
                                                        {"one_view", ratio(peer, "one_view_ms")}};
  return r;
}

// Our slice values G(ω) at the slice points of each view, per kernel x pad, with the kernel's
// device time, as raw files and a manifest for bench/finufft_peer.py; then the script's result.
json finufft_part(Context& ctx, const Volume& vol, const std::string& work) {
  if (std::system((shell_quote(ctx.opt.python) + " -c 'import finufft, numpy' >/dev/null 2>&1").c_str()) != 0)
    return {{"skipped", ctx.opt.python + " cannot import finufft (scripts/install-peers.sh makes a venv with it)"}};
  const auto views = spiral_views(ctx.quick() ? 1 : 3);
  const ImageGeometry geom = default_image_geometry(vol.dims, vol.spacing);
  const std::string dir = work + "/finufft";
  fs::create_directories(dir);
  write_raw(dir + "/volume.f32", vol.voxels);
  json man = {{"volume", "volume.f32"}, {"spacing", vol.spacing}, {"dims", vol.dims}};
  man.update({{"views", json::array()}, {"ours", json::array()}});
  std::vector<std::pair<std::string, double>> ks = {{"es4", 0.2}, {"es8", 0.2}};
  if (!ctx.quick()) ks = {{"bspline3", 0.2}, {"es4", 0.2}, {"es6", 0.2}, {"es8", 0.2}, {"es4", 1.0}, {"es8", 1.0}};
  for (const auto& [interp, pad] : ks) {
    experimental::SliceStage stage(ctx.device, vol, spectrum_options(interp, pad));
    stage.run_device(kWarmupView, geom);
    std::vector<double> ms;
    json entry = {{"interp", interp}, {"pad", pad}, {"files", json::array()}};
    for (std::size_t i = 0; i < views.size(); ++i) {
      for (int k = 0; k < 3; ++k) ms.push_back(stage.run_device(views[i], geom));
      experimental::SpectrumSamples s = stage.spectrum_samples(views[i], geom);
      const std::string f = interp + "_pad" + std::to_string(int(pad * 10)) + "_view" + std::to_string(i) + ".c64";
      write_raw(dir + "/" + f, s.values);
      entry["files"].push_back(f);
      if (man["views"].size() <= i) {
        write_raw(dir + "/omega_view" + std::to_string(i) + ".f64", s.omega);
        json v = {{"view_deg", views[i]}, {"omega", "omega_view" + std::to_string(i) + ".f64"}};
        v.update({{"points", s.values.size()}, {"M", stage.slice_size(geom)}});
        man["views"].push_back(v);
      }
    }
    entry.update({{"slice_ms", stats_json(ms)}, {"preprocess_ms", stage.preprocess_times().total_ms}});
    man["ours"].push_back(entry);
  }
  write_text_file(dir + "/manifest.json", man.dump(1));
  const std::string cmd = shell_quote(ctx.opt.python) + " " + shell_quote(FWVR_SOURCE_DIR "/bench/finufft_peer.py") +
                          " " + shell_quote(dir + "/manifest.json") + " " + shell_quote(dir + "/result.json") +
                          (ctx.quick() ? " --quick" : "");
  std::cerr << "  finufft: " << cmd << "\n";
  auto run = run_process(cmd, dir + "/finufft.log");
  if (run.status != 0) return {{"skipped", "bench/finufft_peer.py failed (exit " + std::to_string(run.status) + ")"}};
  json f = json::parse(std::ifstream(dir + "/result.json"));
  f["volume"] = {{"dims", vol.dims}, {"spacing", vol.spacing}, {"name", "cthead-128x128x56"}};
  f.update({{"ours", man["ours"]}, {"script_wall_s", run.wall_ms / 1000.0}});
  return f;
}

}  // namespace

json study_peers(Context& ctx) {
  const std::string work = (fs::temp_directory_path() / ("fwvr-peers-" + std::to_string(::getpid()))).string();
  fs::create_directories(work);
  json r = {{"skipped", json::array()}};
  if (!ctx.cthead()) {
    r["finufft"] = r["processes"] = {{"skipped", ctx.cthead_missing()}};
  } else {
    // FINUFFT on the 128^3-class head: its 2x oversampled complex128 grid of the full head is
    // 1 GB and an FFT per evaluation; the points and kernels are of the same kind.
    std::cerr << "  FINUFFT\n";
    r["finufft"] = finufft_part(ctx, *ctx.cthead_half(), work);
    std::cerr << "  whole processes: fwvr, its ray caster, plastimatch\n";
    r["processes"] = process_part(ctx, *ctx.cthead(), work);
  }
  for (const char* part : {"finufft", "processes"})
    if (r[part].contains("skipped"))
      r["skipped"].push_back(std::string(part) + ": " + r[part]["skipped"].get<std::string>());
  if (r["processes"].contains("plastimatch") && r["processes"]["plastimatch"].contains("skipped"))
    r["skipped"].push_back("plastimatch: " + r["processes"]["plastimatch"]["skipped"].get<std::string>());
  std::error_code ec;
  fs::remove_all(work, ec);
  return r;
}

}  // namespace fwvr::bench
