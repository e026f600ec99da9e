// fwvr view as a long-lived process: one page zooming through 200 distinct zoom levels (pixel
// sizes) keeps the viewer's resident size within 300 MB of where it started, because the
// renderer's per-slice-grid plans are an LRU cache with a byte budget (--plan-cache).
// Before, each zoom level kept its plan for good (0.43 -> 9.3 GB on a CT head).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

// <utility> first: Boost 1.74's asio uses std::exchange without including it (GCC 12, C++20).
#include <utility>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "test_server_process.hpp"

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

constexpr double kMiB = 1024.0 * 1024.0;

std::uint32_t frame_id(const beast::flat_buffer& b) {
  REQUIRE(b.size() >= 48);
  const auto* p = static_cast<const std::uint8_t*>(b.data().data());
  REQUIRE(std::memcmp(p, "FWVV", 4) == 0);
  std::uint32_t id = 0;
  std::memcpy(&id, p + 4, 4);
  return id;
}

}  // namespace

TEST_CASE("view soak: 200 distinct zoom levels keep the resident size within 300 MB of its start",
          "[view][cli][soak]") {
  iotest::TempDir dir;
  servertest::ServerProcess view(
      {"view", "phantom:gaussians:64", "--no-stack", "--levels", "2", "--port", "0", "--plan-cache", "48"}, dir,
      "view");
  const int port = view.port("open http://127\\.0\\.0\\.1:([0-9]+)/");
  INFO("view stdout:\n" << view.out() << "\nstderr:\n" << view.err());
  REQUIRE(port > 0);

  asio::io_context ioc;
  websocket::stream<tcp::socket> ws(ioc);
  tcp::resolver resolver(ioc);
  asio::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
  const std::string host = "127.0.0.1:" + std::to_string(port);
  ws.set_option(websocket::stream_base::decorator(
      [host](websocket::request_type& r) { r.set(beast::http::field::origin, "http://" + host); }));
  ws.handshake(host, "/ws");
  beast::flat_buffer in;
  ws.read(in);
  REQUIRE(ws.got_text());
  const auto hello = nlohmann::json::parse(beast::buffers_to_string(in.data()));
  in.consume(in.size());
  const double pixel = hello.at("pixel").get<double>();
  const int width = hello.at("width").get<int>();
  REQUIRE(width > 0);

  // A moving request without a stack is one direct level-M frame, whose view start() builds
  // the whole plan of its slice grid (what zooming grew without bound).
  auto zoom = [&](std::uint32_t id, double zoom_in) {
    const nlohmann::json q = {{"id", id}, {"theta", 60}, {"phi", 10}, {"moving", true}, {"pixel", pixel / zoom_in}};
    ws.text(true);
    ws.write(asio::buffer(q.dump()));
    for (;;) {
      ws.read(in);
      REQUIRE_FALSE(ws.got_text());
      const std::uint32_t got = frame_id(in);
      in.consume(in.size());
      if (got == id) return;
    }
  };
  zoom(1, 4);
  const std::size_t start = view.rss();
  REQUIRE(start > 0);
  std::size_t peak = start;
  // Zoom in from 1.5x to 14x in 200 steps (the page allows up to 16x): grids of ~170..1550 bins.
  for (std::uint32_t i = 0; i < 200; ++i) {
    zoom(i + 2, 1.5 * std::pow(14.0 / 1.5, i / 199.0));
    peak = std::max(peak, view.rss());
  }
  INFO("RSS start " << start / kMiB << " MiB, peak " << peak / kMiB << " MiB");
  CHECK(peak < start + std::size_t(300) * 1000 * 1000 + servertest::kSanitizerQuarantine);
  ws.close(websocket::close_code::normal);
  view.signal(SIGTERM);
  CHECK(view.wait(30) == 0);
}

TEST_CASE("view: a zoom level whose slice grid exceeds the memory plan is refused, the viewer goes on", "[view][cli]") {
  iotest::TempDir dir;
  // 64³ starts within 100 MiB; 16x zoom asks for a 1792-bin grid whose planes need ~135 MiB.
  setenv("FWVR_MEMORY_LIMIT_MB", "100", 1);
  servertest::ServerProcess view({"view", "phantom:gaussians:64", "--no-stack", "--levels", "2", "--port", "0"}, dir,
                                 "view");
  unsetenv("FWVR_MEMORY_LIMIT_MB");
  const int port = view.port("open http://127\\.0\\.0\\.1:([0-9]+)/");
  INFO("view stdout:\n" << view.out() << "\nstderr:\n" << view.err());
  REQUIRE(port > 0);
  asio::io_context ioc;
  auto connect = [&](websocket::stream<tcp::socket>& ws, double& pixel) {
    tcp::resolver resolver(ioc);
    asio::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
    const std::string host = "127.0.0.1:" + std::to_string(port);
    ws.set_option(websocket::stream_base::decorator(
        [host](websocket::request_type& r) { r.set(beast::http::field::origin, "http://" + host); }));
    ws.handshake(host, "/ws");
    beast::flat_buffer in;
    ws.read(in);
    pixel = nlohmann::json::parse(beast::buffers_to_string(in.data())).at("pixel").get<double>();
  };
  auto request = [](websocket::stream<tcp::socket>& ws, double pixel) {
    const nlohmann::json q = {{"id", 7}, {"theta", 60}, {"phi", 10}, {"moving", true}, {"pixel", pixel}};
    ws.text(true);
    ws.write(asio::buffer(q.dump()));
  };
  double pixel = 0;
  {
    websocket::stream<tcp::socket> ws(ioc);
    connect(ws, pixel);
    request(ws, pixel / 16);
    beast::flat_buffer in;
    beast::error_code ec;
    ws.read(in, ec);
    CHECK(ec == websocket::error::closed);
    const std::string reason(ws.reason().reason.data(), ws.reason().reason.size());
    INFO("close reason: " << reason);
    CHECK(reason.find("memory plan") != std::string::npos);
  }
  CHECK(view.rss() < std::size_t(400) << 20);  // refused before allocating, not after
  CHECK(view.out().find("slice grid's FWVR planes need") != std::string::npos);
  // A new page at the default zoom is served.
  websocket::stream<tcp::socket> ws(ioc);
  connect(ws, pixel);
  request(ws, 0);
  beast::flat_buffer in;
  ws.read(in);
  CHECK(frame_id(in) == 7);
  ws.close(websocket::close_code::normal);
  view.signal(SIGTERM);
  CHECK(view.wait(30) == 0);
}
