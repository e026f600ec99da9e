#pragma once
// Helpers for the [net] tests: a FrameServer running on its own thread with its log
// captured, and raw sockets for peers that misbehave in ways FrameClient never would.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "net/server.hpp"

namespace fwvr::test {

using Bytes = std::vector<std::uint8_t>;

inline Bytes random_bytes(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Bytes b(n);
  for (auto& v : b) v = static_cast<std::uint8_t>(rng());
  return b;
}

inline Bytes text_bytes(const std::string& s) { return Bytes(s.begin(), s.end()); }

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Hang detection: every wait below gives up after this long by default, far beyond what any
// step takes on a loaded machine (a wait that ends early is the normal case, not a verdict).
constexpr double kHangTimeout_s = 30;

// Polls `pred` every 5 ms until it holds or `timeout_s` passes.
template <class Pred>
bool eventually(Pred pred, double timeout_s = kHangTimeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    if (seconds_since(t0) > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

class RunningServer {
 public:
  RunningServer(net::ServerLimits limits, net::LinkModel link, net::FrameServer::OnFrame on_frame,
                std::function<void(net::FrameServer&)> setup = {}) {
    server_ = std::make_unique<net::FrameServer>("127.0.0.1", 0, limits, link, std::move(on_frame),
                                                 net::FrameServer::OnClose{}, [this](const std::string& line) {
                                                   std::lock_guard<std::mutex> lock(mutex_);
                                                   log_.push_back(line);
                                                 });
    if (setup) setup(*server_);
    done_ = finished_.get_future();
    thread_ = std::thread([this] {
      try {
        server_->run();
        finished_.set_value();
      } catch (...) {
        finished_.set_exception(std::current_exception());
      }
    });
  }
  ~RunningServer() { stop_and_join(); }

  net::FrameServer& server() { return *server_; }
  int port() const { return server_->port(); }

  // Stops the server; true when run() returned within `timeout_s` (rethrows what it threw).
  bool stop_and_join(double timeout_s = kHangTimeout_s) {
    if (!thread_.joinable()) return true;
    server_->stop();
    return wait_returned(timeout_s);
  }
  // True when run() has returned (for stops triggered elsewhere, e.g. a signal).
  bool wait_returned(double timeout_s) {
    if (!thread_.joinable()) return true;
    const bool ok = done_.wait_for(std::chrono::duration<double>(timeout_s)) == std::future_status::ready;
    if (!ok) server_->stop();  // do not leave a thread running past the test
    thread_.join();
    done_.get();
    return ok;
  }

  std::vector<std::string> log() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return log_;
  }
  std::size_t count_log(const std::string& needle) const {
    std::size_t n = 0;
    for (const auto& line : log())
      if (line.find(needle) != std::string::npos) ++n;
    return n;
  }
  bool wait_log(const std::string& needle, std::size_t count = 1, double timeout_s = kHangTimeout_s) const {
    return eventually([&] { return count_log(needle) >= count; }, timeout_s);
  }
  std::string log_text() const {
    std::string all;
    for (const auto& line : log()) all += line + "\n";
    return all;
  }

 private:
  std::unique_ptr<net::FrameServer> server_;
  std::promise<void> finished_;
  std::future<void> done_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<std::string> log_;
};

// A plain TCP socket to 127.0.0.1:port; rcvbuf > 0 shrinks its receive buffer first,
// so a peer that stops reading fills up quickly.
class RawPeer {
 public:
  explicit RawPeer(int port, int rcvbuf = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~RawPeer() { close(); }
  RawPeer(const RawPeer&) = delete;
  RawPeer& operator=(const RawPeer&) = delete;

  bool connected() const { return connected_; }
  bool write(const Bytes& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return false;
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }
  // Reads and discards until the server closes (EOF or reset); false on timeout.
  bool wait_closed(double timeout_s = kHangTimeout_s) {
    const auto t0 = std::chrono::steady_clock::now();
    std::uint8_t buf[4096];
    while (seconds_since(t0) < timeout_s) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return true;
    }
    return false;
  }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

// A loopback TCP port bound (port 0: the kernel picks it) and never listened on, held for the
// object's lifetime: connecting to it is refused, and no other socket can bind it meanwhile,
// so "nobody listens there" holds without the race of a port bound and released.
class BoundPort {
 public:
  BoundPort() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = 0;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    if (fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
      port_ = ntohs(addr.sin_port);
  }
  ~BoundPort() {
    if (fd_ >= 0) ::close(fd_);
  }
  BoundPort(const BoundPort&) = delete;
  BoundPort& operator=(const BoundPort&) = delete;
  int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

// The 4-byte little-endian prefix for a frame of `length` bytes (written by hand here,
// independently of net::append_frame, so the tests check the layout too).
inline Bytes le32(std::uint32_t length) {
  return {std::uint8_t(length), std::uint8_t(length >> 8), std::uint8_t(length >> 16), std::uint8_t(length >> 24)};
}

}  // namespace fwvr::test
