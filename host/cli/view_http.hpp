#pragma once
// The transport of `fwvr view`: HTTP for the one page, WebSocket for the viewer's requests
// and frames, on one thread (Boost.Beast over Boost.Asio, Debian's libboost-dev: a maintained
// HTTP/WebSocket implementation, so the handshake, masking, fragmentation and close codes are
// not hand-written here). Rendering runs in the loop's handlers, as in `fwvr serve`.
//
// Per connection: at most one frame being written and one pending request (the handler
// merges requests: latest wins), so a slow client drops frames instead of queueing them.
// Only GET / (and /index.html) is served, from memory; WebSocket upgrades are accepted at /ws
// only when Origin is this server's own (http:// + the Host header, and the Host is one of
// this server's names: the loopback names, a non-wildcard bind address and allowed_hosts,
// each with the port, whatever the bind address, so a wildcard bind still resists DNS
// rebinding); a text message over max_message bytes, a binary message or a
// malformed frame closes that connection only.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fwvr::cli {

// One viewer: what a connection's messages mean. Runs on the loop thread.
class ViewHandler {
 public:
  virtual ~ViewHandler() = default;
  virtual std::string hello() = 0;  // the first text message sent after the handshake
  // A text message from the page; throws (std::exception) for a malformed one, which
  // closes this connection with the exception's text as the reason.
  virtual void on_message(const std::string& text) = 0;
  // The next binary message to send, or nothing when idle. Called whenever no write is in
  // flight, after every message received and after every write completes.
  virtual std::optional<std::vector<std::uint8_t>> next_frame() = 0;
};

struct ViewHttpOptions {
  std::string bind = "127.0.0.1";
  int port = 0;
  std::string page;  // the HTML served at /
  // Host names besides the loopback ones and the bind address ("viewer.lan", or with a port:
  // "viewer.lan:8080"); matched case-insensitively against the Host header, port included.
  std::vector<std::string> allowed_hosts;
  std::size_t max_message = 4096;  // bytes per incoming WebSocket message
  int max_clients = 8;             // open connections (HTTP and WebSocket)
  double idle_timeout_s = 600;     // a WebSocket with no traffic (pings answered count) is closed
  // A slow link for tests and demos: each frame waits this long before it is written (one frame
  // in flight, so a page behind such a link sees fewer frames, not later ones).
  double latency_ms = 0;
  std::function<void(const std::string&)> log;  // one line per event
};

// "NAME:PORT" for an --allow-host NAME (PORT added unless given; a bare IPv6 address is
// bracketed); Error(Usage) naming it when it is not a host name.
std::string host_with_port(const std::string& name, int port);

class ViewHttpServer {
 public:
  using Factory = std::function<std::unique_ptr<ViewHandler>(std::uint64_t connection_id)>;
  // Binds and listens; Error(Usage) for a bad address, Error(Other) when binding fails.
  ViewHttpServer(const ViewHttpOptions& options, Factory factory);
  ~ViewHttpServer();
  int port() const;
  void run();   // until stop() or SIGINT / SIGTERM
  void stop();  // thread-safe

  struct Impl;  // view_http.cpp (public so its sessions can name it)

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace fwvr::cli
