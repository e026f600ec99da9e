// Boost.Beast HTTP + WebSocket server of `fwvr view` (see view_http.hpp for the rules).
#include "cli/view_http.hpp"

// <utility> first: Boost 1.74's asio uses std::exchange without including it (GCC 12, C++20).
#include <utility>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <iostream>

#include "fwvr/error.hpp"

namespace fwvr::cli {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct ViewHttpServer::Impl {
  // Declared before the io_context: sessions still pending in it when it is destroyed use them.
  ViewHttpOptions o;
  Factory factory;
  int open = 0;
  std::uint64_t next_id = 1;
  int port = 0;
  std::vector<std::string> hosts;  // "name:port", lower case: the Host headers served
  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  asio::signal_set signals{ioc, SIGINT, SIGTERM};

  void log(const std::string& line) const {
    if (o.log)
      o.log(line);
    else
      std::cerr << line << std::endl;
  }
  bool host_ok(const std::string& host) const {
    const std::string h = lower(host);
    return std::find(hosts.begin(), hosts.end(), h) != hosts.end();
  }
  static std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  void accept();
};

namespace {

// Counts a connection against max_clients for as long as one of its sessions lives.
struct Slot {
  ViewHttpServer::Impl* s;
  explicit Slot(ViewHttpServer::Impl* server) : s(server) { ++s->open; }
  ~Slot() { --s->open; }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;
};

std::string label(std::uint64_t id, const std::string& peer) {
  return "connection " + std::to_string(id) + " (" + peer + ")";
}

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(ViewHttpServer::Impl* s, std::shared_ptr<Slot> slot, tcp::socket socket, std::uint64_t id, std::string peer)
      : s_(s),
        slot_(std::move(slot)),
        ws_(std::move(socket)),
        delay_(ws_.get_executor()),
        id_(id),
        peer_(std::move(peer)) {}

  void start(http::request<http::empty_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    auto t = websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.idle_timeout = std::chrono::milliseconds(static_cast<long>(s_->o.idle_timeout_s * 1000));
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.read_message_max(s_->o.max_message);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& r) { r.set(http::field::server, "fwvr view"); }));
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) { self->on_accept(ec); });
  }

 private:
  void on_accept(beast::error_code ec) {
    if (ec) {
      s_->log(label(id_, peer_) + " closed: WebSocket handshake failed: " + ec.message());
      return;
    }
    try {
      handler_ = s_->factory(id_);
      hello_ = handler_->hello();
    } catch (const std::exception& e) {
      close_with(websocket::close_code::internal_error, e.what());
      return;
    }
    s_->log(label(id_, peer_) + " viewer opened");
    writing_ = true;
    ws_.text(true);
    ws_.async_write(asio::buffer(hello_),
                    [self = shared_from_this()](beast::error_code e, std::size_t) { self->on_write(e); });
    read();
  }

  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      finish(ec == websocket::error::closed ? std::string("closed by the page") : "read: " + ec.message());
      return;
    }
    if (!ws_.got_text()) {
      close_with(websocket::close_code::bad_payload, "binary message (requests are JSON text)");
      return;
    }
    const std::string text = beast::buffers_to_string(in_.data());
    in_.consume(in_.size());
    try {
      handler_->on_message(text);
    } catch (const std::exception& e) {
      close_with(websocket::close_code::policy_error, std::string("bad request: ") + e.what());
      return;
    }
    pump();
    read();
  }

  // One frame in flight at most: the handler keeps only the latest request meanwhile.
  void pump() {
    if (writing_ || closing_) return;
    std::optional<std::vector<std::uint8_t>> frame;
    try {
      frame = handler_->next_frame();
    } catch (const std::exception& e) {
      close_with(websocket::close_code::internal_error, std::string("render failed: ") + e.what());
      return;
    }
    if (!frame) return;
    out_ = std::move(*frame);
    writing_ = true;
    if (s_->o.latency_ms > 0) {
      delay_.expires_after(std::chrono::microseconds(static_cast<long>(s_->o.latency_ms * 1000)));
      delay_.async_wait([self = shared_from_this()](beast::error_code) { self->write(); });
    } else {
      write();
    }
  }

  void write() {
    if (closing_) return;
    ws_.binary(true);
    ws_.async_write(asio::buffer(out_),
                    [self = shared_from_this()](beast::error_code e, std::size_t) { self->on_write(e); });
  }

  void on_write(beast::error_code ec) {
    writing_ = false;
    if (ec) {
      finish("write: " + ec.message());
      return;
    }
    // Posted, so requests that arrived meanwhile are read before the next frame is made.
    asio::post(ws_.get_executor(), [self = shared_from_this()] { self->pump(); });
  }

  void close_with(websocket::close_code code, std::string reason) {
    if (closing_) return;
    closing_ = true;
    s_->log(label(id_, peer_) + " closed: " + reason);
    if (reason.size() > 120) reason.resize(120);  // a close frame's reason is at most 123 bytes
    ws_.async_close(websocket::close_reason(code, reason), [self = shared_from_this()](beast::error_code) {});
  }

  void finish(const std::string& reason) {
    if (closing_) return;
    closing_ = true;
    s_->log(label(id_, peer_) + " closed: " + reason);
  }

  ViewHttpServer::Impl* s_;
  std::shared_ptr<Slot> slot_;
  websocket::stream<beast::tcp_stream> ws_;
  asio::steady_timer delay_;
  std::uint64_t id_;
  std::string peer_;
  beast::flat_buffer in_;
  std::unique_ptr<ViewHandler> handler_;
  std::string hello_;
  std::vector<std::uint8_t> out_;
  bool writing_ = false, closing_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(ViewHttpServer::Impl* s, tcp::socket socket, std::uint64_t id, std::string peer)
      : s_(s), slot_(std::make_shared<Slot>(s)), stream_(std::move(socket)), id_(id), peer_(std::move(peer)) {}

  void read() {
    parser_.emplace();
    parser_->header_limit(8192);
    parser_->body_limit(0);  // the page takes no uploads
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec != http::error::end_of_stream && ec != beast::error::timeout)
        s_->log(label(id_, peer_) + " closed: bad HTTP request: " + ec.message());
      stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      return;
    }
    auto& req = parser_->get();
    const std::string host(req[http::field::host]);
    const std::string target(req.target());
    if (websocket::is_upgrade(req)) {
      const std::string origin(req[http::field::origin]);
      if (target != "/ws") return respond(http::status::not_found, "no WebSocket endpoint " + target + "\n", false);
      // The server's own page only: another site's script in the same browser is refused,
      // and a Host that is not this server's (DNS rebinding) too.
      if (!s_->host_ok(host) || origin != "http://" + host) {
        s_->log(label(id_, peer_) + " closed: WebSocket refused: Origin '" + origin + "', Host '" + host + "'");
        return respond(http::status::forbidden, "WebSocket origin refused\n", false);
      }
      std::make_shared<WsSession>(s_, slot_, stream_.release_socket(), id_, peer_)->start(parser_->release());
      return;
    }
    if (!s_->host_ok(host)) return respond(http::status::misdirected_request, "unknown Host\n", false);
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return respond(http::status::method_not_allowed, "GET only\n", req.keep_alive());
    if (target != "/" && target != "/index.html")
      return respond(http::status::not_found, "not found\n", req.keep_alive());
    respond(http::status::ok, s_->o.page, req.keep_alive(), "text/html; charset=utf-8",
            req.method() == http::verb::head);
  }

  void respond(http::status status, const std::string& body, bool keep_alive,
               const char* type = "text/plain; charset=utf-8", bool head = false) {
    res_ = {};
    res_.result(status);
    res_.version(11);
    res_.set(http::field::server, "fwvr view");
    res_.set(http::field::content_type, type);
    res_.set(http::field::cache_control, "no-store");
    res_.set("X-Content-Type-Options", "nosniff");
    res_.keep_alive(keep_alive);
    if (!head) res_.body() = body;
    res_.prepare_payload();
    if (head) res_.content_length(body.size());
    http::async_write(stream_, res_, [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
      if (!ec && keep_alive) return self->read();
      self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    });
  }

  ViewHttpServer::Impl* s_;
  std::shared_ptr<Slot> slot_;
  beast::tcp_stream stream_;
  std::uint64_t id_;
  std::string peer_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> parser_;
  http::response<http::string_body> res_;
};

}  // namespace

std::string host_with_port(const std::string& name, int port) {
  auto bad = [&](const std::string& why) { fail(ErrorKind::Usage, "--allow-host '" + name + "': " + why); };
  if (name.empty()) bad("empty");
  for (char ch : name)
    if (const auto c = static_cast<unsigned char>(ch); c <= 0x20 || c >= 0x7f || c == '/' || c == '@')
      bad("not a host name (expected NAME or NAME:PORT)");
  const std::string p = ":" + std::to_string(port);
  if (name.front() == '[') {  // [v6] or [v6]:port
    const auto close = name.find(']');
    if (close == std::string::npos) bad("unclosed '['");
    return close + 1 == name.size() ? name + p : name;
  }
  const auto colons = std::count(name.begin(), name.end(), ':');
  if (colons > 1) return "[" + name + "]" + p;  // a bare IPv6 address
  if (colons == 1) {
    const std::string port_text = name.substr(name.find(':') + 1);
    if (port_text.empty() || port_text.find_first_not_of("0123456789") != std::string::npos || port_text.size() > 5)
      bad("the port after ':' must be a number");
    return name;
  }
  return name + p;
}

void ViewHttpServer::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == asio::error::operation_aborted) return;
      log("accept failed: " + ec.message());
    } else {
      const std::uint64_t id = next_id++;
      beast::error_code e2;
      const auto ep = socket.remote_endpoint(e2);
      const std::string peer = e2 ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
      if (open >= o.max_clients) {
        log(label(id, peer) + " closed: too many clients (max " + std::to_string(o.max_clients) + ")");
        socket.close(e2);
      } else {
        socket.set_option(tcp::no_delay(true), e2);  // frames are small and latency-bound
        std::make_shared<HttpSession>(this, std::move(socket), id, peer)->read();
      }
    }
    accept();
  });
}

ViewHttpServer::ViewHttpServer(const ViewHttpOptions& options, Factory factory) : impl_(std::make_shared<Impl>()) {
  Impl& I = *impl_;
  I.o = options;
  I.factory = std::move(factory);
  if (I.o.port < 0 || I.o.port > 65535)
    fail(ErrorKind::Usage, "--port " + std::to_string(I.o.port) + ": must be 0..65535 (0 = any free port)");
  beast::error_code ec;
  tcp::resolver resolver(I.ioc);
  const auto found =
      resolver.resolve(I.o.bind, std::to_string(I.o.port), tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || found.empty()) fail(ErrorKind::Usage, "--bind " + I.o.bind + ": not an address (" + ec.message() + ")");
  const tcp::endpoint ep = found.begin()->endpoint();
  I.acceptor.open(ep.protocol(), ec);
  if (!ec) I.acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) I.acceptor.bind(ep, ec);
  if (!ec) I.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) fail(ErrorKind::Other, "cannot bind " + I.o.bind + ":" + std::to_string(I.o.port) + ": " + ec.message());
  I.port = I.acceptor.local_endpoint().port();
  const auto addr = ep.address();
  const std::string p = ":" + std::to_string(I.port);
  // The names a browser may use for this server. A wildcard bind (0.0.0.0, ::) names no host
  // by itself: any other name must be allowed explicitly, or a rebinding DNS name would pass.
  I.hosts = {"localhost" + p, "127.0.0.1" + p, "[::1]" + p};
  if (!addr.is_unspecified()) {
    I.hosts.push_back((addr.is_v6() ? "[" + addr.to_string() + "]" : addr.to_string()) + p);
    I.hosts.push_back(I.o.bind + p);
  }
  for (const std::string& name : I.o.allowed_hosts) I.hosts.push_back(host_with_port(name, I.port));
  for (auto& h : I.hosts) h = Impl::lower(h);
}

ViewHttpServer::~ViewHttpServer() = default;
int ViewHttpServer::port() const { return impl_->port; }
void ViewHttpServer::stop() { impl_->ioc.stop(); }

void ViewHttpServer::run() {
  Impl& I = *impl_;
  I.signals.async_wait([&I](beast::error_code ec, int) {
    if (!ec) I.ioc.stop();
  });
  I.accept();
  I.ioc.run();
}

}  // namespace fwvr::cli
