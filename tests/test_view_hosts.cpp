// fwvr view's Host and Origin checks hold whatever the bind address: a wildcard bind
// (0.0.0.0) serves the loopback names and the --allow-host names only, so a DNS-rebinding
// name ("evil.example") gets neither the page nor the WebSocket (with its hello message).
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "test_server_process.hpp"

namespace {

// One HTTP exchange on a fresh connection to 127.0.0.1:port: what the server sent within
// a few seconds (at least its status line and headers), "" if nothing came.
std::string http_exchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(std::uint16_t(port));
  REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  REQUIRE(::send(fd, request.data(), request.size(), MSG_NOSIGNAL) == ssize_t(request.size()));
  std::string got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  char buf[4096];
  // Until the headers are complete and, after a 101, the first WebSocket frame (the hello).
  while (std::chrono::steady_clock::now() < deadline) {
    const auto head_end = got.find("\r\n\r\n");
    if (head_end != std::string::npos && (got.rfind("HTTP/1.1 101", 0) != 0 || got.size() > head_end + 8)) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    got.append(buf, std::size_t(n));
  }
  ::close(fd);
  return got;
}

std::string page_request(const std::string& host) {
  return "GET / HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n";
}

std::string upgrade_request(const std::string& host, const std::string& origin) {
  return "GET /ws HTTP/1.1\r\nHost: " + host + "\r\nOrigin: " + origin +
         "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
         "Sec-WebSocket-Version: 13\r\n\r\n";
}

std::string status_of(const std::string& response) { return response.substr(0, response.find("\r\n")); }

}  // namespace

TEST_CASE("view: Host and Origin are checked against the configured names on a wildcard bind", "[view][net][cli]") {
  iotest::TempDir dir;
  servertest::ServerProcess view({"view", "phantom:gaussians:16", "--no-stack", "--levels", "1", "--bind", "0.0.0.0",
                                  "--port", "0", "--allow-host", "viewer.test", "--allow-host", "other.test:81"},
                                 dir, "view");
  // A wildcard bind prints a loopback URL: that is a name the server answers.
  const int port = view.port("open http://127\\.0\\.0\\.1:([0-9]+)/");
  INFO("view stdout:\n" << view.out() << "\nstderr:\n" << view.err());
  REQUIRE(port > 0);
  const std::string p = ":" + std::to_string(port);

  SECTION("a foreign Host gets neither the page nor the WebSocket, whatever its Origin") {
    CHECK(status_of(http_exchange(port, page_request("evil.example" + p))) == "HTTP/1.1 421 Misdirected Request");
    const std::string ws = http_exchange(port, upgrade_request("evil.example" + p, "http://evil.example" + p));
    CHECK(status_of(ws) == "HTTP/1.1 403 Forbidden");
    CHECK(ws.find("hello") == std::string::npos);
    CHECK(ws.find("phantom") == std::string::npos);  // the hello names the volume
    // The wildcard address itself is no name either, nor an allowed name on another port.
    CHECK(status_of(http_exchange(port, page_request("0.0.0.0" + p))) == "HTTP/1.1 421 Misdirected Request");
    CHECK(status_of(http_exchange(port, page_request("viewer.test:1"))) == "HTTP/1.1 421 Misdirected Request");
    CHECK(status_of(http_exchange(port, page_request("other.test" + p))) == "HTTP/1.1 421 Misdirected Request");
  }
  SECTION("loopback names and --allow-host names are served; Origin must still be the page's own") {
    for (const std::string& host : {"127.0.0.1" + p, "localhost" + p, "[::1]" + p, "viewer.test" + p, "VIEWER.test" + p,
                                    std::string("other.test:81")}) {
      INFO("Host " << host);
      CHECK(status_of(http_exchange(port, page_request(host))) == "HTTP/1.1 200 OK");
    }
    const std::string ws = http_exchange(port, upgrade_request("viewer.test" + p, "http://viewer.test" + p));
    CHECK(status_of(ws) == "HTTP/1.1 101 Switching Protocols");
    CHECK(ws.find("hello") != std::string::npos);
    CHECK(status_of(http_exchange(port, upgrade_request("viewer.test" + p, "http://evil.example" + p))) ==
          "HTTP/1.1 403 Forbidden");
  }
  view.signal(SIGTERM);
  CHECK(view.wait(30) == 0);
  CHECK(view.out().find("WebSocket refused") != std::string::npos);
}

TEST_CASE("view: a malformed --allow-host is bad usage before anything is loaded", "[view][cli]") {
  iotest::TempDir dir;
  for (const std::string& name : {"evil.example/x", "a b", "", "host:", "host:8x", "[::1"}) {
    servertest::ServerProcess view({"view", "phantom:gaussians:16", "--port", "0", "--allow-host", name}, dir, "bad");
    INFO("--allow-host '" << name << "': " << view.err());
    CHECK(view.wait(30) == 2);
    const std::string err = view.err();
    CHECK(std::count(err.begin(), err.end(), '\n') == 1);
    CHECK(err.find("--allow-host") != std::string::npos);
  }
}
