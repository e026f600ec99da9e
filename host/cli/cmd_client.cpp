// fwvr client: the client half of progressive streaming. Requests one view from `fwvr serve`,
// reconstructs every level on its own OpenCL device as the coefficients arrive, writes
// PREFIX_level{K}.npy/.png as each level lands and PREFIX_log.json at the end.
// Exit codes: 1 when the server cannot be reached or goes silent (no OpenCL or data
// fault: "anything else" in docs/contract.md), 3 for a malformed stream or a refused request.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "cli/run_outputs.hpp"
#include "fwvr/error.hpp"
#include "fwvr/stream.hpp"
#include "fwvr/validation.hpp"

namespace fwvr::cli {
namespace {

struct ClientCommand {
  std::string address;
  double theta = 90, phi = 0;
  std::string prefix;
  bool interactive = false, int16 = false, native = false, quiet = false;
  std::string device, size, fft = "auto", record;
  double pixel = 0;
  double timeout_s = 30;
};

int run_client(const ClientCommand& c) {
  auto [host, port] = parse_host_port(c.address);
  validation::check_range(c.theta, 0, 180, "--theta", ErrorKind::Usage);
  validation::check_range(c.phi, -1e6, 1e6, "--phi", ErrorKind::Usage);
  if (c.prefix.empty()) fail(ErrorKind::Usage, "-o PREFIX: empty");
  if (!(c.timeout_s > 0)) fail(ErrorKind::Usage, "--timeout " + std::to_string(c.timeout_s) + ": must be positive");
  if (!(c.pixel >= 0) || !std::isfinite(c.pixel))
    fail(ErrorKind::Usage, "--pixel " + std::to_string(c.pixel) + ": must be positive");
  stream::Request request;
  request.id = 1;
  request.view = View::degrees(c.theta, std::fmod(std::fmod(c.phi, 360.0) + 360.0, 360.0));
  request.mode = c.interactive ? stream::Mode::interactive : stream::Mode::at_rest;
  request.element = c.int16 ? stream::Element::int16 : stream::Element::float32;
  request.pixel = c.pixel;
  if (!c.size.empty()) {
    RenderSettings s;
    s.size = c.size;
    ImageGeometry g = s.geometry({1, 1, 1.0});
    request.width = g.width;
    request.height = g.height;
  }
  FftBackend fft = parse_fft_backend(c.fft);
  if (!c.record.empty()) check_output_file(c.record);  // refused before connecting
  check_output_file(c.prefix + "_log.json");
  Device device = Device::open(c.device);
  RunOutputs outputs;  // removed again unless the run succeeds (docs/cli.md: several output files)
  auto parent = std::filesystem::path(c.prefix).parent_path();
  if (!parent.empty()) outputs.make_dirs(parent);

  StreamClient client(host, port, c.timeout_s);
  nlohmann::json levels = nlohmann::json::array();
  const auto t0 = std::chrono::steady_clock::now();
  auto on_level = [&](const StreamLevel& l) {
    const std::string base = c.prefix + "_level" + std::to_string(l.level);
    outputs.write(base + ".npy", [&] { write_npy(base + ".npy", l.image); });
    outputs.write(base + ".png", [&] { write_png(base + ".png", l.image); });
    levels.push_back({{"level", l.level},
                      {"ms_since_request", l.ms_since_request},
                      {"reconstruct_ms", l.reconstruct_ms},
                      {"bytes_so_far", l.bytes_so_far},
                      {"chunk_bytes", l.chunk_bytes},
                      {"width", l.image.width},
                      {"height", l.image.height},
                      {"outputs", {base + ".npy", base + ".png"}}});
    if (!c.quiet)
      std::cout << "level " << l.level << ": " << l.image.width << "x" << l.image.height << " after "
                << l.ms_since_request << " ms, " << l.bytes_so_far << " bytes" << std::endl;
  };
  stream::StreamHeader h = client.fetch(request, device, on_level, c.timeout_s, c.native, fft);
  const double total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::size_t total_bytes = 0;
  for (const auto& m : client.last_messages()) total_bytes += m.size() + 4;
  nlohmann::json log = {{"command", "client"},
                        {"server", c.address},
                        {"request",
                         {{"id", request.id},
                          {"theta_deg", c.theta},
                          {"phi_deg", c.phi},
                          {"mode", stream::mode_name(request.mode)},
                          {"element", stream::element_name(request.element)},
                          {"native", c.native}}},
                        {"header",
                         {{"id", h.id},
                          {"mode", stream::mode_name(h.mode)},
                          {"element", stream::element_name(h.element)},
                          {"source", stream::source_name(h.source)},
                          {"levels", h.levels},
                          {"wavelet", h.wavelet},
                          {"width", h.geometry.width},
                          {"height", h.geometry.height},
                          {"pixel", h.geometry.pixel},
                          {"slice_size", h.slice_size},
                          {"quant_block", h.quant_block},
                          {"chunk_count", h.chunk_count}}},
                        {"device", to_json(device.info())},
                        {"levels", levels},
                        {"total_bytes", total_bytes},
                        {"total_ms", total_ms}};
  if (!c.record.empty()) {
    outputs.write(c.record, [&] { stream::write_recording(c.record, client.last_messages()); });
    log["recording"] = c.record;
  }
  outputs.write(c.prefix + "_log.json", [&] { write_text_file(c.prefix + "_log.json", log.dump(2) + "\n"); });
  outputs.keep();
  if (!c.quiet)
    std::cout << "done: " << levels.size() << " levels, " << total_bytes << " bytes in " << total_ms << " ms"
              << std::endl;
  return 0;
}

}  // namespace

void add_client_command(CLI::App& root, Action& run) {
  auto* cmd = root.add_subcommand(
      "client", "request a view from fwvr serve; writes PREFIX_level<K>.npy/.png per level and PREFIX_log.json");
  auto c = std::make_shared<ClientCommand>();
  cmd->add_option("SERVER", c->address, "HOST:PORT of fwvr serve")->required();
  cmd->add_option("--theta", c->theta, "polar angle θ in degrees, [0, 180]")->required();
  cmd->add_option("--phi", c->phi, "azimuth φ in degrees")->required();
  cmd->add_option("-o,--output", c->prefix, "output prefix")->required();
  cmd->add_flag("--interactive", c->interactive, "approximation only (from the server's stack if it has one)");
  cmd->add_flag("--int16", c->int16, "int16 (quantised) coefficients instead of float32");
  cmd->add_flag("--native", c->native, "each level at its own resolution instead of full size");
  cmd->add_option("--size", c->size, "image size W or WxH (default: the server's)");
  cmd->add_option("--pixel", c->pixel, "pixel spacing Δ (default: the server's)");
  cmd->add_option("--device", c->device, "OpenCL device: index or name substring (env FWVR_DEVICE)");
  cmd->add_option("--fft", c->fft, "inverse FFT backend: auto, clfft, fftw")->capture_default_str();
  cmd->add_option("--timeout", c->timeout_s, "seconds to wait for the connection and for each frame")
      ->capture_default_str();
  cmd->add_option("--record", c->record,
                  "also write the stream's frames to FILE (replay with fwvr::stream::read_recording)");
  cmd->add_flag("--quiet", c->quiet, "no progress lines on stdout");
  cmd->callback([&run, c] { run = [c] { return run_client(*c); }; });
}

}  // namespace fwvr::cli
