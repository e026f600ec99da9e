#include "net/client.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <memory>

#include "fwvr/error.hpp"
#include "net/socket_util.hpp"

namespace fwvr::net {
namespace {

int poll_ms(double seconds) {
  if (!(seconds > 0)) return 0;
  return static_cast<int>(std::min(std::ceil(seconds * 1e3), 2e9));
}

// Non-blocking connect bounded by the remaining time; returns the connected fd or -1 with `err` set.
int connect_with_timeout(const addrinfo* ai, double deadline, int& err) {
  UniqueFd fd(::socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol));
  if (!fd) {
    err = errno;
    return -1;
  }
  const int flags = ::fcntl(fd.get(), F_GETFL, 0);
  ::fcntl(fd.get(), F_SETFL, flags | O_NONBLOCK);
  if (::connect(fd.get(), ai->ai_addr, ai->ai_addrlen) < 0) {
    if (errno != EINPROGRESS) {
      err = errno;
      return -1;
    }
    for (;;) {
      pollfd p{fd.get(), POLLOUT, 0};
      const int ready = ::poll(&p, 1, poll_ms(deadline - monotonic_seconds()));
      if (ready < 0 && errno == EINTR) continue;
      if (ready <= 0) {
        err = ready == 0 ? ETIMEDOUT : errno;
        return -1;
      }
      break;
    }
    int so_error = 0;
    socklen_t len = sizeof so_error;
    ::getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &so_error, &len);
    if (so_error != 0) {
      err = so_error;
      return -1;
    }
  }
  ::fcntl(fd.get(), F_SETFL, flags);  // back to blocking: send() is whole-frame and blocking by contract
  return fd.release();
}

}  // namespace

FrameClient::FrameClient(const std::string& host, int port, double connect_timeout_s, std::size_t max_frame_bytes)
    : where_(host + ":" + std::to_string(port)), reader_(max_frame_bytes) {
  if (port < 1 || port > 65535) fail(ErrorKind::Usage, "invalid port in " + where_ + " (expected 1..65535)");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port_text = std::to_string(port);
  if (const int rc = ::getaddrinfo(host.c_str(), port_text.c_str(), &hints, &found); rc != 0)
    fail(ErrorKind::Other, "cannot resolve " + where_ + ": " + ::gai_strerror(rc));
  std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> guard(found, &::freeaddrinfo);
  const double deadline = monotonic_seconds() + connect_timeout_s;
  int err = 0;
  for (const addrinfo* ai = found; ai && fd_ < 0; ai = ai->ai_next) fd_ = connect_with_timeout(ai, deadline, err);
  if (fd_ < 0) fail(ErrorKind::Other, "cannot connect to " + where_ + ": " + errno_text(err));
  suppress_sigpipe(fd_);
  set_nodelay(fd_);
}

FrameClient::~FrameClient() {
  if (fd_ >= 0) ::close(fd_);
}

void FrameClient::send(const std::vector<std::uint8_t>& message) {
  std::vector<std::uint8_t> frame;
  frame.reserve(kFramePrefixBytes + message.size());
  append_frame(frame, message.data(), message.size());
  std::size_t sent = 0;
  while (sent < frame.size()) {
    const ssize_t n = ::send(fd_, frame.data() + sent, frame.size() - sent, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(ErrorKind::Other, "send to " + where_ + " failed: " + errno_text(errno));
    }
    sent += static_cast<std::size_t>(n);
  }
}

bool FrameClient::receive(std::vector<std::uint8_t>& message, double timeout_s) {
  const double deadline = monotonic_seconds() + timeout_s;
  std::uint8_t buf[64u << 10];
  for (;;) {
    if (reader_.next(message)) return true;
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, poll_ms(deadline - monotonic_seconds()));
    if (ready < 0) {
      if (errno == EINTR) continue;
      fail(ErrorKind::Other, "poll on " + where_ + " failed: " + errno_text(errno));
    }
    if (ready == 0) return false;
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
      fail(ErrorKind::Other, "receive from " + where_ + " failed: " + errno_text(errno));
    }
    if (n == 0) fail(ErrorKind::Other, "connection closed by peer (" + where_ + ")");
    bytes_received_ += static_cast<std::size_t>(n);
    reader_.feed(buf, static_cast<std::size_t>(n));  // Error(Data) for a bad length, as documented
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
