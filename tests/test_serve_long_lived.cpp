// fwvr serve as a long-lived process under hostile request patterns: a soak through 200
// distinct pixel sizes keeps its resident size within 300 MB of where it started (the
// per-slice-grid plans are an LRU cache with a byte budget), a pixel size the host cannot
// allocate for is refused by the memory plan, and a burst of 5000 requests in one write is
// merged (latest wins) instead of rendered one by one while another client waits.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "fwvr/stream.hpp"
#include "net/client.hpp"
#include "test_server_process.hpp"

using namespace fwvr;
using namespace fwvr::stream;

namespace {

constexpr double kMiB = 1024.0 * 1024.0;

// The answer to one request: the header's slice size (0 for a refusal) and its error text.
struct Answer {
  int slice_size = 0;
  std::string error;
};

Answer fetch(net::FrameClient& client, const Request& q, double timeout_s = 120) {
  client.send(encode(q));
  Answer a;
  Bytes m;
  for (;;) {
    REQUIRE(client.receive(m, timeout_s));
    switch (message_type(m)) {
      case MessageType::header:
        if (decode_header(m).id == q.id) a.slice_size = decode_header(m).slice_size;
        break;
      case MessageType::end:
        if (decode_end(m).id == q.id) return a;
        break;
      case MessageType::error:
        if (decode_error(m).id == q.id) {
          a.error = decode_error(m).text;
          return a;
        }
        break;
      default:
        break;
    }
  }
}

// A peer that writes bytes as given (a burst of frames in one send) and reads frames back.
class RawPeer {
 public:
  explicit RawPeer(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    REQUIRE(fd_ >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(std::uint16_t(port));
    REQUIRE(::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  }
  ~RawPeer() { ::close(fd_); }
  void send_unframed(const std::vector<std::uint8_t>& bytes) {
    REQUIRE(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == ssize_t(bytes.size()));
  }
  bool receive(Bytes& m, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::uint8_t buf[1 << 16];
    while (!reader_.next(m)) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return false;
      reader_.feed(buf, std::size_t(n));
    }
    return true;
  }

 private:
  int fd_;
  net::FrameReader reader_;
};

int serve_port(servertest::ServerProcess& server) { return server.port("listening on 127\\.0\\.0\\.1:([0-9]+)"); }

}  // namespace

TEST_CASE("serve soak: 200 distinct pixel sizes keep the resident size within 300 MB of its start",
          "[stream][cli][soak]") {
  iotest::TempDir dir;
  // 32³: the diagonal is 55 voxels, so pixel 55/N asks for an N-bin slice grid.
  servertest::ServerProcess server(
      {"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--kernel", "es4", "--plan-cache", "48"}, dir,
      "serve");
  const int port = serve_port(server);
  INFO("server stdout:\n" << server.out() << "\nstderr:\n" << server.err());
  REQUIRE(port > 0);
  net::FrameClient client("127.0.0.1", port);
  const double diagonal = 32 * std::sqrt(3.0);
  // Interactive requests (C^M only, 48 x 48 pixels): the server still builds the whole
  // plan of each grid, which is what grew without bound; the answer stays small.
  auto request = [&](std::uint32_t id, int grid) {
    return Request{id, View::degrees(60, 10.0 + id), Mode::interactive, Element::float32, 48, 48, diagonal / grid};
  };
  REQUIRE(fetch(client, request(1, 256)).error.empty());
  const std::size_t start = server.rss();
  REQUIRE(start > 0);
  std::size_t peak = start;
  std::vector<int> grids;
  for (std::uint32_t i = 0; i < 200; ++i) {
    // Grids from 96 to 1600 bins: 200 distinct pixel sizes, ~50 distinct plans (fast FFT
    // sizes) of up to 110 MB each; kept for good, they took this server past 900 MB.
    const Answer a = fetch(client, request(i + 2, 96 + int(i) * 1504 / 199));
    INFO("request " << i + 2 << ": " << a.error);
    REQUIRE(a.error.empty());
    grids.push_back(a.slice_size);
    peak = std::max(peak, server.rss());
  }
  std::sort(grids.begin(), grids.end());
  const auto distinct = std::unique(grids.begin(), grids.end()) - grids.begin();
  INFO("RSS start " << start / kMiB << " MiB, peak " << peak / kMiB << " MiB over " << distinct << " slice grids");
  CHECK(distinct >= 40);  // measured: 49
  CHECK(peak < start + std::size_t(300) * 1000 * 1000 + servertest::kSanitizerQuarantine);
  // The server is still serving.
  CHECK(fetch(client, request(500, 128)).error.empty());
  server.signal(SIGTERM);
  CHECK(server.wait(30) == 0);
}

TEST_CASE("serve: a request whose slice grid exceeds the memory plan is refused with a clear message",
          "[stream][cli]") {
  iotest::TempDir dir;
  // The cap applies to the memory plan of everything, the spectrum of a 32³ phantom included:
  // 200 MiB holds that, not a 16000-bin grid's planes (11 GiB).
  setenv("FWVR_MEMORY_LIMIT_MB", "200", 1);
  servertest::ServerProcess server({"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--kernel", "es4"},
                                   dir, "serve");
  unsetenv("FWVR_MEMORY_LIMIT_MB");
  const int port = serve_port(server);
  INFO("server stdout:\n" << server.out() << "\nstderr:\n" << server.err());
  REQUIRE(port > 0);
  net::FrameClient client("127.0.0.1", port);
  const double diagonal = 32 * std::sqrt(3.0);
  const Answer big =
      fetch(client, {1, View::degrees(60, 10), Mode::interactive, Element::float32, 64, 64, diagonal / 16000});
  INFO(big.error);
  CHECK(big.error.find("memory plan") != std::string::npos);
  CHECK(big.error.find("-bin slice grid's FWVR planes need") != std::string::npos);
  CHECK(big.error.find("FWVR_MEMORY_LIMIT_MB") != std::string::npos);
  CHECK(server.rss() < std::size_t(600) << 20);
  // The connection and the server go on.
  CHECK(fetch(client, {2, View::degrees(60, 10), Mode::interactive, Element::float32, 64, 64, 0}).error.empty());
}

TEST_CASE("serve: 5000 requests in one write are merged, and another client is served meanwhile", "[stream][cli]") {
  iotest::TempDir dir;
  servertest::ServerProcess server({"serve", "phantom:gaussians:32", "--port", "0", "--levels", "2", "--kernel", "es4"},
                                   dir, "serve");
  const int port = serve_port(server);
  INFO("server stdout:\n" << server.out() << "\nstderr:\n" << server.err());
  REQUIRE(port > 0);
  RawPeer flood(port);
  net::FrameClient other("127.0.0.1", port);
  // 5000 at-rest requests for distinct views, framed back to back and sent in one write.
  std::vector<std::uint8_t> burst;
  for (std::uint32_t i = 1; i <= 5000; ++i) {
    const Bytes m = encode(Request{i, View::degrees(30 + 0.01 * i, 0.02 * i), Mode::at_rest, Element::float32});
    net::append_frame(burst, m.data(), m.size());
  }
  // One send(2) of the whole burst (FrameClient frames one message per call).
  flood.send_unframed(burst);
  // The other client asks right after and gets its whole answer: with every request of the
  // burst rendered in turn it would wait minutes (38 s measured on a fast machine).
  const Answer served = fetch(other, {1, View::degrees(90, 0), Mode::at_rest, Element::float32}, 60);
  CHECK(served.error.empty());
  CHECK(served.slice_size > 0);
  // The flooding connection gets the latest view's stream, and far fewer than 5000 streams.
  int headers = 0;
  bool latest_done = false;
  Bytes m;
  while (!latest_done && flood.receive(m, 60)) {
    if (message_type(m) == MessageType::header) ++headers;
    if (message_type(m) == MessageType::end && decode_end(m).id == 5000) latest_done = true;
  }
  INFO(headers << " streams begun for 5000 requests");
  CHECK(latest_done);
  CHECK(headers >= 1);
  CHECK(headers < 100);
  // Work, not just bytes: the server began (rendered) only a few of the flood's requests.
  const std::string log = server.out();
  const std::regex begun("connection 1 \\([^)]*\\): request [0-9]+ at-rest");
  const auto renders = std::distance(std::sregex_iterator(log.begin(), log.end(), begun), std::sregex_iterator());
  INFO(renders << " of the 5000 requests rendered");
  CHECK(renders >= 1);
  CHECK(renders < 100);
  CHECK(log.find("earlier requests merged") != std::string::npos);
}
