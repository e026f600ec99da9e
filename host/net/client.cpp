#include "net/client.hpp"

// <utility> first: Boost 1.74's asio uses std::exchange without including it (GCC 12, C++20).
#include <utility>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>

#include "fwvr/error.hpp"
#include "net/socket_util.hpp"

namespace fwvr::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using error_code = boost::system::error_code;

namespace {

std::string error_text(const error_code& ec) {
  if (ec.category() == boost::system::system_category()) return errno_text(ec.value());
  return ec.message();
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(std::clamp(s, 0.0, 1e7)));
}

}  // namespace

// Blocking calls with deadlines: each starts one asynchronous operation and runs the
// context until it completes or the time is up (then it is cancelled and drained).
struct FrameClient::Impl {
  asio::io_context ioc{1};
  tcp::socket socket{ioc};

  // Runs until `done` or the deadline; false on the deadline (the operation is cancelled).
  bool run_until(const bool& done, std::chrono::steady_clock::time_point deadline) {
    ioc.restart();
    while (!done && ioc.run_one_until(deadline) > 0) {}
    if (done) return true;
    error_code ignored;
    socket.cancel(ignored);
    ioc.restart();
    ioc.run();  // the cancelled handler
    return false;
  }
};

FrameClient::FrameClient(const std::string& host, int port, double connect_timeout_s, std::size_t max_frame_bytes)
    : impl_(std::make_unique<Impl>()), where_(host + ":" + std::to_string(port)), reader_(max_frame_bytes) {
  if (port < 1 || port > 65535) fail(ErrorKind::Usage, "invalid port in " + where_ + " (expected 1..65535)");
  error_code ec;
  tcp::resolver resolver(impl_->ioc);
  const auto found = resolver.resolve(host, std::to_string(port), tcp::resolver::numeric_service, ec);
  if (ec) fail(ErrorKind::Other, "cannot resolve " + where_ + ": " + ec.message());
  const auto deadline = std::chrono::steady_clock::now() + seconds(connect_timeout_s);
  bool done = false;
  error_code result;
  asio::async_connect(impl_->socket, found, [&](const error_code& e, const tcp::endpoint&) {
    result = e;
    done = true;
  });
  impl_->run_until(done, deadline);
  if (result == asio::error::operation_aborted) result = error_code(ETIMEDOUT, boost::system::system_category());
  if (result) {
    error_code ignored;
    impl_->socket.close(ignored);
    fail(ErrorKind::Other, "cannot connect to " + where_ + ": " + error_text(result));
  }
  impl_->socket.set_option(tcp::no_delay(true), ec);  // small requests must not wait for a delayed ACK
}

FrameClient::~FrameClient() = default;

void FrameClient::send(const std::vector<std::uint8_t>& message) {
  std::vector<std::uint8_t> frame;
  frame.reserve(kFramePrefixBytes + message.size());
  append_frame(frame, message.data(), message.size());
  error_code ec;
  asio::write(impl_->socket, asio::buffer(frame), ec);  // whole frame, blocking, MSG_NOSIGNAL
  if (ec) fail(ErrorKind::Other, "send to " + where_ + " failed: " + error_text(ec));
}

bool FrameClient::receive(std::vector<std::uint8_t>& message, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + seconds(timeout_s);
  std::uint8_t buf[64u << 10];
  for (;;) {
    if (reader_.next(message)) return true;
    bool done = false;
    error_code ec;
    std::size_t n = 0;
    impl_->socket.async_read_some(asio::buffer(buf), [&](const error_code& e, std::size_t got) {
      ec = e;
      n = got;
      done = true;
    });
    const bool in_time = impl_->run_until(done, deadline);
    if (ec == asio::error::operation_aborted) return false;  // the deadline passed with nothing read
    if (ec == asio::error::eof) fail(ErrorKind::Other, "connection closed by peer (" + where_ + ")");
    if (ec) fail(ErrorKind::Other, "receive from " + where_ + " failed: " + error_text(ec));
    bytes_received_ += n;
    reader_.feed(buf, n);                        // Error(Data) for a bad length, as documented
    if (!in_time) return reader_.next(message);  // bytes that arrived just as the deadline passed
  }
}

std::size_t FrameClient::bytes_received() const { return bytes_received_; }

std::pair<std::string, int> parse_host_port(const std::string& text) {
  // "[v6addr]:port" or "host:port"; the last ':' separates the port for the plain form.
  std::string host;
  std::string port_text;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':')
      fail(ErrorKind::Usage, "invalid address '" + text + "' (expected [host]:port)");
    host = text.substr(1, close - 1);
    port_text = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || text.find(':') != colon)
      fail(ErrorKind::Usage, "invalid address '" + text + "' (expected host:port)");
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
  }
  if (host.empty()) fail(ErrorKind::Usage, "invalid address '" + text + "': empty host");
  if (port_text.empty() || port_text.size() > 5 || port_text.find_first_not_of("0123456789") != std::string::npos)
    fail(ErrorKind::Usage, "invalid address '" + text + "': port must be a number 1..65535");
  const int port = std::stoi(port_text);
  if (port < 1 || port > 65535) fail(ErrorKind::Usage, "invalid address '" + text + "': port must be 1..65535");
  return {host, port};
}

}  // namespace fwvr::net
