// fwvr-stream-bench (issue 7): client–server progressive rendering of the CThead over a
// throttled loopback link (default 10 Mbit/s, 20 ms one-way latency, the link model of
// host/net/): time to the first image and to full resolution, and bytes per level, for
// float32 and int16 coefficient payloads, against sending the final image uncompressed
// (W × H float32 through the same link). Also the int16 scale blocking (8 × 8 vs one
// scale per row): bytes and error of the final image. Writes bench/results/stream.json
// and the "stream" section of bench/results/REPORT.md.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include "bench_support.hpp"
#include "fwvr/error.hpp"
#include "fwvr/fwvr.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/stream.hpp"
#include "net/client.hpp"
#include "net/server.hpp"

namespace fwvr::bench {
namespace {

using json = nlohmann::json;
using namespace fwvr::stream;

constexpr const char* kCtheadFile = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr";

struct Options {
  bool quick = false;
  std::string device, data = FWVR_DATA_DIR, json_out, report, command;
  double bandwidth_mbit = 10, latency_ms = 20;
  double theta = 90, phi = 166;
  int repeats = 3;
};

std::optional<std::string> find_cthead(const std::string& data) {
  std::filesystem::path p(data);
  if (std::filesystem::is_regular_file(p)) return p.string();
  p /= kCtheadFile;
  if (std::filesystem::is_regular_file(p)) return p.string();
  return std::nullopt;
}

std::string fmt(double v, int prec = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

// A server thread for the duration of a measurement.
template <typename Server>
struct Running {
  Server& server;
  std::thread thread;
  explicit Running(Server& s) : server(s), thread([&s] { s.run(); }) {}
  ~Running() {
    server.stop();
    thread.join();
  }
};

// One streamed request: per level, when its chunk had arrived and when its image was ready.
json stream_once(StreamClient& client, Device& device, const Request& request, Image* final_image) {
  json levels = json::array();
  Image last;
  StreamHeader h = client.fetch(request, device, [&](const StreamLevel& l) {
    levels.push_back({{"level", l.level}, {"arrived_ms", l.ms_since_request}, {"shown_ms", l.ms_since_request + l.reconstruct_ms},
                      {"reconstruct_ms", l.reconstruct_ms}, {"bytes_so_far", l.bytes_so_far}, {"chunk_bytes", l.chunk_bytes}});
    last = l.image;
  });
  if (final_image) *final_image = last;
  std::size_t total = 0;
  for (const auto& m : client.last_messages()) total += m.size() + 4;
  return {{"levels", levels}, {"total_bytes", total}, {"slice_size", h.slice_size}, {"width", h.geometry.width}, {"height", h.geometry.height}};
}

// Medians over repeats of each level's times (the level structure is the same every run).
json summarise(const std::vector<json>& runs) {
  json out = runs.front();
  for (std::size_t i = 0; i < out["levels"].size(); ++i)
    for (const char* key : {"arrived_ms", "shown_ms", "reconstruct_ms"}) {
      std::vector<double> v;
      for (const auto& r : runs) v.push_back(r["levels"][i][key]);
      out["levels"][i][key] = stats_of(v).median;
      out["levels"][i][std::string(key) + "_min"] = stats_of(v).min;
    }
  out["repeats"] = runs.size();
  out["first_image_ms"] = out["levels"].front()["shown_ms"];
  out["full_resolution_ms"] = out["levels"].back()["shown_ms"];
  return out;
}

json bench_volume(Device& server_device, Device& client_device, const Volume& volume, int levels, const Options& o) {
  FwvrRenderer renderer(server_device, volume, {}, {"bspline4", levels});
  const ImageGeometry g = renderer.default_geometry();
  const View view = View::degrees(o.theta, o.phi);
  json r = {{"levels", levels}, {"wavelet", renderer.wavelet()}, {"width", g.width}, {"height", g.height}, {"pixel", g.pixel},
            {"slice_size", renderer.slice_size(g)}, {"view_deg", {o.theta, o.phi}}};
  // Reference and server-side costs without the network.
  auto t0 = Clock::now();
  renderer.start(view, g);
  Image exact = renderer.image(0);
  r["local_render_ms"] = ms_since(t0);
  StreamSource probe(renderer);
  t0 = Clock::now();
  probe.answer({1, view, Mode::at_rest, Element::float32});
  r["server_answer_ms"] = ms_since(t0);  // slice + FWD + readback + encoding of all chunks

  // int16 scale blocking, measured offline: bytes and error of the level-0 image.
  double exact_norm = 0;
  for (float v : exact.pixels) exact_norm += double(v) * v;
  exact_norm = std::sqrt(exact_norm);
  json blocking = json::array();
  for (int block : {4, 8, 16, 0}) {
    StreamSource s(renderer, nullptr, block);
    auto messages = s.answer({2, view, Mode::at_rest, Element::int16});
    std::size_t bytes = 0;
    for (auto& m : messages) bytes += m.size() + 4;
    StreamHeader h = decode_header(messages.front());
    StreamReconstructor rec(client_device, h);
    for (std::size_t i = 1; i + 1 < messages.size(); ++i) rec.add(decode_chunk(messages[i], h));
    Image img = rec.image();
    blocking.push_back({{"quant_block", block}, {"scheme", block == 0 ? "per row" : std::to_string(block) + "x" + std::to_string(block)},
                        {"total_bytes", bytes}, {"rel_l2_vs_float32", rel_l2(img, exact)}, {"grey_linf", grey_stats(img, exact).grey_linf},
                        {"bound_l2", rec.int16_error_bound()}, {"l2_error", rel_l2(img, exact) * exact_norm}});
  }
  r["int16_blocking"] = blocking;

  // Streams through the throttled link.
  StreamServerOptions so;
  so.bandwidth_mbit = o.bandwidth_mbit;
  so.latency_ms = o.latency_ms;
  so.log = [](const std::string&) {};
  {
    StreamServer server(renderer, nullptr, so);
    Running<StreamServer> running(server);
    StreamClient client("127.0.0.1", server.port());
    std::uint32_t id = 10;
    for (Element e : {Element::float32, Element::int16}) {
      std::vector<json> runs;
      Image last;
      for (int k = 0; k < o.repeats; ++k) runs.push_back(stream_once(client, client_device, {id++, view, Mode::at_rest, e}, &last));
      json s = summarise(runs);
      s["rel_l2_final_vs_local"] = rel_l2(last, exact);
      r[element_name(e)] = s;
      std::cerr << "  " << element_name(e) << ": first image " << fmt(s["first_image_ms"]) << " ms, full " << fmt(s["full_resolution_ms"])
                << " ms, " << s["total_bytes"] << " bytes\n";
    }
  }
  // Baseline: the server renders the final image and sends W × H float32 through the same link.
  {
    net::LinkModel link{o.bandwidth_mbit * 1e6, o.latency_ms};
    net::FrameServer server("127.0.0.1", 0, {}, link, [&](net::Connection& c, std::vector<std::uint8_t>&&) {
      Image img = renderer.render(view, g, 0);
      std::vector<std::uint8_t> bytes(img.pixels.size() * sizeof(float));
      std::memcpy(bytes.data(), img.pixels.data(), bytes.size());
      c.send(std::move(bytes));
    }, {}, [](const std::string&) {});
    Running<net::FrameServer> running(server);
    net::FrameClient client("127.0.0.1", server.port());
    std::vector<double> times;
    std::size_t bytes = 0;
    for (int k = 0; k < o.repeats; ++k) {
      auto t1 = Clock::now();
      client.send({1});
      std::vector<std::uint8_t> m;
      if (!client.receive(m, 60)) fail(ErrorKind::Other, "baseline: no image within 60 s");
      times.push_back(ms_since(t1));
      bytes = m.size() + 4;
    }
    r["uncompressed_image"] = {{"bytes", bytes}, {"ms", stats_of(times).median}, {"ms_min", stats_of(times).min},
                               {"link_only_ms", o.latency_ms + double(bytes) * 8.0 / (o.bandwidth_mbit * 1e6) * 1e3}};
    std::cerr << "  uncompressed image: " << fmt(stats_of(times).median) << " ms, " << bytes << " bytes\n";
  }
  return r;
}

std::string render_markdown(const json& r) {
  std::ostringstream md;
  md << "## Client–server progressive streaming (issue 7)\n\n";
  md << "Generated by `fwvr-stream-bench` on " << r["generated"].get<std::string>() << " (" << r["machine"]["cpu_model"].get<std::string>()
     << ", device " << r["device"]["name"].get<std::string>() << "). The server (`StreamServer`) and the client (`StreamClient`, "
     << "its own OpenCL context) run in one process over loopback TCP, throttled by the link model to "
     << fmt(r["link"]["bandwidth_mbit"]) << " Mbit/s and " << fmt(r["link"]["latency_ms"]) << " ms one-way latency. Times are from the "
     << "request to the image being ready on the client (chunk arrival + FWR + inverse FFT), medians of " << r["repeats"] << " runs.\n\n";
  for (const auto& s : r["skipped"]) md << "Skipped " << s["volume"].get<std::string>() << ": " << s["reason"].get<std::string>() << ".\n\n";
  for (const auto& v : r["volumes"]) {
    md << "### " << v["name"].get<std::string>() << " (M = " << v["levels"] << ", " << v["wavelet"].get<std::string>() << ", image "
       << v["width"] << "x" << v["height"] << ", slice grid " << v["slice_size"] << ", view θ " << v["view_deg"][0] << "° φ "
       << v["view_deg"][1] << "°)\n\n";
    md << "| payload | level | chunk bytes | bytes so far | arrived ms | image ready ms |\n|---|---|---|---|---|---|\n";
    for (const char* e : {"float32", "int16"})
      for (const auto& l : v[e]["levels"])
        md << "| " << e << " | " << l["level"] << " | " << l["chunk_bytes"] << " | " << l["bytes_so_far"] << " | " << fmt(l["arrived_ms"])
           << " | " << fmt(l["shown_ms"]) << " |\n";
    const auto& u = v["uncompressed_image"];
    md << "\n| what | bytes | first image ms | full resolution ms |\n|---|---|---|---|\n";
    for (const char* e : {"float32", "int16"})
      md << "| coefficient stream, " << e << " | " << v[e]["total_bytes"] << " | " << fmt(v[e]["first_image_ms"]) << " | "
         << fmt(v[e]["full_resolution_ms"]) << " |\n";
    md << "| final image, W×H float32 | " << u["bytes"] << " | " << fmt(u["ms"]) << " | " << fmt(u["ms"]) << " |\n\n";
    md << "Link time alone for the uncompressed image: " << fmt(u["link_only_ms"]) << " ms. Server work per at-rest answer (slice, FWD, "
       << "read-back, encoding): " << fmt(v["server_answer_ms"]) << " ms; local full render: " << fmt(v["local_render_ms"])
       << " ms. Final streamed image vs the local level-0 image: float32 rel L2 " << v["float32"]["rel_l2_final_vs_local"].get<double>()
       << ", int16 " << v["int16"]["rel_l2_final_vs_local"].get<double>() << ".\n\n";
    md << "int16 scale blocking (whole at-rest stream, level-0 image vs the float32 one):\n\n"
       << "| scales | bytes | rel L2 | grey L∞ | ‖Δ‖₂ | a-priori bound ‖Δ‖₂ |\n|---|---|---|---|---|---|\n";
    for (const auto& b : v["int16_blocking"])
      md << "| " << b["scheme"].get<std::string>() << " | " << b["total_bytes"] << " | " << b["rel_l2_vs_float32"].get<double>() << " | "
         << fmt(b["grey_linf"], 3) << " | " << b["l2_error"].get<double>() << " | " << b["bound_l2"].get<double>() << " |\n";
    md << "\n";
  }
  for (const auto& v : r["volumes"]) {
    const double u = v["uncompressed_image"]["ms"], f = v["float32"]["first_image_ms"];
    const json* best = nullptr;
    for (const auto& b : v["int16_blocking"])
      if (!best || b["rel_l2_vs_float32"].get<double>() * b["total_bytes"].get<double>() <
                       (*best)["rel_l2_vs_float32"].get<double>() * (*best)["total_bytes"].get<double>())
        best = &b;
    md << "Reading (" << v["name"].get<std::string>() << "): the first image (C^M, " << v["float32"]["levels"][0]["chunk_bytes"]
       << " bytes) is ready after " << fmt(f) << " ms, " << fmt(u / f) << "× sooner than the uncompressed final image (" << fmt(u)
       << " ms); full resolution takes " << fmt(v["float32"]["full_resolution_ms"].get<double>() / u, 2) << "× the uncompressed "
       << "image's time with float32 coefficients (the slice grid is larger than the image; only the Hermitian half of each array "
       << "is sent) and " << fmt(v["int16"]["full_resolution_ms"].get<double>() / u, 2) << "× with int16. Lowest error × bytes "
       << "among the int16 scale layouts: " << (*best)["scheme"].get<std::string>() << " (the default is one scale per row).\n\n";
  }
  md << "- Regenerate: `build-bench/bench/fwvr-stream-bench`; CI smoke: `fwvr-stream-bench --quick` (128³-class CThead, one run).\n";
  return md.str();
}

json run(const Options& o) {
  json r = result_header("fwvr_stream", 7, o.command, o.quick, o.json_out);
  Device server_device = Device::open(o.device), client_device = Device::open(o.device);
  r["device"] = {{"name", server_device.info().name}, {"platform", server_device.info().platform}, {"type", server_device.info().type}};
  r["link"] = {{"bandwidth_mbit", o.bandwidth_mbit}, {"latency_ms", o.latency_ms}};
  r["repeats"] = o.repeats;
  r["skipped"] = json::array();
  r["volumes"] = json::array();
  auto path = find_cthead(o.data);
  if (!path) {
    r["skipped"].push_back({{"volume", "cthead"}, {"reason", "not found: " + (std::filesystem::path(o.data) / kCtheadFile).string()}});
    std::cerr << "fwvr-stream-bench: CThead not found under " << o.data << ": skipped\n";
    return r;
  }
  Volume full = load_volume_file(*path);
  if (o.quick) {
    std::cerr << "fwvr-stream-bench: cthead-128x128x56\n";
    json v = bench_volume(server_device, client_device, downsample2(full), 2, o);
    v["name"] = "cthead-128x128x56";
    r["volumes"].push_back(v);
  } else {
    std::cerr << "fwvr-stream-bench: cthead-256x256x113\n";
    json v = bench_volume(server_device, client_device, full, 3, o);
    v["name"] = "cthead-256x256x113";
    r["volumes"].push_back(v);
  }
  r["machine"]["loadavg_end"] = load_average();
  return r;
}

int main_impl(int argc, char** argv) {
  Options o;
  CLI::App app{"fwvr-stream-bench: progressive coefficient streaming over a throttled link vs the uncompressed image (issue 7)"};
  std::string json_out, report;
  std::optional<int> repeats;
  app.add_flag("--quick", o.quick, "CI smoke: the 128^3-class CThead, one run");
  app.add_option("--device", o.device, "OpenCL device: index or name substring (default: FWVR_DEVICE, else 0)");
  app.add_option("--data", o.data, "directory holding " + std::string(kCtheadFile) + " (or the .nhdr itself)");
  app.add_option("--bandwidth", o.bandwidth_mbit, "link bandwidth in Mbit/s")->capture_default_str();
  app.add_option("--latency", o.latency_ms, "one-way link latency in ms")->capture_default_str();
  app.add_option("--theta", o.theta, "view θ in degrees")->capture_default_str();
  app.add_option("--phi", o.phi, "view φ in degrees")->capture_default_str();
  app.add_option("--repeats", repeats, "streams per payload type, medians reported (default 3; --quick: 1)")->check(CLI::Range(1, 50));
  app.add_option("--json-out", json_out, "JSON result (default bench/results/stream.json; --quick: stream_quick.json)");
  app.add_option("--report", report, "markdown report to update, or 'none' (default bench/results/REPORT.md; --quick: none)");
  if (int rc = 0; !parse_cli(app, argc, argv, rc)) return rc;
  if (!(o.bandwidth_mbit > 0) || !(o.latency_ms >= 0)) fail(ErrorKind::Usage, "--bandwidth must be positive, --latency non-negative");
  o.repeats = repeats.value_or(o.quick ? 1 : 3);
  o.command = joined_command(argc, argv);
  o.json_out = json_out.empty() ? default_result_path("stream", o.quick) : json_out;
  o.report = report.empty() ? default_report_path(o.quick) : report;
  auto t0 = Clock::now();
  json r = run(o);
  r["wall_s"] = ms_since(t0) / 1000.0;
  publish_result("fwvr-stream-bench", r, o.json_out, o.report, "stream", render_markdown(r));
  return 0;
}

}  // namespace
}  // namespace fwvr::bench

int main(int argc, char** argv) { return fwvr::bench::guarded_main("fwvr-stream-bench", fwvr::bench::main_impl, argc, argv); }
