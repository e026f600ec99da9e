#include "fwvr/experimental/frame_link.hpp"

#include <thread>

#include "fwvr/error.hpp"
#include "net/client.hpp"
#include "net/server.hpp"

namespace fwvr::experimental {

struct FrameLink::Impl {
  net::FrameServer server;
  std::thread loop;
  net::FrameClient client;
  Impl(double bandwidth, double latency_ms, std::function<std::vector<std::uint8_t>()> answer)
      : server(
            "127.0.0.1", 0, {}, {bandwidth, latency_ms},
            [answer = std::move(answer)](net::Connection& c, std::vector<std::uint8_t>&&) { c.send(answer()); }, {},
            [](const std::string&) {}),
        loop([this] { server.run(); }),
        client("127.0.0.1", server.port()) {}
  ~Impl() {
    server.stop();
    loop.join();
  }
};

FrameLink::FrameLink(double bandwidth_bits_per_s, double latency_ms, std::function<std::vector<std::uint8_t>()> answer)
    : impl_(std::make_unique<Impl>(bandwidth_bits_per_s, latency_ms, std::move(answer))) {}
FrameLink::~FrameLink() = default;

std::size_t FrameLink::round_trip(double timeout_s) {
  impl_->client.send({1});
  std::vector<std::uint8_t> m;
  if (!impl_->client.receive(m, timeout_s)) fail(ErrorKind::Other, "FrameLink: no answer within the timeout");
  return m.size() + 4;
}

}  // namespace fwvr::experimental
