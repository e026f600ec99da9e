// fwvr serve: the server half of client–server progressive rendering. Loads the
// volume, builds the spectrum (and loads a stack), prints "listening on HOST:PORT" once
// bound, logs one line per connection event on stdout, and stops cleanly (exit 0) on
// SIGINT / SIGTERM.
#include <signal.h>

#include <atomic>
#include <iostream>
#include <memory>
#include <optional>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/stream.hpp"

namespace fwvr::cli {
namespace {

struct ServeCommand {
  VolumeOptions volume;
  RenderSettings settings;
  int port = -1;
  std::string bind = "127.0.0.1";
  std::string stack;
  double bandwidth_mbit = 0, latency_ms = 0;
  int max_clients = 16;
  double idle_timeout_s = 60;
  int quant_block = stream::kDefaultQuantBlock;
  int max_image_side = 2048;
  double plan_cache_mib = 256;  // FwvrRenderer::set_cache_budget
};

// The server the signal handler stops (FrameServer::stop is async-signal-safe).
std::atomic<StreamServer*> g_server{nullptr};
extern "C" void stop_on_signal(int) {
  if (StreamServer* s = g_server.load()) s->stop();
}

int run_serve(const ServeCommand& c) {
  if (c.port < 0 || c.port > 65535)
    fail(ErrorKind::Usage, "--port " + std::to_string(c.port) + ": must be 0..65535 (0 = any free port)");
  if (!(c.bandwidth_mbit >= 0) || !(c.latency_ms >= 0))
    fail(ErrorKind::Usage, "--bandwidth/--latency: must be non-negative");
  if (c.max_clients < 1)
    fail(ErrorKind::Usage, "--max-clients " + std::to_string(c.max_clients) + ": must be at least 1");
  if (c.max_image_side < 1 || c.max_image_side > kMaxImageSide)
    fail(ErrorKind::Usage, "--max-image " + std::to_string(c.max_image_side) + ": must be 1.." +
                               std::to_string(kMaxImageSide) + " (pixels per side)");
  check_plan_cache(c.plan_cache_mib);
  VolumeOptions volume = c.volume;  // a stack's index axes must be the world axes (as precompute made it)
  volume.axis_align = !c.stack.empty();
  FwvrSession session(volume, c.settings);
  auto& [spectrum, wavelet, fft, device, loaded, accuracy, renderer] = session;
  renderer.set_cache_budget(std::size_t(c.plan_cache_mib * 1024 * 1024));
  std::optional<ViewStack> stack;
  if (!c.stack.empty()) stack.emplace(ViewStack::load(renderer, loaded.volume, c.stack));

  StreamServerOptions o;
  o.bind = c.bind;
  o.port = c.port;
  o.bandwidth_mbit = c.bandwidth_mbit;
  o.latency_ms = c.latency_ms;
  o.max_clients = c.max_clients;
  o.idle_timeout_s = c.idle_timeout_s;
  o.geometry = c.settings.geometry(renderer.default_geometry());
  o.quant_block = c.quant_block;
  o.max_image_side = c.max_image_side;
  o.log = [](const std::string& line) { std::cout << line << std::endl; };
  StreamServer server(renderer, stack ? &*stack : nullptr, o);
  g_server = &server;
  struct sigaction sa {};
  sa.sa_handler = stop_on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const ImageGeometry g = o.geometry;
  std::cout << "listening on " << c.bind << ":" << server.port() << std::endl;
  std::cout << "serving " << loaded.volume.source << ": " << renderer.wavelet() << ", M = " << renderer.levels()
            << ", default image " << g.width << "x" << g.height << " at " << g.pixel << ", slice grid "
            << renderer.slice_size(g) << (stack ? ", stack " + c.stack : std::string()) << std::endl;
  server.run();
  g_server = nullptr;
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  std::cout << "stopped" << std::endl;
  return 0;
}

}  // namespace

void add_serve_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("serve", "serve progressive FWVR coefficient streams over TCP (see fwvr client)");
  auto c = std::make_shared<ServeCommand>();
  c->volume.add(*cmd);
  cmd->add_option("--port", c->port, "TCP port (0: any free port, printed)")->required();
  cmd->add_option("--bind", c->bind, "address to listen on")->capture_default_str();
  cmd->add_option("--stack", c->stack, "a .fwvs stack for interactive requests (C^M interpolated, Algorithm 3)");
  cmd->add_option("--bandwidth", c->bandwidth_mbit, "link model: Mbit/s per connection (0 = unlimited)")
      ->capture_default_str();
  cmd->add_option("--latency", c->latency_ms, "link model: one-way latency in ms")->capture_default_str();
  cmd->add_option("--max-clients", c->max_clients, "connections served at once (more are closed at once)")
      ->capture_default_str();
  cmd->add_option("--idle-timeout", c->idle_timeout_s, "close a connection silent for this many seconds")
      ->capture_default_str();
  cmd->add_option("--quant-block", c->quant_block,
                  "int16 payloads: B x B coefficients per scale (0: one scale per half-plane row)")
      ->capture_default_str();
  cmd->add_option("--max-image", c->max_image_side, "refuse requests for images larger than this per side")
      ->capture_default_str();
  add_plan_cache_option(*cmd, c->plan_cache_mib);
  c->settings.add_session(*cmd);
  cmd->callback([&run, c] { run = [c] { return run_serve(*c); }; });
}

}  // namespace fwvr::cli
