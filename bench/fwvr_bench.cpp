// fwvr-bench: per-stage timings of Fourier volume rendering (issue 2).
//
// For the Stanford CThead and its 2× reduction it measures the load, the
// preprocessing stages and the per-frame stages (median over a spiral of views) for
// every interpolation kernel and both inverse-FFT backends, and runs the OpenCL slice
// kernel side by side with the library's C++/OpenMP reference loop on the same
// spectrum, checking that both agree. Results: a JSON file and a section of
// bench/results/REPORT.md, both derived from the same JSON object.
#include <CL/cl.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "bench_support.hpp"
#include "cl/cl_error.hpp"
#include "cl/device_state.hpp"
#include "fwvr/device.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/render.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::bench {
namespace {

using nlohmann::json;
using detail::DeviceSpectrum;
using detail::DeviceState;

constexpr const char* kCtheadFile = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr";
constexpr double kPad = 0.2;  // the paper's zero-padding fraction
// Issue 2 targets (full-resolution CThead, bspline3, pad 0.2).
constexpr double kTargetFrameMs = 20.0, kTargetPreprocessMs = 1500.0, kTargetSliceRatio = 1.5;

struct Options {
  bool quick = false;
  std::string device, data = FWVR_DATA_DIR, json_out, report;
  int views = 30;
  std::vector<std::string> kernels;  // empty: the mode's default list
  bool clfft = true;
  bool all_devices = false;  // also the per-frame table on every OpenCL device found
  int prep_repeats = 3, load_repeats = 3;
  int slice_repeats = 3;  // timed runs per view and path in the side-by-side comparison (best kept)
  std::string command;  // how this run was invoked, for the report
};

// ---------------------------------------------------------------- small helpers

int taps_of(Interp interp) {
  int w = interp_width(interp);
  return w * w * w;
}

// Collects named per-stage samples and turns them into Stats in one go.
struct StageSamples {
  std::map<std::string, std::vector<double>> samples;
  std::vector<std::string> order;
  void add(const std::string& stage, double ms) {
    if (!samples.count(stage)) order.push_back(stage);
    samples[stage].push_back(ms);
  }
  json to_json() const {
    json j = json::object();
    for (const auto& s : order) j[s] = bench::to_json(stats_of(samples.at(s)));
    return j;
  }
};

void add_preprocess(StageSamples& s, const PreprocessTimes& t) {
  s.add("weight_pad_ms", t.weight_pad_ms);
  s.add("fft3d_ms", t.fft3d_ms);
  s.add("halo_ms", t.halo_ms);
  s.add("upload_ms", t.upload_ms);
  s.add("total_ms", t.total_ms);
}

void add_frame(StageSamples& s, const FrameTimes& t) {
  s.add("tables_ms", t.tables_ms);
  s.add("slice_ms", t.slice_ms);
  s.add("ifft_ms", t.ifft_ms);
  s.add("crop_ms", t.crop_ms);
  s.add("total_ms", t.total_ms);
}

// A view outside the measured spiral, used for the untimed warm-up frame: PoCL compiles
// the work-group function and clFFT bakes its plan on the first enqueue.
const View kWarmupView = View::degrees(37.0, 11.0);

// ---------------------------------------------------------------- volumes

struct VolumeCase {
  std::string name;
  Volume volume;
  json facts;
};

std::optional<std::string> find_cthead(const std::string& data) {
  std::filesystem::path p(data);
  if (std::filesystem::is_regular_file(p)) return p.string();
  p /= kCtheadFile;
  if (std::filesystem::is_regular_file(p)) return p.string();
  return std::nullopt;
}

json volume_facts(const Volume& v) {
  return {{"source", v.source}, {"dims", v.dims}, {"spacing", v.spacing}, {"stored_type", v.stored_type}};
}

// Loads the CThead (median of several file read + decode runs) and derives the
// 128³-class version. Returns nothing if the data directory lacks it.
std::vector<VolumeCase> load_volumes(const Options& o, json& skipped) {
  auto path = find_cthead(o.data);
  if (!path) {
    skipped.push_back({{"volume", "cthead"}, {"reason", "not found: " + (std::filesystem::path(o.data) / kCtheadFile).string()}});
    std::cerr << "fwvr-bench: CThead not found under " << o.data << ": skipped\n";
    return {};
  }
  Volume full;
  std::vector<double> load_ms;
  for (int i = 0; i < std::max(1, o.load_repeats); ++i) {
    auto t0 = Clock::now();
    full = load_volume_file(*path);
    load_ms.push_back(ms_since(t0));
  }
  auto t0 = Clock::now();
  Volume half = downsample2(full);
  double down_ms = ms_since(t0);

  std::vector<VolumeCase> cases;
  json load = to_json(stats_of(load_ms));
  if (!o.quick) {
    json f = volume_facts(full);
    f["load_ms"] = load;
    cases.push_back({"cthead-256x256x113", std::move(full), f});
  }
  json h = volume_facts(half);
  h["load_ms"] = load;  // the 2× volume is derived from the same file read
  h["downsample_ms"] = down_ms;
  cases.push_back({"cthead-128x128x56", std::move(half), h});
  return cases;
}

// ---------------------------------------------------------------- measurements

SpectrumOptions spectrum_options(Interp interp) {
  SpectrumOptions s;
  s.pad = kPad;
  s.interp = interp;
  return s;  // deapodize/prefilter at the library defaults; recorded in the JSON
}

// Frames through the public API: preprocessing once, one warm-up frame, then the
// per-stage medians over the views.
json measure_frames(Device& device, const Volume& volume, Interp interp, FftBackend fft, const std::vector<View>& views,
                    StageSamples& prep) {
  FvrRenderer renderer(device, volume, spectrum_options(interp), fft);
  add_preprocess(prep, renderer.preprocess_times());
  ImageGeometry geom = renderer.default_geometry();
  auto tw = Clock::now();
  renderer.render(kWarmupView, geom);
  double warmup_ms = ms_since(tw);
  StageSamples frame;
  for (const View& v : views) {
    FrameTimes t;
    renderer.render(v, geom, &t);
    add_frame(frame, t);
  }
  const auto& sg = renderer.spectrum();
  return {{"interp", interp_name(interp)},
          {"fft", fft_backend_name(renderer.fft_backend())},
          {"taps", taps_of(interp)},
          {"warmup_frame_ms", warmup_ms},
          {"image", {{"width", geom.width}, {"height", geom.height}, {"pixel", geom.pixel},
                     {"fft_size", renderer.plan_info(geom).fft_size}}},
          {"spectrum", {{"padded", sg.padded}, {"stored", sg.stored}, {"halo", sg.halo},
                        {"device_mib", double(sg.device_bytes()) / (1024.0 * 1024.0)}}},
          {"frame", frame.to_json()}};
}

// Host view of a buffer for the duration of a scope. On the PoCL CPU device the map is
// zero-copy, so the C++ loop reads exactly the memory the kernel reads.
class MappedRead {
 public:
  MappedRead(DeviceState& s, cl_mem buffer, std::size_t bytes) : state_(s), buffer_(buffer) {
    cl_int err = CL_SUCCESS;
    ptr_ = clEnqueueMapBuffer(s.queue.get(), buffer, CL_TRUE, CL_MAP_READ, 0, bytes, 0, nullptr, nullptr, &err);
    cl::check(err, "clEnqueueMapBuffer(bench)");
  }
  ~MappedRead() {
    clEnqueueUnmapMemObject(state_.queue.get(), buffer_, ptr_, 0, nullptr, nullptr);
    clFinish(state_.queue.get());
  }
  MappedRead(const MappedRead&) = delete;
  MappedRead& operator=(const MappedRead&) = delete;
  const std::complex<float>* data() const { return static_cast<const std::complex<float>*>(ptr_); }

 private:
  DeviceState& state_;
  cl_mem buffer_;
  void* ptr_ = nullptr;
};

// max|a−b| / max|b|: relative to the slice's peak, since per-bin relative errors are
// meaningless at the spectrum's many near-zero bins.
double max_rel_diff(const std::complex<float>* a, const std::complex<float>* b, std::size_t n) {
  double diff = 0, peak = 0;
  for (std::size_t i = 0; i < n; ++i) {
    diff = std::max(diff, double(std::abs(a[i] - b[i])));
    peak = std::max(peak, double(std::abs(b[i])));
  }
  return peak > 0 ? diff / peak : diff;
}

// OpenCL slice kernel against extract_slice_host on one spectrum, interleaved view by
// view so that machine-load drift hits both equally. Tables are built outside the
// timed host region, as the kernel's profiling time excludes them too.
json compare_slice(Device& device, const Volume& volume, Interp interp, const ImageGeometry& geom,
                   const std::vector<View>& views, int repeats, StageSamples& prep) {
  DeviceState& s = device.state();
  DeviceSpectrum spec = detail::build_device_spectrum(s, volume, spectrum_options(interp));
  add_preprocess(prep, spec.times);
  detail::SliceExtractor extractor(s, spec);
  detail::SliceGrid grid{detail::slice_grid_size(spec.geometry, geom), geom};
  const int M = grid.size;
  const std::size_t points = std::size_t(M / 2 + 1) * M, out_bytes = points * sizeof(cl_float2);
  const std::size_t spec_bytes = spec.geometry.device_bytes();
  cl::Mem out = detail::create_buffer(s, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, out_bytes, "bench slice");
  std::vector<std::complex<float>> host(points);

  // The spectrum stays mapped for reading for the whole comparison (legal while kernels
  // only read it): a map per view would wake PoCL's worker threads right before the
  // timed C++ loop and charge their wake-up to the C++ side.
  MappedRead spectrum_host(s, spec.buffer.get(), spec_bytes);
  auto run_host = [&](const detail::SliceTables& tables) {
    auto t0 = Clock::now();
    detail::extract_slice_host(spectrum_host.data(), spec.geometry, spec.kernel, tables, M, host.data());
    return ms_since(t0);
  };
  extractor.extract(kWarmupView, grid, out.get());
  run_host(detail::make_slice_tables(spec.geometry, kWarmupView, grid));

  std::vector<double> cl_ms, cl_wall_ms, host_ms, ratios;
  std::vector<std::complex<float>> device_out(points);
  double worst = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    // Each timed run directly follows an untimed run of the same path, so both are
    // measured hot (threads awake, caches holding that path's data), as frames run back
    // to back in a render loop; on 2 shared cores a cold start costs a scheduler slice
    // (≈ 5–10 ms) to whichever side happens to wake its threads last.
    // Then the best of `repeats` runs per view and path: another job preempting one of
    // the two threads for a scheduler slice is noise about the machine, not the code.
    // The median is still taken over the views.
    auto run_cl = [&] {
      extractor.extract(v, grid, out.get());
      double best = 1e300, best_wall = 1e300;
      for (int r = 0; r < repeats; ++r) {
        auto t0 = Clock::now();
        best = std::min(best, extractor.extract(v, grid, out.get()));
        best_wall = std::min(best_wall, ms_since(t0));
      }
      cl_ms.push_back(best);
      cl_wall_ms.push_back(best_wall);
    };
    auto run_cpp = [&] {
      auto tables = detail::make_slice_tables(spec.geometry, v, grid);  // untimed, like the kernel's tables
      run_host(tables);
      double best = 1e300;
      for (int r = 0; r < repeats; ++r) best = std::min(best, run_host(tables));
      host_ms.push_back(best);
    };
    // Alternate the order too, so neither side always inherits the other's tail.
    if (i % 2 == 0) { run_cl(); run_cpp(); }
    else { run_cpp(); run_cl(); }
    ratios.push_back(cl_ms.back() / host_ms.back());
    if (std::getenv("FWVR_BENCH_TRACE"))
      std::cerr << "\n    view " << i << (i % 2 == 0 ? " cl-first" : " cpp-first") << ": OpenCL " << cl_ms.back() << " ms, C++ "
                << host_ms.back() << " ms";
    cl::check(clEnqueueReadBuffer(s.queue.get(), out.get(), CL_TRUE, 0, out_bytes, device_out.data(), 0, nullptr, nullptr),
              "clEnqueueReadBuffer(bench slice)");
    worst = std::max(worst, max_rel_diff(device_out.data(), host.data(), points));
  }
  Stats c = stats_of(cl_ms), h = stats_of(host_ms);
  return {{"interp", interp_name(interp)},
          {"taps", taps_of(interp)},
          {"fft_size", M},
          {"points", points},
          {"opencl_kernel_ms", to_json(c)},
          {"opencl_wall_ms", to_json(stats_of(cl_wall_ms))},
          {"cpp_ms", to_json(h)},
          {"ratio_opencl_over_cpp", h.median > 0 ? c.median / h.median : 0.0},
          // Best of all views: the capability of each path when no other job preempted it.
          {"ratio_of_min", h.min > 0 ? c.min / h.min : 0.0},
          // Per-view pairs run back to back, so slow drifts in others' load cancel.
          {"ratio_per_view", to_json(stats_of(ratios))},
          {"max_rel_diff", worst},
          {"timing", "per view: 1 untimed + best of " + std::to_string(repeats) + " timed runs per path; stats over views"}};
}

// Extra preprocessing runs so that its median rests on `repeats` samples.
void repeat_preprocess(Device& device, const Volume& volume, Interp interp, int repeats, StageSamples& prep) {
  while (int(prep.samples["total_ms"].size()) < repeats) {
    DeviceSpectrum spec = detail::build_device_spectrum(device.state(), volume, spectrum_options(interp));
    add_preprocess(prep, spec.times);
  }
}

// ---------------------------------------------------------------- roofline

json rate(double amount, double ms, double limit, const char* unit) {
  double r = ms > 0 ? amount / (ms * 1e-3) * 1e-9 : 0.0;
  return {{"achieved", r}, {"limit", limit}, {"unit", unit}, {"fraction_of_limit", limit > 0 ? r / limit : 0.0}};
}

// Expected FFTW time for n points, scaled by n log n from a reference size.
double scaled_fft_ms(double n, double ref_n, double ref_ms) { return ref_ms * fft_flops(n) / fft_flops(ref_n); }

// Slice gather: taps × 8 B per point loaded (mostly from cache, so this is load
// throughput, which may exceed DRAM triad) and ≈ 4 flops per tap (2 FMA on re/im).
json slice_roofline(const json& cmp, const MachineLimits& lim) {
  double points = cmp["points"], taps = cmp["taps"];
  double bytes = taps * 8.0 * points, flops = 4.0 * taps * points;
  auto side = [&](const char* key) {
    double ms = cmp[key]["median"];
    return json{{"gathered_bytes", bytes}, {"flops", flops}, {"bandwidth", rate(bytes, ms, lim.triad_gbs, "GB/s")},
                {"compute", rate(flops, ms, lim.fp32_gflops, "GFLOP/s")}};
  };
  return {{"opencl", side("opencl_kernel_ms")}, {"cpp", side("cpp_ms")}};
}

// Per-stage models of one configuration (the frames' medians, the preprocessing medians).
json stage_roofline(const json& cfg, const json& prep, const MachineLimits& lim) {
  const auto& f = cfg["frame"];
  double M = cfg["image"]["fft_size"], W = cfg["image"]["width"], H = cfg["image"]["height"];
  std::array<double, 3> P = cfg["spectrum"]["padded"], S = cfg["spectrum"]["stored"];
  double taps = cfg["taps"], points = (M / 2 + 1) * M;
  json r;
  r["tables"] = {{"model", "O(M) trigonometry and 6 small uploads: latency, not throughput"}};
  double slice_ms = f["slice_ms"]["median"];
  r["slice"] = {{"model", "taps x 8 B gathered, 4 flops per tap"},
                {"bandwidth", rate(taps * 8 * points, slice_ms, lim.triad_gbs, "GB/s")},
                {"compute", rate(4 * taps * points, slice_ms, lim.fp32_gflops, "GFLOP/s")}};
  double ifft_ms = f["ifft_ms"]["median"], n2 = M * M;
  double ref2 = scaled_fft_ms(n2, 640.0 * 640.0, lim.fftw_c2c_640sq_ms);
  r["ifft"] = {{"model", "5 N log2 N, N = M^2; reference: FFTW 2-thread 640^2 C2C scaled by N log N (a C2R needs about half)"},
               {"compute", rate(fft_flops(n2), ifft_ms, lim.fp32_gflops, "GFLOP/s")},
               {"fftw_reference_ms", ref2},
               {"fraction_of_fftw_reference", ifft_ms > 0 ? ref2 / ifft_ms : 0.0}};
  r["crop"] = {{"model", "W x H x 4 B read + written"},
               {"bandwidth", rate(2 * W * H * 4, f["crop_ms"]["median"], lim.triad_gbs, "GB/s")}};
  double real_floats = 2 * (P[0] / 2 + 1) * P[1] * P[2], nvox = 1;
  for (double d : cfg["volume_dims"].get<std::vector<double>>()) nvox *= d;
  r["weight_pad"] = {{"model", "padded array zeroed + N voxels read and written (4 B each)"},
                     {"bandwidth", rate(4 * (real_floats + 2 * nvox), prep["weight_pad_ms"]["median"], lim.triad_gbs, "GB/s")}};
  double n3 = P[0] * P[1] * P[2], fft3_ms = prep["fft3d_ms"]["median"];
  double ref3 = scaled_fft_ms(n3, 320.0 * 320.0 * 320.0, lim.fftw_r2c_320cube_ms);
  r["fft3d"] = {{"model", "R2C of P^3; reference: FFTW 2-thread 320^3 R2C scaled by N log N; rate in 5 N log2 N / 2"},
                {"compute", rate(fft_flops(n3) / 2, fft3_ms, lim.fp32_gflops, "GFLOP/s")},
                {"fftw_reference_ms", ref3},
                {"fraction_of_fftw_reference", fft3_ms > 0 ? ref3 / fft3_ms : 0.0}};
  double stored = S[0] * S[1] * S[2];
  r["halo"] = {{"model", "stored x 8 B written + about as much read; complex-double phase math per bin"},
               {"bandwidth", rate(2 * 8 * stored, prep["halo_ms"]["median"], lim.triad_gbs, "GB/s")}};
  r["upload"] = {{"model", "unmap of a host-visible buffer: zero-copy on a CPU device"}};
  return r;
}

// ---------------------------------------------------------------- one volume

std::vector<Interp> kernel_list(const Options& o) {
  std::vector<std::string> names = o.kernels;
  if (names.empty())
    names = o.quick ? std::vector<std::string>{"bspline3", "es4"}
                    : std::vector<std::string>{"bspline3", "nearest", "trilinear", "keys", "es4", "es6", "es8"};
  std::vector<Interp> out;
  for (const auto& n : names) out.push_back(parse_interp(n));
  return out;
}

json bench_volume(Device& device, VolumeCase& vc, const Options& o, const MachineLimits& lim) {
  auto views = spiral_views(o.views);
  json configs = json::array(), compares = json::array();
  for (Interp interp : kernel_list(o)) {
    StageSamples prep;
    std::cerr << "  " << vc.name << " " << interp_name(interp) << ": frames (fftw)" << std::flush;
    json cfg = measure_frames(device, vc.volume, interp, FftBackend::fftw, views, prep);
    ImageGeometry geom{cfg["image"]["width"], cfg["image"]["height"], cfg["image"]["pixel"]};
    std::cerr << ", slice C++ vs OpenCL" << std::flush;
    json cmp = compare_slice(device, vc.volume, interp, geom, views, o.slice_repeats, prep);
    cmp["roofline"] = slice_roofline(cmp, lim);
    compares.push_back(cmp);
    repeat_preprocess(device, vc.volume, interp, o.prep_repeats, prep);
    json prep_json = prep.to_json();
    std::vector<json> per_fft{cfg};
    if (interp == Interp::bspline3 && o.clfft) {
      std::cerr << ", frames (clfft)" << std::flush;
      StageSamples prep_cl;
      per_fft.push_back(measure_frames(device, vc.volume, interp, FftBackend::clfft, views, prep_cl));
    }
    for (auto& c : per_fft) {
      c["volume_dims"] = vc.volume.dims;
      c["preprocess"] = prep_json;
      c["roofline"] = stage_roofline(c, prep_json, lim);
      c.erase("volume_dims");
      configs.push_back(c);
    }
    std::cerr << ": frame " << cfg["frame"]["total_ms"]["median"].get<double>() << " ms, slice ratio "
              << cmp["ratio_opencl_over_cpp"].get<double>() << "\n";
  }
  json v = vc.facts;
  v["name"] = vc.name;
  v["views"] = o.views;
  v["configs"] = configs;
  v["slice_compare"] = compares;
  return v;
}

// ---------------------------------------------------------------- every device

// The per-frame benchmark (FFT backend chosen per device, as a user gets it) on every
// OpenCL device found, so one table compares devices; a device that cannot run it is
// listed with the error instead of being left out.
json bench_all_devices(std::vector<VolumeCase>& volumes, const Options& o) {
  json rows = json::array();
  const std::vector<std::string> kernels{"bspline3", "es4"};
  auto views = spiral_views(o.views);
  for (const DeviceInfo& info : list_devices()) {
    json d = device_facts(info);
    d["index"] = info.index;
    d["frames"] = json::array();
    try {
      Device device = Device::open(std::to_string(info.index));
      for (auto& vc : volumes)
        for (const auto& k : kernels) {
          std::cerr << "  all-devices: [" << info.index << "] " << info.name << " " << vc.name << " " << k << "\n";
          StageSamples prep;
          json f = measure_frames(device, vc.volume, parse_interp(k), FftBackend::automatic, views, prep);
          d["frames"].push_back({{"volume", vc.name}, {"interp", k}, {"fft", f["fft"]}, {"frame", f["frame"]["total_ms"]},
                                 {"preprocess_ms", prep.to_json()["total_ms"]["median"]}});
        }
    } catch (const std::exception& e) {
      d["error"] = e.what();
    }
    rows.push_back(d);
  }
  return rows;
}

// ---------------------------------------------------------------- the report

std::string fmt(double v, int prec = 2) {
  char buf[64];
  if (std::fabs(v) > 0 && std::fabs(v) < 1e-3) std::snprintf(buf, sizeof buf, "%.1e", v);
  else std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}
std::string med(const json& stats) { return fmt(stats["median"].get<double>()); }
const char* verdict(bool ok) { return ok ? "**met**" : "**not met**"; }

void report_all_devices(std::ostringstream& md, const json& rows) {
  md << "\n### Every OpenCL device (`--all-devices`)\n\n";
  md << rows.size() << " device(s) found on this machine; per-frame medians over the same spiral views, FFT backend "
        "chosen automatically per device"
     << (rows.size() == 1 ? " (this machine has one OpenCL device, PoCL on the CPU, so the table has one row per "
                            "volume and kernel; with a GPU's ICD installed the same command adds its rows)" : "")
     << ":\n\n";
  md << "| # | device | platform | type | volume | kernel | FFT | frame ms (median) | frame p90 | preprocessing ms |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& d : rows) {
    if (d.contains("error")) {
      md << "| " << d["index"] << " | " << d["name"].get<std::string>() << " | " << d["platform"].get<std::string>() << " | "
         << d["type"].get<std::string>() << " | failed: " << d["error"].get<std::string>() << " | | | | | |\n";
      continue;
    }
    for (const auto& f : d["frames"])
      md << "| " << d["index"] << " | " << d["name"].get<std::string>() << " | " << d["platform"].get<std::string>() << " | "
         << d["type"].get<std::string>() << " | " << f["volume"].get<std::string>() << " | " << f["interp"].get<std::string>()
         << " | " << f["fft"].get<std::string>() << " | " << fmt(f["frame"]["median"]) << " | " << fmt(f["frame"]["p90"])
         << " | " << fmt(f["preprocess_ms"]) << " |\n";
  }
}

void report_targets(std::ostringstream& md, const json& vol) {
  for (const auto& c : vol["configs"]) {
    if (c["interp"] != "bspline3" || c["fft"] != "fftw") continue;
    double frame = c["frame"]["total_ms"]["median"], prep = c["preprocess"]["total_ms"]["median"];
    md << "- Frame (bspline3, pad 0.2, FFTW): median " << fmt(frame) << " ms; target <= " << kTargetFrameMs << " ms: "
       << verdict(frame <= kTargetFrameMs) << ".\n";
    md << "- Preprocessing (bspline3): median " << fmt(prep) << " ms; target <= " << kTargetPreprocessMs << " ms: "
       << verdict(prep <= kTargetPreprocessMs) << ".\n";
  }
  for (const auto& c : vol["slice_compare"]) {
    if (c["interp"] != "bspline3") continue;
    double ratio = c["ratio_opencl_over_cpp"];
    md << "- OpenCL slice kernel / C++ loop (bspline3): " << fmt(ratio) << "x (ratio of medians; best of all views "
       << fmt(c["ratio_of_min"]) << "x); target <= " << kTargetSliceRatio << "x: " << verdict(ratio <= kTargetSliceRatio)
       << ".\n";
  }
}

void report_volume(std::ostringstream& md, const json& vol) {
  const auto& first = vol["configs"][0];
  md << "\n### " << vol["name"].get<std::string>() << "\n\n";
  md << "Volume " << vol["dims"].dump() << ", spacing " << vol["spacing"].dump() << "; load (read + decode) median "
     << med(vol["load_ms"]) << " ms";
  if (vol.contains("downsample_ms")) md << ", 2x2x2 reduction " << fmt(vol["downsample_ms"]) << " ms";
  md << ". Image " << first["image"]["width"] << "x" << first["image"]["height"] << ", slice grid M = "
     << first["image"]["fft_size"] << " ((M/2+1) x M points), " << vol["views"] << " views on a sphere spiral.\n\n";
  report_targets(md, vol);

  md << "\nMedian ms per stage (frames over all views; preprocessing over " << first["preprocess"]["total_ms"]["n"]
     << " builds):\n\n";
  md << "| kernel | taps | FFT | tables | slice | ifft | crop | **frame** | frame p90 | weight_pad | fft3d | halo | upload | **prep** |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : vol["configs"]) {
    const auto &f = c["frame"], &p = c["preprocess"];
    md << "| " << c["interp"].get<std::string>() << " | " << c["taps"] << " | " << c["fft"].get<std::string>() << " | "
       << med(f["tables_ms"]) << " | " << med(f["slice_ms"]) << " | " << med(f["ifft_ms"]) << " | " << med(f["crop_ms"])
       << " | **" << med(f["total_ms"]) << "** | " << fmt(f["total_ms"]["p90"]) << " | " << med(p["weight_pad_ms"]) << " | "
       << med(p["fft3d_ms"]) << " | " << med(p["halo_ms"]) << " | " << med(p["upload_ms"]) << " | **" << med(p["total_ms"])
       << "** |\n";
  }

  md << "\nSlice extraction side by side, same spectrum, same views (OpenCL: profiling-event time of the kernel; "
        "C++: `extract_slice_host`, steady_clock; max rel diff = max|a-b| / max|b| over all views):\n\n";
  md << "| kernel | taps | OpenCL ms | C++ ms | **OpenCL / C++** | per-view ratio (median, p90) | min OpenCL / min C++ (ms) | max rel diff | OpenCL GB/s | C++ GB/s | OpenCL GFLOP/s | C++ GFLOP/s |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : vol["slice_compare"]) {
    const auto& r = c["roofline"];
    md << "| " << c["interp"].get<std::string>() << " | " << c["taps"] << " | " << med(c["opencl_kernel_ms"]) << " | "
       << med(c["cpp_ms"]) << " | **" << fmt(c["ratio_opencl_over_cpp"]) << "** | " << med(c["ratio_per_view"]) << ", "
       << fmt(c["ratio_per_view"]["p90"]) << " | " << fmt(c["ratio_of_min"]) << " (" << fmt(c["opencl_kernel_ms"]["min"]) << " / "
       << fmt(c["cpp_ms"]["min"]) << ") | " << fmt(c["max_rel_diff"], 3) << " | "
       << fmt(r["opencl"]["bandwidth"]["achieved"], 1) << " | " << fmt(r["cpp"]["bandwidth"]["achieved"], 1) << " | "
       << fmt(r["opencl"]["compute"]["achieved"], 1) << " | " << fmt(r["cpp"]["compute"]["achieved"], 1) << " |\n";
  }

  for (const auto& c : vol["configs"]) {
    if (c["interp"] != "bspline3" || c["fft"] != "fftw") continue;
    const auto& r = c["roofline"];
    auto pct = [](const json& x) { return fmt(100.0 * x["fraction_of_limit"].get<double>(), 1) + " %"; };
    md << "\nRoofline distance per stage (bspline3, FFTW; limits from measured-facts.md: triad "
       << "35 GB/s, 229 GFLOP/s fp32 on 2 cores):\n\n";
    md << "| stage | model | achieved | limit | of limit |\n|---|---|---|---|---|\n";
    md << "| slice | " << r["slice"]["model"].get<std::string>() << " | " << fmt(r["slice"]["bandwidth"]["achieved"], 1)
       << " GB/s, " << fmt(r["slice"]["compute"]["achieved"], 1) << " GFLOP/s | 35 GB/s, 229 GFLOP/s | "
       << pct(r["slice"]["bandwidth"]) << " of triad, " << pct(r["slice"]["compute"]) << " of fp32 |\n";
    md << "| ifft | 5 N log2 N, N = M^2 | " << fmt(r["ifft"]["compute"]["achieved"], 1) << " GFLOP/s | FFTW 640^2 C2C scaled: "
       << fmt(r["ifft"]["fftw_reference_ms"], 3) << " ms | " << fmt(100.0 * r["ifft"]["fraction_of_fftw_reference"].get<double>(), 0)
       << " % of FFTW C2C speed (C2R ideal ~200 %) |\n";
    md << "| crop | 2 x W x H x 4 B | " << fmt(r["crop"]["bandwidth"]["achieved"], 1) << " GB/s | 35 GB/s | "
       << pct(r["crop"]["bandwidth"]) << " |\n";
    md << "| weight_pad | P^3 zeroed + N read/written | " << fmt(r["weight_pad"]["bandwidth"]["achieved"], 1)
       << " GB/s | 35 GB/s | " << pct(r["weight_pad"]["bandwidth"]) << " |\n";
    md << "| fft3d | R2C of P^3 | " << fmt(r["fft3d"]["compute"]["achieved"], 1) << " GFLOP/s | FFTW 320^3 R2C scaled: "
       << fmt(r["fft3d"]["fftw_reference_ms"], 1) << " ms | "
       << fmt(100.0 * r["fft3d"]["fraction_of_fftw_reference"].get<double>(), 0) << " % of FFTW reference |\n";
    md << "| halo | 2 x stored x 8 B | " << fmt(r["halo"]["bandwidth"]["achieved"], 1) << " GB/s | 35 GB/s | "
       << pct(r["halo"]["bandwidth"]) << " |\n";
  }
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  const auto &m = r["machine"], &d = r["device"];
  md << "## FVR stage timings (issue 2)\n\n";
  md << "Generated " << r["generated"].get<std::string>() << " by `" << r["command"].get<std::string>() << "` (revision "
     << r["build"]["revision"].get<std::string>() << ", " << r["build"]["type"].get<std::string>()
     << (r["build"]["library_march_native"].get<bool>() ? ", -march=native" : ", portable flags (FWVR_NATIVE=OFF)")
     << "); raw numbers in `bench/results/" << std::filesystem::path(r["json_out"].get<std::string>()).filename().string()
     << "`.\n\n";
  md << "- Machine: " << m["cpu_model"].get<std::string>() << ", " << m["logical_cores"] << " logical cores, "
     << m["ram_gib"] << " GiB RAM, " << m["kernel"].get<std::string>() << ", OpenMP threads " << m["omp_max_threads"]
     << "; load average (1 min) " << fmt(m["loadavg_start"][0]) << " at start, " << fmt(m["loadavg_end"][0])
     << " at end (above 2: other jobs shared the 2 cores).\n";
  md << "- OpenCL device: " << d["name"].get<std::string>() << " (" << d["platform"].get<std::string>() << ", "
     << d["version"].get<std::string>() << ", " << d["compute_units"] << " compute units).\n";
  md << "- Settings: pad " << kPad << ", deapodise on (library default), one untimed warm-up frame per configuration; "
        "all figures are medians of steady_clock or profiling-event times. Shared machines jitter 1.5-2x between runs: "
        "compare numbers from the same run only.\n";
  md << "- Regenerate: `bench/run_bench.sh` (or `build-bench/bench/fwvr-bench --json-out bench/results/fvr_stages.json`).\n";
  for (const auto& s : r["skipped"]) md << "- Skipped " << s["volume"].get<std::string>() << ": " << s["reason"].get<std::string>() << ".\n";
  for (const auto& v : r["volumes"]) report_volume(md, v);
  md << "\nHow the slice comparison is measured: the spectrum is mapped once (zero-copy on PoCL) and both paths "
        "read the same bytes; per view, each path does one untimed run and then the best of 3 timed runs (hot threads "
        "and caches, as in a render loop), the order OpenCL/C++ alternating from view to view; medians are over the "
        "views. Without this, the side that woke its threads last paid a scheduler slice (5-10 ms) and the ratio "
        "flipped between 0.1x and 2x from run to run. The C++ loop uses a static OpenMP schedule, so when another job "
        "preempts one of its two threads it waits a whole slice; PoCL hands out work-groups dynamically and degrades "
        "less. The frame table above is single runs (what a user sees), so its slice column is noisier.\n";
  md << "\nReading the slice roofline: the gathered bytes mostly hit L1/L2 (neighbouring points share taps), so "
        "GB/s there is load throughput and may exceed DRAM triad; the flop count (4 per tap) is the better roof for "
        "the wide kernels.\n";
  if (r.contains("all_devices")) report_all_devices(md, r["all_devices"]);
  return md.str();
}

// ---------------------------------------------------------------- main

json run(const Options& o) {
  MachineLimits lim;
  json r = result_header("fvr_stages", 2, o.command, o.quick, o.json_out);
  r["limits"] = limits_json(lim);
  r["targets"] = {{"frame_ms", kTargetFrameMs}, {"preprocess_ms", kTargetPreprocessMs}, {"slice_ratio", kTargetSliceRatio}};
  r["settings"] = {{"pad", kPad}, {"views", o.views}, {"deapodize", SpectrumOptions{}.deapodize},
                   {"prefilter", SpectrumOptions{}.prefilter}, {"warmup_frames", 1}};
  Device device = Device::open(o.device);
  r["device"] = device_facts(device.info());
  std::cerr << "fwvr-bench: " << r["machine"]["cpu_model"].get<std::string>() << ", " << r["machine"]["logical_cores"]
            << " cores; device " << device.info().name << " (" << device.info().platform << ", " << device.info().version << ")\n";
  r["skipped"] = json::array();
  r["volumes"] = json::array();
  auto volumes = load_volumes(o, r["skipped"]);
  for (auto& vc : volumes) r["volumes"].push_back(bench_volume(device, vc, o, lim));
  if (o.all_devices) r["all_devices"] = bench_all_devices(volumes, o);
  r["machine"]["loadavg_end"] = load_average();
  return r;
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-bench: FVR per-stage timings and the OpenCL-vs-C++ slice comparison (issue 2)"};
  std::optional<int> views;
  std::string kernels, json_out, report;
  bool no_clfft = false;
  app.add_flag("--quick", o.quick, "CI smoke: CThead 128^3-class only, 5 views, bspline3 + es4, FFTW only");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--views", views, "views per configuration (default 30; --quick 5)")->check(CLI::Range(1, 100000));
  app.add_option("--json-out", json_out, "JSON result (default bench/results/fvr_stages.json; --quick: fvr_stages_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  app.add_option("--data", o.data, "directory holding " + std::string(kCtheadFile) + " (or the .nhdr itself)");
  app.add_option("--kernels", kernels, "comma-separated interpolation kernels to run (default: all; --quick: bspline3,es4)");
  app.add_flag("--no-clfft", no_clfft, "skip the clFFT backend run");
  app.add_flag("--all-devices", o.all_devices,
               "also run the per-frame benchmark (bspline3, es4) on every OpenCL device found and tabulate them by name");
  app.add_option("--slice-repeats", o.slice_repeats, "timed runs per view and path in the slice comparison, best kept (default 3)")
      ->check(CLI::Range(1, 100));
  app.add_option("--prep-repeats", o.prep_repeats, "preprocessing builds per kernel (default 3)")->check(CLI::Range(1, 100));
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  o.command = joined_command(argc, argv);
  o.views = views.value_or(o.quick ? 5 : 30);
  o.clfft = !no_clfft && !o.quick;  // clFFT bakes plans for seconds when PoCL's cache is cold
  if (o.quick) o.prep_repeats = 1, o.load_repeats = 1;
  o.json_out = json_out.empty() ? default_result_path("fvr_stages", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  std::stringstream ks(kernels);
  for (std::string k; std::getline(ks, k, ',');)
    if (!k.empty()) o.kernels.push_back(k);

  auto t0 = Clock::now();
  json r = run(o);
  r["wall_s"] = ms_since(t0) / 1000.0;
  publish_result("fwvr-bench", r, o.json_out, o.report, "fvr-stages", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-bench", fwvr::bench::main_impl, argc, argv); }
