#include "net/server.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <iostream>
#include <limits>

#include "fwvr/error.hpp"
#include "net/frame.hpp"
#include "net/socket_util.hpp"
#include "net/token_bucket.hpp"

namespace fwvr::net {
namespace {

constexpr std::size_t kReadChunk = 64u << 10;
// Per connection and loop iteration, so one fast peer cannot starve the others.
constexpr std::size_t kReadBudget = 1u << 20;
constexpr std::size_t kWriteBudget = 4u << 20;
constexpr int kAcceptsPerIteration = 64;

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

bool would_block(int err) { return err == EAGAIN || err == EWOULDBLOCK; }

}  // namespace

// stop() runs in signal handlers, where only lock-free atomics are safe.
static_assert(std::atomic<bool>::is_always_lock_free);

namespace detail {

struct OutFrame {
  std::uint8_t prefix[kFramePrefixBytes];
  std::vector<std::uint8_t> message;
  std::size_t sent = 0;  // bytes of prefix + message already accepted by the kernel
  double release_s = 0;  // the link model's latency: no byte leaves before this
  std::size_t total() const { return kFramePrefixBytes + message.size(); }
};

struct ConnectionState {
  ServerImpl* server = nullptr;
  std::uint64_t id = 0;
  UniqueFd fd;
  std::string peer;
  FrameReader reader;
  std::deque<OutFrame> queue;
  std::size_t queued = 0;  // unsent bytes over all queued frames, prefixes included
  TokenBucket bucket;
  double last_activity_s = 0;   // last complete incoming frame (or accept, or a busy queue)
  double blocked_since_s = -1;  // the kernel has refused bytes since then; < 0 when not blocked
  bool want_pollout = false;
  bool closing = false;
  std::string close_reason;

  ConnectionState(std::size_t max_frame, double bytes_per_s, double now)
      : reader(max_frame), bucket(bytes_per_s, now), last_activity_s(now) {}

  void request_close(const std::string& reason) {
    if (closing) return;  // the first reason is the real one
    closing = true;
    close_reason = reason;
  }
};

struct ServerImpl {
  ServerLimits limits;
  LinkModel link;
  FrameServer::OnFrame on_frame;
  FrameServer::OnClose on_close;
  FrameServer::Log log;
  UniqueFd listen_fd;
  int port = 0;
  UniqueFd wake_read, wake_write;  // self-pipe: stop() writes one byte, poll() wakes
  std::atomic<bool> stop_requested{false};
  std::atomic<std::size_t> open_count{0};
  std::vector<std::unique_ptr<Connection>> conns;
  std::uint64_t next_id = 1;
  std::function<void()> idle_cb;
  double idle_period_s = 0.005;
  double last_idle_s = 0;
  double accept_paused_until_s = 0;  // after EMFILE, so a readable listener does not spin the loop
  std::vector<std::uint8_t> read_buf = std::vector<std::uint8_t>(kReadChunk);

  void emit(const std::string& line) const {
    if (log) {
      log(line);
    } else {
      std::cerr << "fwvr net: " << line << "\n";
    }
  }
  static std::string label(const ConnectionState& s) {
    return "connection " + std::to_string(s.id) + " (" + s.peer + ")";
  }

  void accept_ready(double now);
  void read_ready(Connection& c, double now);
  void flush(ConnectionState& s, double now, double& next_wake);
  void check_timeouts(ConnectionState& s, double now, double& next_wake);
  void sweep_closed();
  void run();
};

void ServerImpl::accept_ready(double now) {
  for (int k = 0; k < kAcceptsPerIteration; ++k) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int raw = ::accept(listen_fd.get(), reinterpret_cast<sockaddr*>(&addr), &len);
    if (raw < 0) {
      const int err = errno;
      if (err == EINTR || err == ECONNABORTED) continue;
      if (would_block(err)) return;
      emit("accept failed: " + errno_text(err) + "; not accepting for 100 ms");
      accept_paused_until_s = now + 0.1;
      return;
    }
    UniqueFd fd(raw);
    const std::uint64_t id = next_id++;
    const std::string peer = address_text(reinterpret_cast<const sockaddr*>(&addr));
    if (conns.size() >= static_cast<std::size_t>(limits.max_clients)) {
      // Accepting and closing at once (rather than leaving it in the backlog) tells the
      // peer immediately and keeps the backlog free for the clients we do serve.
      emit("connection " + std::to_string(id) + " (" + peer + ") closed: too many clients (max_clients " +
           std::to_string(limits.max_clients) + ")");
      continue;
    }
    try {
      make_nonblocking(fd.get(), "an accepted socket");
    } catch (const Error& e) {
      emit("connection " + std::to_string(id) + " (" + peer + ") closed: " + e.what());
      continue;
    }
    suppress_sigpipe(fd.get());
    set_nodelay(fd.get());
    auto state = std::make_unique<ConnectionState>(limits.max_frame_bytes, link.bandwidth_bits_per_s / 8.0, now);
    state->server = this;
    state->id = id;
    state->fd = std::move(fd);
    state->peer = peer;
    conns.push_back(std::unique_ptr<Connection>(new Connection(std::move(state))));
    open_count.store(conns.size());
    emit("connection " + std::to_string(id) + " (" + peer + ") opened");
  }
}

void ServerImpl::read_ready(Connection& c, double now) {
  ConnectionState& s = *c.s_;
  std::size_t budget = kReadBudget;
  std::vector<std::uint8_t> message;
  while (!s.closing && budget > 0) {
    const ssize_t n = ::recv(s.fd.get(), read_buf.data(), read_buf.size(), 0);
    if (n < 0) {
      const int err = errno;
      if (err == EINTR) continue;
      if (!would_block(err)) s.request_close("receive failed: " + errno_text(err));
      return;
    }
    if (n == 0) {
      if (s.reader.buffered() > 0) {
        s.request_close("peer closed the connection mid-frame (truncated frame: " +
                        std::to_string(s.reader.buffered()) + " bytes of an incomplete frame)");
      } else {
        s.request_close("peer closed the connection");
      }
      return;
    }
    const auto got = static_cast<std::size_t>(n);
    budget -= std::min(budget, got);
    try {
      s.reader.feed(read_buf.data(), got);
    } catch (const Error& e) {
      s.request_close(std::string("bad frame: ") + e.what());
      return;
    }
    while (!s.closing && s.reader.next(message)) {
      s.last_activity_s = now;
      try {
        on_frame(c, std::move(message));
      } catch (const std::exception& e) {
        s.request_close(std::string("request handler failed: ") + e.what());
      }
      message.clear();
    }
    if (got < read_buf.size()) return;  // drained what the kernel had
  }
}

void ServerImpl::flush(ConnectionState& s, double now, double& next_wake) {
  std::size_t budget = kWriteBudget;
  while (!s.closing && !s.queue.empty()) {
    if (budget == 0) {
      next_wake = now;  // more to write: come straight back after serving the others
      return;
    }
    OutFrame& f = s.queue.front();
    if (f.release_s > now) {
      next_wake = std::min(next_wake, f.release_s);
      s.bucket.idle();
      return;
    }
    const std::size_t want = std::min(f.total() - f.sent, budget);
    const std::size_t allowed = s.bucket.allowance(want, now);
    if (allowed == 0) {
      next_wake = std::min(next_wake, s.bucket.ready_at(want, now));
      return;
    }
    // The prefix and the message go out in one syscall without copying them together.
    iovec iov[2];
    int count = 0;
    std::size_t left = allowed;
    if (f.sent < kFramePrefixBytes) {
      const std::size_t p = std::min(left, kFramePrefixBytes - f.sent);
      iov[count++] = {f.prefix + f.sent, p};
      left -= p;
      if (left > 0) iov[count++] = {f.message.data(), left};
    } else {
      iov[count++] = {f.message.data() + (f.sent - kFramePrefixBytes), left};
    }
    msghdr mh{};
    mh.msg_iov = iov;
    mh.msg_iovlen = static_cast<decltype(mh.msg_iovlen)>(count);
    const ssize_t n = ::sendmsg(s.fd.get(), &mh, MSG_NOSIGNAL);
    if (n < 0) {
      const int err = errno;
      if (err == EINTR) continue;
      if (would_block(err)) {
        s.bucket.idle();  // the peer's window, not the link, holds us back: no catch-up credit
        s.want_pollout = true;
        if (s.blocked_since_s < 0) s.blocked_since_s = now;
        return;
      }
      s.request_close("send failed: " + errno_text(err));
      return;
    }
    const auto wrote = static_cast<std::size_t>(n);
    s.bucket.consume(wrote);
    f.sent += wrote;
    s.queued -= wrote;
    budget -= std::min(budget, wrote);
    if (f.sent == f.total()) s.queue.pop_front();
    if (wrote < allowed) {
      // The kernel's send buffer is full: the stall clock starts now, after this progress.
      s.bucket.idle();
      s.want_pollout = true;
      s.blocked_since_s = now;
      return;
    }
    s.blocked_since_s = -1;
  }
  if (s.queue.empty()) s.bucket.idle();
}

void ServerImpl::check_timeouts(ConnectionState& s, double now, double& next_wake) {
  if (s.closing) return;
  if (s.queue.empty()) s.blocked_since_s = -1;
  if (s.blocked_since_s >= 0) {
    const double deadline = s.blocked_since_s + limits.stall_timeout_s;
    if (now >= deadline) {
      s.request_close("stalled: the peer accepted no bytes for " + seconds_text(now - s.blocked_since_s) + " with " +
                      std::to_string(s.queued) + " bytes queued (stall_timeout_s " +
                      seconds_text(limits.stall_timeout_s) + ")");
      return;
    }
    next_wake = std::min(next_wake, deadline);
  }
  if (s.queued > 0) s.last_activity_s = now;  // a connection with output pending is busy, not idle
  const double deadline = s.last_activity_s + limits.idle_timeout_s;
  if (now >= deadline) {
    s.request_close("idle: no complete request for " + seconds_text(now - s.last_activity_s) + " (idle_timeout_s " +
                    seconds_text(limits.idle_timeout_s) + ")");
    return;
  }
  next_wake = std::min(next_wake, deadline);
}

void ServerImpl::sweep_closed() {
  // Closing is deferred to here so no callback can destroy a connection that the loop
  // (or the callback's caller) is still using.
  std::vector<std::pair<std::uint64_t, std::string>> closed;
  for (auto it = conns.begin(); it != conns.end();) {
    ConnectionState& s = *(*it)->s_;
    if (!s.closing) {
      ++it;
      continue;
    }
    emit(label(s) + " closed: " + s.close_reason);
    closed.emplace_back(s.id, s.close_reason);
    it = conns.erase(it);
  }
  open_count.store(conns.size());
  if (!on_close) return;
  for (const auto& [id, reason] : closed) {
    try {
      on_close(id, reason);
    } catch (const std::exception& e) {
      emit("close handler for connection " + std::to_string(id) + " failed: " + e.what());
    }
  }
}

void ServerImpl::run() {
  std::vector<pollfd> fds;
  last_idle_s = monotonic_seconds();
  while (!stop_requested.load()) {
    double now = monotonic_seconds();
    double next_wake = now + 3600;
    for (std::size_t i = 0; i < conns.size(); ++i) {
      ConnectionState& s = *conns[i]->s_;
      if (!s.closing && !s.want_pollout) flush(s, now, next_wake);
      check_timeouts(s, now, next_wake);
    }
    sweep_closed();
    if (idle_cb) next_wake = std::min(next_wake, last_idle_s + idle_period_s);

    fds.clear();
    fds.push_back({wake_read.get(), POLLIN, 0});
    const bool accepting = now >= accept_paused_until_s;
    if (!accepting) next_wake = std::min(next_wake, accept_paused_until_s);
    fds.push_back({accepting ? listen_fd.get() : -1, POLLIN, 0});
    for (const auto& c : conns) {
      const ConnectionState& s = *c->s_;
      fds.push_back({s.fd.get(), short(POLLIN | (s.want_pollout ? POLLOUT : 0)), 0});
    }
    const double wait = std::max(0.0, next_wake - now);
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(wait);
    ts.tv_nsec = static_cast<long>((wait - double(ts.tv_sec)) * 1e9);
    const int ready = ::ppoll(fds.data(), fds.size(), &ts, nullptr);
    if (ready < 0) {
      if (errno == EINTR) continue;
      fail(ErrorKind::Other, "server poll failed: " + errno_text(errno));
    }
    if (stop_requested.load()) break;
    now = monotonic_seconds();
    if (fds[0].revents) {
      std::uint8_t drain[64];
      while (::read(wake_read.get(), drain, sizeof drain) > 0) {}
    }
    // conns has not changed since fds was built, so fds[2 + i] belongs to conns[i].
    const std::size_t polled = conns.size();
    for (std::size_t i = 0; i < polled; ++i) {
      const short revents = fds[2 + i].revents;
      if (revents == 0) continue;
      Connection& c = *conns[i];
      ConnectionState& s = *c.s_;
      if (s.want_pollout && (revents & (POLLOUT | POLLERR | POLLHUP))) {
        s.want_pollout = false;
        double unused = now;
        flush(s, now, unused);
      }
      if (!s.closing && (revents & (POLLIN | POLLERR | POLLHUP))) read_ready(c, now);
    }
    if (fds[1].revents & POLLIN) accept_ready(now);  // after the loop above: it appends to conns
    if (idle_cb) {
      const double since = now - last_idle_s;
      // Busy sockets do not hold it back: owners use it to refill queues (lazy production),
      // and starving it while POLLOUT keeps firing would throttle exactly the fast links.
      if (since >= idle_period_s) {
        last_idle_s = now;
        try {
          idle_cb();
        } catch (const std::exception& e) {
          emit(std::string("idle callback failed: ") + e.what());
        }
      }
    }
    sweep_closed();
  }
  for (auto& c : conns) c->s_->request_close("server stopping");
  sweep_closed();
}

}  // namespace detail

// --- Connection ---

Connection::Connection(std::unique_ptr<detail::ConnectionState> state) : s_(std::move(state)) {}
Connection::~Connection() = default;

std::uint64_t Connection::id() const { return s_->id; }
std::size_t Connection::queued_bytes() const { return s_->queued; }
bool Connection::closing() const { return s_->closing; }
const std::string& Connection::peer() const { return s_->peer; }
void Connection::close(const std::string& reason) { s_->request_close(reason); }

void Connection::send(std::vector<std::uint8_t> message) {
  detail::ConnectionState& s = *s_;
  if (s.closing) return;
  if (message.empty()) fail(ErrorKind::Usage, "Connection::send: empty message (length 0 is an invalid frame)");
  if (message.size() > std::numeric_limits<std::uint32_t>::max())
    fail(ErrorKind::Usage,
         "Connection::send: message of " + std::to_string(message.size()) + " bytes does not fit a u32 length prefix");
  const std::size_t frame_bytes = kFramePrefixBytes + message.size();
  const std::size_t bound = s.server->limits.max_queued_bytes;
  if (s.queued + frame_bytes > bound) {
    s.request_close("send queue full: " + std::to_string(s.queued) + " bytes queued + a frame of " +
                    std::to_string(frame_bytes) + " would exceed max_queued_bytes " + std::to_string(bound));
    return;
  }
  detail::OutFrame f;
  const auto n = static_cast<std::uint32_t>(message.size());
  f.prefix[0] = std::uint8_t(n);
  f.prefix[1] = std::uint8_t(n >> 8);
  f.prefix[2] = std::uint8_t(n >> 16);
  f.prefix[3] = std::uint8_t(n >> 24);
  f.message = std::move(message);
  f.release_s = monotonic_seconds() + s.server->link.latency_ms * 1e-3;
  s.queue.push_back(std::move(f));
  s.queued += frame_bytes;
}

void Connection::clear_queue() {
  detail::ConnectionState& s = *s_;
  // A frame already begun must be finished, or the peer's framing would be corrupted.
  const bool keep_front = !s.queue.empty() && s.queue.front().sent > 0;
  while (s.queue.size() > (keep_front ? 1u : 0u)) {
    s.queued -= s.queue.back().total() - s.queue.back().sent;
    s.queue.pop_back();
  }
  if (s.queue.empty()) {
    s.want_pollout = false;  // nothing left to wait for, so nothing can stall
    s.blocked_since_s = -1;
  }
  if (s.queue.empty()) s.bucket.idle();
}

// --- FrameServer ---

FrameServer::FrameServer(const std::string& bind_address, int port, ServerLimits limits, LinkModel link,
                         OnFrame on_frame, OnClose on_close, Log log)
    : impl_(std::make_unique<detail::ServerImpl>()) {
  if (port < 0 || port > 65535) fail(ErrorKind::Usage, "invalid port " + std::to_string(port) + " (expected 0..65535)");
  if (bind_address.empty()) fail(ErrorKind::Usage, "empty bind address");
  if (limits.max_clients < 1) fail(ErrorKind::Usage, "max_clients must be at least 1");
  if (limits.max_frame_bytes < 1) fail(ErrorKind::Usage, "max_frame_bytes must be at least 1");
  if (limits.max_queued_bytes < 1) fail(ErrorKind::Usage, "max_queued_bytes must be at least 1");
  if (!(limits.idle_timeout_s > 0) || !(limits.stall_timeout_s > 0))
    fail(ErrorKind::Usage, "idle_timeout_s and stall_timeout_s must be positive");
  if (!(link.bandwidth_bits_per_s >= 0) || !std::isfinite(link.bandwidth_bits_per_s) || !(link.latency_ms >= 0) ||
      !std::isfinite(link.latency_ms))
    fail(ErrorKind::Usage, "link model: bandwidth and latency must be finite and non-negative");
  if (!on_frame) fail(ErrorKind::Usage, "FrameServer needs a frame handler");

  auto& I = *impl_;
  I.limits = limits;
  I.link = link;
  I.on_frame = std::move(on_frame);
  I.on_close = std::move(on_close);
  I.log = std::move(log);

  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port_text = std::to_string(port);
  if (const int rc = ::getaddrinfo(bind_address.c_str(), port_text.c_str(), &hints, &found); rc != 0)
    fail(ErrorKind::Usage, "invalid bind address '" + bind_address + "': " + ::gai_strerror(rc));
  std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> guard(found, &::freeaddrinfo);

  int last_err = 0;
  for (const addrinfo* ai = found; ai; ai = ai->ai_next) {
    UniqueFd fd(::socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol));
    if (!fd) {
      last_err = errno;
      continue;
    }
    const int one = 1;
    ::setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd.get(), ai->ai_addr, ai->ai_addrlen) < 0 || ::listen(fd.get(), 128) < 0) {
      last_err = errno;
      continue;
    }
    I.listen_fd = std::move(fd);
    break;
  }
  if (!I.listen_fd)
    fail(ErrorKind::Other, "cannot bind " + bind_address + ":" + port_text + ": " + errno_text(last_err));
  make_nonblocking(I.listen_fd.get(), "the listening socket");

  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  if (::getsockname(I.listen_fd.get(), reinterpret_cast<sockaddr*>(&bound), &len) < 0)
    fail(ErrorKind::Other, "getsockname failed: " + errno_text(errno));
  const std::string text = address_text(reinterpret_cast<const sockaddr*>(&bound));
  I.port = std::stoi(text.substr(text.rfind(':') + 1));

  int pipe_fds[2];
  if (::pipe(pipe_fds) < 0) fail(ErrorKind::Other, "cannot create the server's wake pipe: " + errno_text(errno));
  I.wake_read.reset(pipe_fds[0]);
  I.wake_write.reset(pipe_fds[1]);
  make_nonblocking(I.wake_read.get(), "the wake pipe");
  make_nonblocking(I.wake_write.get(), "the wake pipe");
}

FrameServer::~FrameServer() = default;

int FrameServer::port() const { return impl_->port; }
void FrameServer::run() { impl_->run(); }

void FrameServer::stop() {
  // Only an atomic store and write(2): both are async-signal-safe. errno is preserved
  // because a signal handler may interrupt code that is about to read it.
  const int saved = errno;
  impl_->stop_requested.store(true);
  const std::uint8_t byte = 1;
  [[maybe_unused]] const ssize_t n = ::write(impl_->wake_write.get(), &byte, 1);
  errno = saved;
}

void FrameServer::set_idle_callback(std::function<void()> cb, int ms) {
  impl_->idle_cb = std::move(cb);
  impl_->idle_period_s = std::max(1, ms) * 1e-3;
}

std::size_t FrameServer::connections() const { return impl_->open_count.load(); }

Connection* FrameServer::find(std::uint64_t id) {
  for (auto& c : impl_->conns)
    if (c->id() == id && !c->closing()) return c.get();
  return nullptr;
}

}  // namespace fwvr::net
