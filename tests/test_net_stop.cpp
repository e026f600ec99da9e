// FrameServer::stop() before run(), and run() again after a stop: run() returns at once
// instead of serving on (the stop request is a state, not only the byte on the wake pipe).
#include <catch2/catch.hpp>

#include <chrono>
#include <future>

#include "net/server.hpp"

using namespace std::chrono_literals;

TEST_CASE("stop() before run() makes run() return at once, on every later call too", "[net]") {
  fwvr::net::FrameServer server(
      "127.0.0.1", 0, {}, {}, [](fwvr::net::Connection&, std::vector<std::uint8_t>&&) {}, {},
      [](const std::string&) {});
  server.stop();
  for (int call = 0; call < 2; ++call) {
    INFO("run() call " << call + 1);
    auto returned = std::async(std::launch::async, [&] { server.run(); });
    if (returned.wait_for(5s) != std::future_status::ready) {
      server.stop();  // let the thread go before failing, so the test ends
      returned.wait();
      FAIL("run() kept serving after stop()");
    }
  }
  CHECK(server.connections() == 0);
}
