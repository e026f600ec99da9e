#include "net/server.hpp"

// <utility> first: Boost 1.74's asio uses std::exchange without including it (GCC 12, C++20).
#include <utility>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/steady_timer.hpp>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <iostream>
#include <limits>

#include "fwvr/error.hpp"
#include "net/frame.hpp"
#include "net/socket_util.hpp"
#include "net/token_bucket.hpp"

namespace fwvr::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using error_code = boost::system::error_code;

namespace {

constexpr std::size_t kReadChunk = 64u << 10;
// Bytes handed to one write: the other connections' handlers run between writes.
constexpr std::size_t kWriteBudget = 4u << 20;
// Timeouts are checked this often (besides the idle callback's own period).
constexpr double kSweepPeriodS = 0.02;

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

// "strerror (errno N)" for system errors, as the messages before Asio said; Asio's text otherwise.
std::string error_text(const error_code& ec) {
  if (ec.category() == boost::system::system_category()) return errno_text(ec.value());
  return ec.message();
}

std::string endpoint_text(const tcp::endpoint& ep) {
  return address_text(reinterpret_cast<const sockaddr*>(ep.data()));
}

asio::steady_timer::time_point at_seconds(double s) {
  const double now = monotonic_seconds();
  return asio::steady_timer::clock_type::now() + std::chrono::duration_cast<asio::steady_timer::duration>(
                                                     std::chrono::duration<double>(std::max(0.0, s - now)));
}

}  // namespace

// stop() runs in signal handlers, where only lock-free atomics and write(2) are safe.
static_assert(std::atomic<bool>::is_always_lock_free);

namespace detail {

struct OutFrame {
  std::uint8_t prefix[kFramePrefixBytes];
  std::vector<std::uint8_t> message;
  std::size_t sent = 0;  // bytes of prefix + message already accepted by the kernel
  double release_s = 0;  // the link model's latency: no byte leaves before this
  std::size_t total() const { return kFramePrefixBytes + message.size(); }
};

// Held by shared_ptr from every pending handler: a connection closed by the sweep is gone
// (`gone`) but its state lives until the last cancelled handler has run.
struct ConnectionState {
  ServerImpl* server = nullptr;
  Connection* owner = nullptr;  // null once swept
  std::uint64_t id = 0;
  tcp::socket socket;
  asio::steady_timer write_timer;  // the link model's waits (latency, bandwidth)
  std::string peer;
  FrameReader reader;
  std::array<std::uint8_t, kReadChunk> read_buf{};
  std::deque<OutFrame> queue;
  std::size_t queued = 0;  // unsent bytes over all queued frames, prefixes included
  TokenBucket bucket;
  double last_activity_s = 0;  // last complete incoming frame (or accept, or a busy queue)
  double write_since_s = -1;   // a write is in flight since then (the peer accepts no bytes meanwhile)
  std::size_t write_allowed = 0;
  bool writing = false, waiting = false;
  bool closing = false;
  std::string close_reason;

  ConnectionState(tcp::socket s, std::size_t max_frame, double bytes_per_s, double now)
      : socket(std::move(s)),
        write_timer(socket.get_executor()),
        reader(max_frame),
        bucket(bytes_per_s, now),
        last_activity_s(now) {}

  void request_close(const std::string& reason);
};

struct ServerImpl {
  ServerLimits limits;
  LinkModel link;
  FrameServer::OnFrame on_frame;
  FrameServer::OnClose on_close;
  FrameServer::Log log;
  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  asio::steady_timer accept_pause{ioc};
  asio::steady_timer sweep_timer{ioc};
  asio::steady_timer idle_timer{ioc};
  int port = 0;
  // Self-pipe: stop() writes one byte (async-signal-safe), the loop reads it and shuts down.
  UniqueFd wake_write;
  asio::posix::stream_descriptor wake_read{ioc};
  std::uint8_t wake_byte = 0;
  std::atomic<bool> stop_requested{false};
  std::atomic<std::size_t> open_count{0};
  std::vector<std::unique_ptr<Connection>> conns;
  std::uint64_t next_id = 1;
  std::function<void()> idle_cb;
  double idle_period_s = 0.005;
  bool sweep_posted = false;
  bool stopping = false;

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

  void accept();
  void on_accept(const error_code& ec, tcp::socket socket);
  void read(const std::shared_ptr<ConnectionState>& s);
  void on_read(const std::shared_ptr<ConnectionState>& s, const error_code& ec, std::size_t n);
  void flush(const std::shared_ptr<ConnectionState>& s);
  void on_write(const std::shared_ptr<ConnectionState>& s, const error_code& ec, std::size_t n);
  void wait_until(const std::shared_ptr<ConnectionState>& s, double when);
  void check_timeouts(ConnectionState& s, double now);
  void post_sweep();
  void sweep_closed();
  void schedule_sweep_timer();
  void schedule_idle();
  void wait_for_stop();
  void shut_down();
  std::shared_ptr<ConnectionState> state_of(Connection& c);
  void run();
};

void ConnectionState::request_close(const std::string& reason) {
  if (closing) return;  // the first reason is the real one
  closing = true;
  close_reason = reason;
  server->post_sweep();
}

}  // namespace detail

namespace detail {

std::shared_ptr<ConnectionState> ServerImpl::state_of(Connection& c) { return c.s_; }

void ServerImpl::accept() {
  acceptor.async_accept([this](const error_code& ec, tcp::socket socket) { on_accept(ec, std::move(socket)); });
}

void ServerImpl::on_accept(const error_code& ec, tcp::socket socket) {
  if (stopping) return;
  if (ec) {
    if (ec == asio::error::operation_aborted) return;
    if (ec == asio::error::connection_aborted || ec == asio::error::interrupted) return accept();
    // EMFILE and the like: pause, so a readable listener does not spin the loop.
    emit("accept failed: " + error_text(ec) + "; not accepting for 100 ms");
    accept_pause.expires_after(std::chrono::milliseconds(100));
    accept_pause.async_wait([this](const error_code& e) {
      if (!e && !stopping) accept();
    });
    return;
  }
  const std::uint64_t id = next_id++;
  error_code e2;
  const tcp::endpoint ep = socket.remote_endpoint(e2);
  const std::string peer = e2 ? std::string("?") : endpoint_text(ep);
  if (conns.size() >= static_cast<std::size_t>(limits.max_clients)) {
    // Accepting and closing at once (rather than leaving it in the backlog) tells the
    // peer immediately and keeps the backlog free for the clients we do serve.
    emit("connection " + std::to_string(id) + " (" + peer + ") closed: too many clients (max_clients " +
         std::to_string(limits.max_clients) + ")");
    socket.close(e2);
    return accept();
  }
  // Small request frames must not wait behind a 40 ms delayed ACK.
  socket.set_option(tcp::no_delay(true), e2);
  set_cloexec(socket.native_handle());
  const double now = monotonic_seconds();
  auto state = std::make_shared<ConnectionState>(std::move(socket), limits.max_frame_bytes,
                                                 link.bandwidth_bits_per_s / 8.0, now);
  state->server = this;
  state->id = id;
  state->peer = peer;
  conns.push_back(std::unique_ptr<Connection>(new Connection(state)));
  state->owner = conns.back().get();
  open_count.store(conns.size());
  emit("connection " + std::to_string(id) + " (" + peer + ") opened");
  read(state);
  accept();
}

void ServerImpl::read(const std::shared_ptr<ConnectionState>& s) {
  s->socket.async_read_some(asio::buffer(s->read_buf),
                            [this, s](const error_code& ec, std::size_t n) { on_read(s, ec, n); });
}

void ServerImpl::on_read(const std::shared_ptr<ConnectionState>& s, const error_code& ec, std::size_t n) {
  if (!s->owner || s->closing) return;
  if (ec) {
    if (ec == asio::error::eof) {
      if (s->reader.buffered() > 0) {
        s->request_close("peer closed the connection mid-frame (truncated frame: " +
                         std::to_string(s->reader.buffered()) + " bytes of an incomplete frame)");
      } else {
        s->request_close("peer closed the connection");
      }
    } else if (ec != asio::error::operation_aborted) {
      s->request_close("receive failed: " + error_text(ec));
    }
    return;
  }
  try {
    s->reader.feed(s->read_buf.data(), n);
  } catch (const Error& e) {
    s->request_close(std::string("bad frame: ") + e.what());
    return;
  }
  std::vector<std::uint8_t> message;
  const double now = monotonic_seconds();
  while (!s->closing && s->reader.next(message)) {
    s->last_activity_s = now;
    try {
      on_frame(*s->owner, std::move(message));
    } catch (const std::exception& e) {
      s->request_close(std::string("request handler failed: ") + e.what());
    }
    message.clear();
    if (!s->owner) return;  // the handler stopped the server
  }
  if (!s->closing) read(s);
}

void ServerImpl::wait_until(const std::shared_ptr<ConnectionState>& s, double when) {
  s->waiting = true;
  s->write_timer.expires_at(at_seconds(when));
  s->write_timer.async_wait([this, s](const error_code& ec) {
    s->waiting = false;
    if (!ec && s->owner && !s->closing) flush(s);
  });
}

void ServerImpl::flush(const std::shared_ptr<ConnectionState>& sp) {
  ConnectionState& s = *sp;
  if (s.closing || s.writing || s.waiting || !s.owner) return;
  if (s.queue.empty()) {
    s.bucket.idle();
    return;
  }
  OutFrame& f = s.queue.front();
  const double now = monotonic_seconds();
  if (f.release_s > now) {
    s.bucket.idle();
    return wait_until(sp, f.release_s);
  }
  const std::size_t want = std::min(f.total() - f.sent, kWriteBudget);
  const std::size_t allowed = s.bucket.allowance(want, now);
  if (allowed == 0) return wait_until(sp, s.bucket.ready_at(want, now));
  // The prefix and the message go out in one write without copying them together.
  std::array<asio::const_buffer, 2> buffers;
  std::size_t count = 0, left = allowed;
  if (f.sent < kFramePrefixBytes) {
    const std::size_t p = std::min(left, kFramePrefixBytes - f.sent);
    buffers[count++] = asio::buffer(f.prefix + f.sent, p);
    left -= p;
    if (left > 0) buffers[count++] = asio::buffer(f.message.data(), left);
  } else {
    buffers[count++] = asio::buffer(f.message.data() + (f.sent - kFramePrefixBytes), left);
  }
  s.writing = true;
  s.write_since_s = now;
  s.write_allowed = allowed;
  auto done = [this, sp](const error_code& ec, std::size_t n) { on_write(sp, ec, n); };
  if (count == 1) {
    s.socket.async_write_some(asio::buffer(buffers[0]), std::move(done));
  } else {
    s.socket.async_write_some(buffers, std::move(done));
  }
}

void ServerImpl::on_write(const std::shared_ptr<ConnectionState>& sp, const error_code& ec, std::size_t n) {
  ConnectionState& s = *sp;
  s.writing = false;
  s.write_since_s = -1;
  if (!s.owner || s.closing) return;
  if (ec) {
    if (ec != asio::error::operation_aborted) s.request_close("send failed: " + error_text(ec));
    return;
  }
  s.bucket.consume(n);
  OutFrame& f = s.queue.front();
  f.sent += n;
  s.queued -= n;
  if (f.sent == f.total()) s.queue.pop_front();
  // Fewer bytes than offered: the peer's window, not the link, holds us back (no catch-up credit).
  if (n < s.write_allowed) s.bucket.idle();
  flush(sp);
}

void ServerImpl::check_timeouts(ConnectionState& s, double now) {
  if (s.closing) return;
  if (s.writing && s.write_since_s >= 0 && now - s.write_since_s >= limits.stall_timeout_s) {
    s.request_close("stalled: the peer accepted no bytes for " + seconds_text(now - s.write_since_s) + " with " +
                    std::to_string(s.queued) + " bytes queued (stall_timeout_s " +
                    seconds_text(limits.stall_timeout_s) + ")");
    return;
  }
  if (s.queued > 0) s.last_activity_s = now;  // a connection with output pending is busy, not idle
  if (now - s.last_activity_s >= limits.idle_timeout_s)
    s.request_close("idle: no complete request for " + seconds_text(now - s.last_activity_s) + " (idle_timeout_s " +
                    seconds_text(limits.idle_timeout_s) + ")");
}

void ServerImpl::post_sweep() {
  if (sweep_posted) return;
  sweep_posted = true;
  // Closing is deferred to a handler of its own, so no callback can destroy a connection
  // that its caller is still using.
  asio::post(ioc, [this] {
    sweep_posted = false;
    sweep_closed();
  });
}

void ServerImpl::sweep_closed() {
  std::vector<std::pair<std::uint64_t, std::string>> closed;
  for (auto it = conns.begin(); it != conns.end();) {
    auto s = state_of(**it);
    if (!s->closing) {
      ++it;
      continue;
    }
    emit(label(*s) + " closed: " + s->close_reason);
    closed.emplace_back(s->id, s->close_reason);
    s->owner = nullptr;
    error_code ignored;
    s->write_timer.cancel();
    s->socket.close(ignored);  // handlers in flight see operation_aborted and a gone owner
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

void ServerImpl::schedule_sweep_timer() {
  sweep_timer.expires_after(
      std::chrono::duration_cast<asio::steady_timer::duration>(std::chrono::duration<double>(kSweepPeriodS)));
  sweep_timer.async_wait([this](const error_code& ec) {
    if (ec || stopping) return;
    const double now = monotonic_seconds();
    for (auto& c : conns) check_timeouts(*state_of(*c), now);
    schedule_sweep_timer();
  });
}

void ServerImpl::schedule_idle() {
  if (!idle_cb) return;
  idle_timer.expires_after(
      std::chrono::duration_cast<asio::steady_timer::duration>(std::chrono::duration<double>(idle_period_s)));
  idle_timer.async_wait([this](const error_code& ec) {
    if (ec || stopping) return;
    // Busy sockets do not hold it back: owners use it to refill queues (lazy production).
    try {
      idle_cb();
    } catch (const std::exception& e) {
      emit(std::string("idle callback failed: ") + e.what());
    }
    if (!stopping) schedule_idle();
  });
}

void ServerImpl::wait_for_stop() {
  wake_read.async_read_some(asio::buffer(&wake_byte, 1), [this](const error_code& ec, std::size_t) {
    if (ec == asio::error::operation_aborted) return;
    if (stop_requested.load()) return shut_down();
    wait_for_stop();
  });
}

void ServerImpl::shut_down() {
  stopping = true;
  for (auto& c : conns) state_of(*c)->request_close("server stopping");
  sweep_closed();
  error_code ignored;
  acceptor.cancel(ignored);
  accept_pause.cancel();
  sweep_timer.cancel();
  idle_timer.cancel();
  ioc.stop();
}

void ServerImpl::run() {
  if (stop_requested.load()) return shut_down();  // stopped before (or again): nothing to serve
  stopping = false;
  ioc.restart();
  accept();
  wait_for_stop();
  schedule_sweep_timer();
  schedule_idle();
  ioc.run();
}

}  // namespace detail

// --- Connection ---

Connection::Connection(std::shared_ptr<detail::ConnectionState> state) : s_(std::move(state)) {}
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
  // Started from a handler of its own, so a close() later in this callback drops it unsent.
  auto state = s_;
  asio::post(s.server->ioc, [state] {
    if (state->owner) state->server->flush(state);
  });
}

void Connection::clear_queue() {
  detail::ConnectionState& s = *s_;
  // A frame already begun (or being written) must be finished, or the peer's framing would be corrupted.
  const bool keep_front = !s.queue.empty() && (s.queue.front().sent > 0 || s.writing);
  while (s.queue.size() > (keep_front ? 1u : 0u)) {
    s.queued -= s.queue.back().total() - s.queue.back().sent;
    s.queue.pop_back();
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

  const std::string port_text = std::to_string(port);
  error_code ec;
  tcp::resolver resolver(I.ioc);
  const auto found =
      resolver.resolve(bind_address, port_text, tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || found.empty())
    fail(ErrorKind::Usage, "invalid bind address '" + bind_address + "': " + (ec ? ec.message() : "no address"));
  error_code last;
  for (const auto& entry : found) {
    error_code e;
    tcp::acceptor a(I.ioc);
    a.open(entry.endpoint().protocol(), e);
    if (!e) a.set_option(tcp::acceptor::reuse_address(true), e);
    if (!e) a.bind(entry.endpoint(), e);
    if (!e) a.listen(128, e);
    if (e) {
      last = e;
      continue;
    }
    I.acceptor = std::move(a);
    break;
  }
  if (!I.acceptor.is_open())
    fail(ErrorKind::Other, "cannot bind " + bind_address + ":" + port_text + ": " + error_text(last));
  I.port = I.acceptor.local_endpoint().port();
  set_cloexec(I.acceptor.native_handle());

  int pipe_fds[2];
  if (::pipe(pipe_fds) < 0) fail(ErrorKind::Other, "cannot create the server's wake pipe: " + errno_text(errno));
  I.wake_read.assign(pipe_fds[0]);
  I.wake_write.reset(pipe_fds[1]);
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

void FrameServer::defer(std::function<void()> fn) {
  asio::post(impl_->ioc, [this, fn = std::move(fn)] {
    if (impl_->stopping) return;
    try {
      fn();
    } catch (const std::exception& e) {
      impl_->emit(std::string("deferred callback failed: ") + e.what());
    }
  });
}

std::size_t FrameServer::connections() const { return impl_->open_count.load(); }

Connection* FrameServer::find(std::uint64_t id) {
  for (auto& c : impl_->conns)
    if (c->id() == id && !c->closing()) return c.get();
  return nullptr;
}

}  // namespace fwvr::net
