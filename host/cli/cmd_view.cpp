// fwvr view: the browser viewer. The same session as `fwvr serve` (volume, spectrum, FWVR
// renderer, stack), answering one page's WebSocket requests with rendered frames: interpolated
// from the stack while the mouse drags, refined level by level at rest. Prints
// "open http://HOST:PORT/" once bound; SIGINT / SIGTERM stop it (exit 0).
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

#include "cli/cli_common.hpp"
#include "cli/cmd_interp.hpp"
#include "cli/commands.hpp"
#include "cli/view_http.hpp"
#include "cli/view_session.hpp"
#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"

namespace fwvr::cli {

std::string_view viewer_page();  // generated from host/cli/viewer.html (cmake/EmbedPage.cmake)

namespace {

struct ViewCommand {
  VolumeOptions volume;
  RenderSettings settings;
  InterpSettings view_interp;
  int port = 8765;
  std::string bind = "127.0.0.1";
  bool no_stack = false;
  int max_clients = 16;
  double latency_ms = 0;  // a browser holds a few idle HTTP connections besides its WebSocket
};

std::string hello_json(const FwvrSession& session, const ViewStack* stack, const ImageGeometry& g,
                       const std::string& scheme) {
  nlohmann::json j = {{"type", "hello"},
                      {"volume", session.loaded.volume.source},
                      {"levels", session.renderer.levels()},
                      {"wavelet", session.renderer.wavelet()},
                      {"kernel", spectrum_kernel_name(session.spectrum.kernel)},
                      {"tolerance", session.accuracy.tolerance},
                      {"width", g.width},
                      {"height", g.height},
                      {"pixel", g.pixel},
                      {"stack", stack != nullptr},
                      {"scheme", scheme}};
  if (stack) {
    j["dtheta"] = stack->info().dtheta() * 180 / 3.14159265358979323846;
    j["dphi"] = stack->info().dphi() * 180 / 3.14159265358979323846;
  }
  return j.dump();
}

int run_view(ViewCommand& c) {
  if (c.port < 0 || c.port > 65535)
    fail(ErrorKind::Usage, "--port " + std::to_string(c.port) + ": must be 0..65535 (0 = any free port)");
  if (!(c.latency_ms >= 0 && c.latency_ms <= 10000))
    fail(ErrorKind::Usage, "--latency " + std::to_string(c.latency_ms) + ": must be 0..10000 ms");
  if (c.max_clients < 1)
    fail(ErrorKind::Usage, "--max-clients " + std::to_string(c.max_clients) + ": must be at least 1");
  parse_view_scheme(c.view_interp.scheme);  // a bad --view-interp before anything is loaded
  // Interpolated frames come from a stack on a (θ, φ) grid in index space and refined frames
  // from the world view: with the volume re-stored along the world axes (an exact voxel
  // reorder; oblique directions are refused) both are in one frame, and θ, φ are world angles.
  VolumeOptions aligned = c.volume;
  aligned.axis_align = true;
  FwvrSession session(aligned, c.settings);
  ImageGeometry g = c.settings.geometry(session.renderer.default_geometry());
  std::optional<ViewStack> stack;
  if (!c.no_stack)
    stack.emplace(load_or_build_stack(c.view_interp, c.settings, session.renderer, session.loaded.volume, g));

  // The first frame of each path builds its OpenCL kernels (seconds on PoCL): pay that now, not
  // during the first drag or the first refinement.
  if (stack)
    for (const char* scheme : {"bilinear", "cubic", "aligned"})
      stack->render(View::degrees(90, 0), true, parse_view_scheme(scheme));
  session.renderer.start(View::degrees(90, 0), g);
  for (int k = session.renderer.levels(); k >= 0; --k) session.renderer.image(k, k > 0);
  SharedRenderer shared{session.renderer, stack ? &*stack : nullptr, g,
                        hello_json(session, stack ? &*stack : nullptr, g, c.view_interp.scheme)};
  ViewHttpOptions o;
  o.bind = c.bind;
  o.port = c.port;
  o.page = std::string(viewer_page());
  o.max_clients = c.max_clients;
  o.latency_ms = c.latency_ms;
  o.log = [](const std::string& line) { std::cout << line << std::endl; };
  ViewHttpServer server(o, [&shared](std::uint64_t id) { return std::make_unique<ViewerHandler>(shared, id); });
  const bool v6 = c.bind.find(':') != std::string::npos;
  std::cout << "serving " << session.loaded.volume.source << ": " << session.renderer.wavelet()
            << ", M = " << session.renderer.levels() << ", image " << g.width << "x" << g.height << " at " << g.pixel
            << (stack ? ", stack of " + std::to_string(stack->info().nodes) + " views" : std::string(", no stack"))
            << std::endl;
  std::cout << "open http://" << (v6 ? "[" + c.bind + "]" : c.bind) << ":" << server.port() << "/" << std::endl;
  server.run();
  std::cout << "stopped" << std::endl;
  return 0;
}

}  // namespace

void add_view_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand("view", "serve a browser viewer: drag to rotate (interpolated), refines at rest");
  auto c = std::make_shared<ViewCommand>();
  c->volume.add(*cmd);
  cmd->add_option("--port", c->port, "TCP port (0: any free port, printed)")->capture_default_str();
  cmd->add_option("--bind", c->bind, "address to listen on (loopback by default)")->capture_default_str();
  c->view_interp.add(*cmd);
  cmd->add_flag("--no-stack", c->no_stack, "no stack: moving frames are direct FWVR at level M");
  cmd->add_option("--max-clients", c->max_clients, "connections served at once")->capture_default_str();
  cmd->add_option("--latency", c->latency_ms, "link model: ms each frame waits before it is sent (one in flight)")
      ->capture_default_str();
  c->settings.add_session(*cmd);
  cmd->callback([&run, c] { run = [c] { return run_view(*c); }; });
}

}  // namespace fwvr::cli
