// fwvr serve / fwvr client end to end: the server in the background on port 0 (its
// "listening on HOST:PORT" line parsed), a client writing every level and its log, the
// client's images against the library's local renderer, SIGTERM → exit 0, and the exit
// codes of an unreachable server (1) and of bad usage (2).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/stream.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"
#include "test_net_support.hpp"
#include "test_server_process.hpp"
#include "test_stream_support.hpp"

namespace {

// serve and client under test: output captured to files, the server's port read from its
// "listening on 127.0.0.1:PORT" line (0 if none came within 120 s: hang detection, a cold PoCL
// kernel cache on a loaded machine is slow).
using Process = servertest::ServerProcess;
const char* const kListening = "listening on 127\\.0\\.0\\.1:([0-9]+)";

}  // namespace

TEST_CASE("stream cli: fwvr serve on port 0 + fwvr client write every level and a log, SIGTERM stops the server",
          "[stream][cli]") {
  iotest::TempDir dir;
  // The library's default kernel and padding, as the fixture below (the CLI would plan them).
  Process server({"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--kernel", "es4", "--pad", "0.2"},
                 dir, "server");
  const int port = server.port(kListening);
  INFO("server stdout:\n" << server.out() << "\nstderr:\n" << server.err());
  REQUIRE(port > 0);
  const std::string address = "127.0.0.1:" + std::to_string(port), prefix = dir.file("view");
  Process client({"client", address, "--theta", "30", "--phi", "40", "-o", prefix, "--record", dir.file("view.fwvrec")},
                 dir, "client");
  const int code = client.wait(60);
  INFO("client stdout:\n" << client.out() << "\nstderr:\n" << client.err());
  REQUIRE(code == 0);

  // Every level's image, equal to the library's local FWVR image of that level.
  auto& f = streamtest::fixture();  // the same volume, wavelet, M and kernel as the server's
  f.renderer.start(fwvr::View::degrees(30, 40), f.geometry);
  for (int level = 2; level >= 0; --level) {
    const std::string base = prefix + "_level" + std::to_string(level);
    REQUIRE(std::filesystem::exists(base + ".png"));
    fwvr::Image got = fwvr::read_npy_image(base + ".npy");
    fwvr::Image local = f.renderer.image(level);
    INFO("level " << level << " rel L2 " << fwvr::rel_l2(got, local));
    CHECK(fwvr::rel_l2(got, local) <= 1e-5);
  }
  // The log: one entry per level in arrival order, times and bytes growing.
  auto log = nlohmann::json::parse(iotest::read_bytes(prefix + "_log.json"));
  CHECK(log["header"]["levels"] == 2);
  CHECK(log["header"]["wavelet"] == "bspline4");
  CHECK(log["header"]["source"] == "direct");
  CHECK(log["header"]["width"] == f.geometry.width);
  REQUIRE(log["levels"].size() == 3);
  double last_ms = -1;
  std::size_t last_bytes = 0;
  for (int i = 0; i < 3; ++i) {
    auto& l = log["levels"][std::size_t(i)];
    CHECK(l["level"] == 2 - i);
    CHECK(l["ms_since_request"].get<double>() >= last_ms);
    CHECK(l["bytes_so_far"].get<std::size_t>() > last_bytes);
    last_ms = l["ms_since_request"];
    last_bytes = l["bytes_so_far"];
  }
  CHECK(log["total_bytes"].get<std::size_t>() > last_bytes);  // + the End message
  // The recording holds exactly the frames received: header, 3 chunks, End.
  auto recorded = fwvr::stream::read_recording(dir.file("view.fwvrec"));
  REQUIRE(recorded.size() == 5);
  CHECK(fwvr::stream::decode_header(recorded.front()).levels == 2);
  std::size_t recorded_bytes = 0;
  for (auto& m : recorded) recorded_bytes += m.size() + 4;
  CHECK(recorded_bytes == log["total_bytes"].get<std::size_t>());
  // The server logged the connection, and stops with exit 0 on SIGTERM.
  CHECK(server.out().find("request 1") != std::string::npos);
  server.signal(SIGTERM);
  CHECK(server.wait(60) == 0);
  CHECK(server.out().find("stopped") != std::string::npos);

  // A port held bound and never listened on (not the server's, which anyone could take once
  // it is released): the client exits 1 with one line naming the address.
  fwvr::test::BoundPort nobody;
  REQUIRE(nobody.port() > 0);
  const std::string unreachable_address = "127.0.0.1:" + std::to_string(nobody.port());
  Process unreachable(
      {"client", unreachable_address, "--theta", "30", "--phi", "40", "-o", dir.file("none"), "--timeout", "30"}, dir,
      "unreachable");
  CHECK(unreachable.wait(60) == 1);
  const std::string err = unreachable.err();
  CHECK(err.find(unreachable_address) != std::string::npos);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  Process usage({"client", "localhost", "--theta", "30", "--phi", "40", "-o", dir.file("none")}, dir, "usage");
  CHECK(usage.wait(30) == 2);
  CHECK(usage.err().find("localhost") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir.file("none_log.json")));
}

TEST_CASE("stream cli: serve --max-image refuses larger images with one line and serves those within it",
          "[stream][cli]") {
  iotest::TempDir dir;
  Process server({"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--kernel", "es4", "--pad", "0.2",
                  "--max-image", "40"},
                 dir, "server");
  const int port = server.port(kListening);
  INFO("server stdout:\n" << server.out() << "\nstderr:\n" << server.err());
  REQUIRE(port > 0);
  const std::string address = "127.0.0.1:" + std::to_string(port);
  Process big({"client", address, "--theta", "30", "--phi", "40", "--size", "41x40", "-o", dir.file("big")}, dir,
              "big");
  CHECK(big.wait(120) == 3);  // the server's refusal is bad input data for the client
  const std::string err = big.err();
  INFO("client stderr: " << err);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK(err.find("41x40 exceeds this server's limit of 40 pixels per side") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir.file("big_level0.npy")));
  // At the limit: served, and the image is the library's at that size.
  Process fits({"client", address, "--theta", "30", "--phi", "40", "--size", "40", "-o", dir.file("fits")}, dir,
               "fits");
  REQUIRE(fits.wait(120) == 0);
  const fwvr::Image got = fwvr::read_npy_image(dir.file("fits_level0.npy"));
  CHECK(got.width == 40);
  CHECK(got.height == 40);
  auto& f = streamtest::fixture();  // the same volume, wavelet, M and kernel as the server's
  fwvr::ImageGeometry g = f.geometry;
  g.width = g.height = 40;
  f.renderer.start(fwvr::View::degrees(30, 40), g);
  CHECK(fwvr::rel_l2(got, f.renderer.image(0)) <= 1e-5);
  server.signal(SIGTERM);
  CHECK(server.wait(60) == 0);
}
