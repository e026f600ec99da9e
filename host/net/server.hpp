#pragma once
// A single-threaded server of length-prefixed frames (net/frame.hpp) on Boost.Asio (the
// library under fwvr view's Boost.Beast, so both servers share one network stack). Each
// connection has a bounded incoming frame size, a
// bounded outgoing queue, idle and stall timeouts, and an optional link model that
// throttles what it sends to a given bandwidth and latency so slow links can be measured
// on loopback. A misbehaving peer gets its own connection closed with a logged reason;
// the others keep being served. Messages are opaque bytes: meaning lives in host/stream/.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace fwvr::net {

struct LinkModel {
  double bandwidth_bits_per_s = 0;  // 0 = unlimited
  double latency_ms = 0;            // one-way delay added before a frame's first byte leaves
};

struct ServerLimits {
  int max_clients = 16;                       // beyond: accept, then close at once with reason "too many clients"
  std::size_t max_frame_bytes = 1u << 20;     // incoming frames (requests are small)
  std::size_t max_queued_bytes = 256u << 20;  // per connection outgoing; send() beyond → connection closed, reason
                                              // logged (counts unsent bytes; memory held is at most this plus the
                                              // already-sent part of the one frame in flight)
  double idle_timeout_s = 60;                 // no complete incoming frame for this long → closed
                                              // (the clock is paused while outgoing bytes are queued: a busy
  // download is not idle; a peer that stops reading meets the stall timeout)
  double stall_timeout_s = 10;  // outgoing bytes queued but none accepted by the peer for this long → closed
};

namespace detail {
struct ServerImpl;
struct ConnectionState;
}  // namespace detail

// One accepted peer. Only the server creates these. A reference stays valid until the
// connection closes: the server destroys it (between callbacks, never during one) before
// calling OnClose(id), and find(id) returns nullptr from the moment close() is requested.
// Not thread-safe: use it from the server's callbacks (OnFrame, the idle callback, OnClose
// of another connection) only.
class Connection {
 public:
  std::uint64_t id() const;
  void send(std::vector<std::uint8_t> message);  // queued as one frame (prefix added); obeys the link model
  void clear_queue();  // drops queued frames not yet begun (a frame partly written is finished)
  std::size_t queued_bytes() const;
  void close(const std::string& reason);  // closed after this callback returns; reason logged

  bool closing() const;             // close() was called (by the owner or the server); sends are ignored
  const std::string& peer() const;  // "address:port" of the remote end, for log lines

  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

 private:
  friend struct detail::ServerImpl;
  explicit Connection(std::shared_ptr<detail::ConnectionState> state);
  std::shared_ptr<detail::ConnectionState> s_;  // shared with the I/O handlers in flight
};

class FrameServer {
 public:
  using OnFrame = std::function<void(Connection&, std::vector<std::uint8_t>&& message)>;
  using OnClose = std::function<void(std::uint64_t id, const std::string& reason)>;
  using Log = std::function<void(const std::string& line)>;  // one line per event (connect, close + reason)
  // Binds and listens (port 0 = ephemeral); Error(Usage) for a bad address, Error(Other) naming errno for bind
  // failures. Without a Log, event lines go to stderr.
  FrameServer(const std::string& bind_address, int port, ServerLimits limits, LinkModel link, OnFrame on_frame,
              OnClose on_close = {}, Log log = {});
  ~FrameServer();
  FrameServer(const FrameServer&) = delete;
  FrameServer& operator=(const FrameServer&) = delete;

  int port() const;  // the bound port
  void run();        // event loop on the calling thread until stop(); callbacks run on this thread
  void stop();       // thread-safe and async-signal-safe (self-pipe); run() returns after closing all connections
  // Called by run() every `ms` (lets the owner do deferred work, e.g. produce the next level lazily), whether or
  // not sockets are busy: a producer refilling queues must not be starved by the writes it feeds.
  void set_idle_callback(std::function<void()> cb, int ms = 5);
  // Runs `fn` on the loop thread once the current callback has returned and the frames already
  // read with it have been delivered (e.g. to act on the latest of a burst of requests). Loop thread only.
  void defer(std::function<void()> fn);
  std::size_t connections() const;  // open connections; safe to call from any thread

  // The open connection with this id, or nullptr once it is closing or closed. Loop thread only.
  Connection* find(std::uint64_t id);

 private:
  std::unique_ptr<detail::ServerImpl> impl_;
};

}  // namespace fwvr::net
