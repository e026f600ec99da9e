// stream: client-server progressive rendering of the CThead over a throttled loopback
// link (10 Mbit/s, 20 ms one-way latency): time to the first image and to full resolution and
// bytes per level, for float32 and int16 coefficients, against sending the final image
// uncompressed (W x H float32 through the same link); and the int16 scale blocking.
#include <cstring>
#include <thread>

#include "fwvr/experimental/frame_link.hpp"
#include "harness.hpp"

namespace fwvr::bench {
namespace {

using namespace fwvr::stream;
constexpr double kBandwidthMbit = 10, kLatencyMs = 20;

std::size_t wire_bytes(const std::vector<Bytes>& messages) {
  std::size_t n = 0;
  for (const auto& m : messages) n += m.size() + 4;  // + the length prefix
  return n;
}

// One streamed request: per level, when its chunk had arrived and when its image was ready.
json stream_once(StreamClient& client, Device& device, const Request& request, Image& last) {
  json levels = json::array();
  StreamHeader h = client.fetch(request, device, [&](const StreamLevel& l) {
    json lv = {{"level", l.level}, {"arrived_ms", l.ms_since_request}, {"reconstruct_ms", l.reconstruct_ms}};
    lv.update({{"shown_ms", l.ms_since_request + l.reconstruct_ms}, {"bytes_so_far", l.bytes_so_far}});
    lv["chunk_bytes"] = l.chunk_bytes;
    levels.push_back(lv);
    last = l.image;
  });
  return {{"levels", levels}, {"total_bytes", wire_bytes(client.last_messages())}, {"slice_size", h.slice_size}};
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
  out.update({{"repeats", runs.size()}, {"first_image_ms", out["levels"].front()["shown_ms"]}});
  out["full_resolution_ms"] = out["levels"].back()["shown_ms"];
  return out;
}

json bench_volume(Context& ctx, Device& client_device, const Volume& volume, int levels, int repeats) {
  FwvrRenderer renderer(ctx.device, volume, {}, {"bspline4", levels});
  const ImageGeometry g = renderer.default_geometry();
  const View view = View::degrees(90, 166);
  json r = g;
  r.update({{"levels", levels}, {"wavelet", renderer.wavelet()}, {"slice_size", renderer.slice_size(g)}});
  r["view_deg"] = view;
  auto t0 = Clock::now();
  const Image exact = renderer.render(view, g, 0);
  r["local_render_ms"] = ms_since(t0);
  StreamSource probe(renderer);
  t0 = Clock::now();
  probe.answer({1, view, Mode::at_rest, Element::float32});
  r["server_answer_ms"] = ms_since(t0);  // slice + FWD + readback + encoding of all chunks

  // int16 scale blocking, offline: bytes and error of the level-0 image, and the a-priori bound.
  double norm = 0;
  for (float v : exact.pixels) norm += double(v) * v;
  r["int16_blocking"] = json::array();
  for (int block : {4, 8, 16, 0}) {
    auto messages = StreamSource(renderer, nullptr, block).answer({2, view, Mode::at_rest, Element::int16});
    StreamHeader h = decode_header(messages.front());
    StreamReconstructor rec(client_device, h);
    for (std::size_t i = 1; i + 1 < messages.size(); ++i) rec.add(decode_chunk(messages[i], h));
    const Image img = rec.image();
    json b = {{"quant_block", block}, {"total_bytes", wire_bytes(messages)}, {"bound_l2", rec.int16_error_bound()}};
    b["scheme"] = block == 0 ? "per row" : std::to_string(block) + "x" + std::to_string(block);
    b.update({{"rel_l2_vs_float32", rel_l2(img, exact)}, {"grey_linf", grey_stats(img, exact).grey_linf}});
    b["l2_error"] = rel_l2(img, exact) * std::sqrt(norm);
    r["int16_blocking"].push_back(b);
  }
  StreamServerOptions so;
  so.bandwidth_mbit = kBandwidthMbit, so.latency_ms = kLatencyMs, so.log = [](const std::string&) {};
  {
    StreamServer server(renderer, nullptr, so);
    std::jthread thread([&server] { server.run(); });
    struct Stop {  // destroyed before the thread joins, also on an exception
      StreamServer& server;
      ~Stop() { server.stop(); }
    } stop{server};
    StreamClient client("127.0.0.1", server.port());
    std::uint32_t id = 10;
    for (Element e : {Element::float32, Element::int16}) {
      std::vector<json> runs;
      Image last;
      for (int k = 0; k < repeats; ++k)
        runs.push_back(stream_once(client, client_device, {id++, view, Mode::at_rest, e}, last));
      r[element_name(e)] = summarise(runs);
      r[element_name(e)]["rel_l2_final_vs_local"] = rel_l2(last, exact);
    }
  }
  // Baseline: the server renders the final image and sends W x H float32 through the same link.
  experimental::FrameLink link(kBandwidthMbit * 1e6, kLatencyMs, [&] {
    Image img = renderer.render(view, g, 0);
    Bytes bytes(img.pixels.size() * sizeof(float));
    std::memcpy(bytes.data(), img.pixels.data(), bytes.size());
    return bytes;
  });
  std::vector<double> times;
  std::size_t bytes = 0;
  for (int k = 0; k < repeats; ++k) {
    auto t1 = Clock::now();
    bytes = link.round_trip(60);
    times.push_back(ms_since(t1));
  }
  json& u = r["uncompressed_image"];
  u = {{"bytes", bytes}, {"ms", stats_of(times).median}, {"ms_min", stats_of(times).min}};
  u["link_only_ms"] = kLatencyMs + double(bytes) * 8.0 / (kBandwidthMbit * 1e6) * 1e3;
  return r;
}

}  // namespace

json study_stream(Context& ctx) {
  const int repeats = ctx.quick() ? 1 : 3;
  json r = {{"repeats", repeats}, {"skipped", json::array()}, {"volumes", json::array()}};
  r["link"] = {{"bandwidth_mbit", kBandwidthMbit}, {"latency_ms", kLatencyMs}};
  if (ctx.lacks_cthead(r)) return r;
  Device client_device = Device::open(ctx.opt.device);  // the client has its own OpenCL context
  const bool q = ctx.quick();
  json v = bench_volume(ctx, client_device, q ? *ctx.cthead_half() : *ctx.cthead(), q ? 2 : 3, repeats);
  v["name"] = q ? "cthead-128x128x56" : "cthead-256x256x113";
  r["volumes"].push_back(v);
  return r;
}

}  // namespace fwvr::bench
