// FrameServer + FrameClient over loopback: echo integrity, concurrency, bad peers,
// slow readers, floods, the link model's timing, clear_queue, and shutdown.
//
// No wall clock decides a result: a timing check is a lower bound that follows from the
// mechanism (the link model holds bytes back; a timeout cannot fire early), and every wait
// is a generous hang detector (≥ 5 s) that a loaded 2-core machine or ASan cannot reach.
// Timeouts under test are long against the test's own cadence (an idle timeout of 2 s
// against requests 10 ms apart), so a stalled scheduler cannot fake a verdict. How fast the
// link model tracks its rate is measured by bench, not asserted here. Ports: always 0.
#include <catch2/catch.hpp>

#include <atomic>
#include <csignal>
#include <set>

#include "fwvr/error.hpp"
#include "net/client.hpp"
#include "net/server.hpp"
#include "test_net_support.hpp"

using namespace fwvr;
using fwvr::test::Bytes;
using fwvr::test::RawPeer;
using fwvr::test::RunningServer;

namespace {

// Echoes each message reversed, so a reply proves the server parsed and handled it
// (a byte-for-byte mirror could also come from a broken loop that copies sockets).
void reverse_echo(net::Connection& c, Bytes&& m) {
  std::reverse(m.begin(), m.end());
  c.send(std::move(m));
}

Bytes reversed(Bytes b) {
  std::reverse(b.begin(), b.end());
  return b;
}

// One round trip through a reverse-echo server; false on timeout or a wrong reply.
bool round_trip(net::FrameClient& client, const Bytes& msg, double timeout_s = test::kHangTimeout_s) {
  client.send(msg);
  Bytes got;
  return client.receive(got, timeout_s) && got == reversed(msg);
}

net::ServerLimits small_limits() {
  net::ServerLimits l;
  l.max_frame_bytes = 64u << 10;
  return l;
}

}  // namespace

TEST_CASE("frames of 1 B to 4 MiB come back intact", "[net]") {
  net::ServerLimits limits;
  limits.max_frame_bytes = 4u << 20;
  RunningServer rs(limits, {}, reverse_echo);
  net::FrameClient client("127.0.0.1", rs.port());
  std::size_t expected_bytes = 0;
  std::uint32_t seed = 10;
  for (std::size_t size :
       {std::size_t(1), std::size_t(2), std::size_t(3), std::size_t(4), std::size_t(255), std::size_t(65535),
        std::size_t(65536), std::size_t(65537), std::size_t(1) << 20, std::size_t(4) << 20}) {
    INFO("size " << size);
    const Bytes msg = test::random_bytes(size, seed++);
    CHECK(round_trip(client, msg));
    expected_bytes += 4 + size;
  }
  CHECK(client.bytes_received() == expected_bytes);  // prefixes included, nothing extra
}

TEST_CASE("several concurrent clients each get their own replies", "[net]") {
  RunningServer rs(small_limits(), {}, reverse_echo);
  constexpr int kClients = 4, kRounds = 25;
  std::atomic<int> good{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      net::FrameClient client("127.0.0.1", rs.port());
      for (int r = 0; r < kRounds; ++r) {
        // Sizes and contents differ per client and round, so a reply routed to the wrong client fails.
        const Bytes msg = test::random_bytes(1 + std::size_t(c * 997 + r * 131) % 20000, std::uint32_t(c * 1000 + r));
        if (round_trip(client, msg)) ++good;
      }
    });
  }
  for (auto& t : threads) t.join();
  CHECK(good == kClients * kRounds);
}

TEST_CASE("bad frames close only the offending connection, with the reason logged", "[net]") {
  RunningServer rs(small_limits(), {}, reverse_echo);
  net::FrameClient good("127.0.0.1", rs.port());
  REQUIRE(round_trip(good, test::text_bytes("before")));

  SECTION("truncated frame, then close") {
    {
      RawPeer bad(rs.port());
      Bytes partial = test::le32(100);
      partial.resize(4 + 40, 7);  // 40 of the promised 100 bytes
      REQUIRE(bad.write(partial));
    }  // closed here
    CHECK(rs.wait_log("truncated frame: 44 bytes"));
  }
  SECTION("length 0") {
    RawPeer bad(rs.port());
    REQUIRE(bad.write(test::le32(0)));
    CHECK(bad.wait_closed());
    CHECK(rs.wait_log("bad frame: frame: invalid frame length 0"));
  }
  SECTION("absurd length 0xFFFFFFFF") {
    RawPeer bad(rs.port());
    REQUIRE(bad.write(test::le32(0xFFFFFFFFu)));
    CHECK(bad.wait_closed());
    CHECK(rs.wait_log("frame length 4294967295 exceeds the limit of 65536"));
  }
  SECTION("a frame just over max_frame_bytes") {
    RawPeer bad(rs.port());
    REQUIRE(bad.write(test::le32(65537)));
    CHECK(bad.wait_closed());
    CHECK(rs.wait_log("frame length 65537 exceeds"));
  }
  SECTION("asks for a reply and resets before reading it (EPIPE must not raise SIGPIPE)") {
    {
      RawPeer bad(rs.port());
      Bytes big = test::le32(60000);
      big.resize(4 + 60000, 1);
      for (int i = 0; i < 8; ++i) REQUIRE(bad.write(big));
    }
    // Either the send fails (EPIPE/ECONNRESET) or the server sees the close first; both are a
    // logged close, and the test process surviving shows SIGPIPE was not raised.
    CHECK(rs.wait_log(") closed: ", 1));
  }
  INFO(rs.log_text());
  CHECK(round_trip(good, test::text_bytes("after")));
  CHECK(test::eventually([&] { return rs.server().connections() == 1; }));
}

namespace {

// A server whose idle callback streams 256 KiB frames to every connection that sent
// "flood"; `respect_backpressure` makes it wait while more than half the bound is queued.
struct FloodingServer {
  std::set<std::uint64_t> streaming;  // touched on the server thread only
  std::atomic<std::size_t> max_queued_seen{0};
  std::unique_ptr<RunningServer> rs;

  FloodingServer(net::ServerLimits limits, bool respect_backpressure) {
    auto on_frame = [this](net::Connection& c, Bytes&& m) {
      if (m == test::text_bytes("flood")) {
        streaming.insert(c.id());
      } else {
        reverse_echo(c, std::move(m));
      }
    };
    const std::size_t bound = limits.max_queued_bytes;
    rs = std::make_unique<RunningServer>(
        limits, net::LinkModel{}, on_frame, [this, bound, respect_backpressure](net::FrameServer& server) {
          server.set_idle_callback(
              [this, &server, bound, respect_backpressure] {
                for (auto it = streaming.begin(); it != streaming.end();) {
                  net::Connection* c = server.find(*it);
                  if (!c) {
                    it = streaming.erase(it);
                    continue;
                  }
                  if (!respect_backpressure || c->queued_bytes() < bound / 2) c->send(Bytes(256u << 10, 0x5A));
                  max_queued_seen = std::max(max_queued_seen.load(), c->queued_bytes());
                  ++it;
                }
              },
              1);
        });
  }
};

}  // namespace

TEST_CASE("a client that stops reading is closed by the queue bound, memory stays bounded", "[net]") {
  net::ServerLimits limits = small_limits();
  limits.max_queued_bytes = 1u << 20;
  limits.stall_timeout_s = 30;  // out of the way: this case is about the bound
  FloodingServer fs(limits, /*respect_backpressure=*/false);
  RunningServer& rs = *fs.rs;
  net::FrameClient good("127.0.0.1", rs.port());
  RawPeer sink(rs.port(), /*rcvbuf=*/4096);
  Bytes request = test::le32(5);
  for (char ch : std::string("flood")) request.push_back(std::uint8_t(ch));
  REQUIRE(sink.write(request));
  INFO(rs.log_text());
  CHECK(rs.wait_log("send queue full"));
  CHECK(fs.max_queued_seen.load() <= limits.max_queued_bytes);
  CHECK(fs.max_queued_seen.load() > 0);
  CHECK(round_trip(good, test::text_bytes("still served")));
}

TEST_CASE("a client that stops reading is closed by the stall timeout", "[net]") {
  net::ServerLimits limits = small_limits();
  limits.max_queued_bytes = 1u << 20;
  limits.stall_timeout_s = 0.3;
  FloodingServer fs(limits, /*respect_backpressure=*/true);
  RunningServer& rs = *fs.rs;
  net::FrameClient good("127.0.0.1", rs.port());
  RawPeer sink(rs.port(), /*rcvbuf=*/4096);
  Bytes request = test::le32(5);
  for (char ch : std::string("flood")) request.push_back(std::uint8_t(ch));
  REQUIRE(sink.write(request));
  // Meanwhile the good client is served without interruption.
  for (int i = 0; i < 10; ++i) CHECK(round_trip(good, test::random_bytes(100, std::uint32_t(i))));
  INFO(rs.log_text());
  CHECK(rs.wait_log("stalled: the peer accepted no bytes"));
  CHECK(rs.count_log("send queue full") == 0);  // the producer respected the bound
  CHECK(fs.max_queued_seen.load() <= limits.max_queued_bytes);
  CHECK(round_trip(good, test::text_bytes("still served")));
}

TEST_CASE("an idle connection is closed by the idle timeout, an active one is not", "[net]") {
  // The active client sends a request every ~10 ms until the silent one has been closed,
  // which takes at least the 2 s timeout: it could be closed itself only by a gap of 2 s
  // between its requests, i.e. a stall of the whole test process that long.
  net::ServerLimits limits = small_limits();
  limits.idle_timeout_s = 2;
  RunningServer rs(limits, {}, reverse_echo);
  net::FrameClient active("127.0.0.1", rs.port());
  RawPeer silent(rs.port());
  const auto t0 = std::chrono::steady_clock::now();
  bool closed = false;
  int pings = 0;
  while (!closed && test::seconds_since(t0) < 60) {  // hang detection only
    REQUIRE(round_trip(active, test::text_bytes("ping")));
    ++pings;
    closed = rs.count_log("idle: no complete request") > 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  INFO(rs.log_text());
  REQUIRE(closed);
  CHECK(test::seconds_since(t0) >= limits.idle_timeout_s);  // a timeout cannot fire early
  CHECK(silent.wait_closed(30));
  CHECK(round_trip(active, test::text_bytes("still here")));
  CHECK(rs.count_log("idle: no complete request") == 1);
  CHECK(pings > 1);
}

TEST_CASE("a connection flood beyond max_clients closes the extras, existing clients are fine", "[net]") {
  net::ServerLimits limits = small_limits();
  limits.max_clients = 3;
  RunningServer rs(limits, {}, reverse_echo);
  std::vector<std::unique_ptr<net::FrameClient>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<net::FrameClient>("127.0.0.1", rs.port()));
    REQUIRE(round_trip(*clients.back(), test::text_bytes("hello")));  // accepted and served
  }
  std::vector<std::unique_ptr<RawPeer>> extras;
  for (int i = 0; i < 20; ++i) extras.push_back(std::make_unique<RawPeer>(rs.port()));
  for (auto& e : extras) CHECK(e->wait_closed());
  INFO(rs.log_text());
  CHECK(rs.wait_log("too many clients", 20));
  for (auto& c : clients) CHECK(round_trip(*c, test::random_bytes(3000, 5)));
  CHECK(rs.server().connections() == 3);
}

TEST_CASE("the link model delays by the latency and throttles to the bandwidth", "[net]") {
  // Lower bounds only: they follow from the mechanism (no byte leaves before the latency,
  // and the bucket lets at most its burst run ahead of the rate), so load cannot break
  // them. How closely the link tracks the rate from above is a benchmark's question; here
  // an upper bound would measure the machine. The elapsed time is reported.
  SECTION("1 MB at 10 Mbit/s with 20 ms latency") {
    const net::LinkModel link{10e6, 20};
    constexpr std::size_t kFrames = 4, kFrameBytes = 250000;
    RunningServer rs(small_limits(), link, [](net::Connection& c, Bytes&&) {
      for (std::size_t i = 0; i < kFrames; ++i) c.send(test::random_bytes(kFrameBytes, std::uint32_t(i)));
    });
    net::FrameClient client("127.0.0.1", rs.port());
    const auto t0 = std::chrono::steady_clock::now();
    client.send(test::text_bytes("get"));
    for (std::size_t i = 0; i < kFrames; ++i) {
      Bytes got;
      REQUIRE(client.receive(got, 30));
      CHECK((got == test::random_bytes(kFrameBytes, std::uint32_t(i))));  // parenthesised: no 250 kB expansion
    }
    const double elapsed = test::seconds_since(t0);
    const double bytes = double(kFrames * (kFrameBytes + 4));
    const double rate = link.bandwidth_bits_per_s / 8;
    const double burst = 1500 + rate * 1e-3;  // the bucket: 1500 B + 1 ms of traffic
    const double lower = link.latency_ms * 1e-3 + (bytes - burst) / rate;
    WARN("1 MB at 10 Mbit/s + 20 ms: " << elapsed << " s (model " << link.latency_ms * 1e-3 + bytes / rate
                                       << " s, lower bound " << lower << " s)");
    CHECK(elapsed >= lower - 1e-3);
  }
  SECTION("latency alone delays a small reply by at least the latency") {
    RunningServer rs(small_limits(), net::LinkModel{0, 150}, reverse_echo);
    net::FrameClient client("127.0.0.1", rs.port());
    const auto t0 = std::chrono::steady_clock::now();
    CHECK(round_trip(client, test::text_bytes("x"), 30));
    const double elapsed = test::seconds_since(t0);
    INFO("elapsed " << elapsed);
    CHECK(elapsed >= 0.150);
  }
}

TEST_CASE("clear_queue drops frames not yet begun and finishes the one in flight", "[net]") {
  // 80 ms each at 1 Mbit/s: the burst takes 3.2 s, and the cancel follows frame 1's first
  // bytes, so it beats the burst's end unless the test process stalls for ~3 s.
  constexpr int kFrames = 40;
  constexpr std::size_t kFrameBytes = 10000;
  auto frame_of = [](int seq) {
    Bytes b = test::random_bytes(kFrameBytes, std::uint32_t(100 + seq));
    b[0] = std::uint8_t(seq);
    return b;
  };
  RunningServer rs(small_limits(), net::LinkModel{1e6, 0}, [&](net::Connection& c, Bytes&& m) {
    if (m == test::text_bytes("burst")) {
      for (int i = 0; i < kFrames; ++i) c.send(frame_of(i));
    } else {
      c.clear_queue();
      c.send(test::text_bytes("done"));
    }
  });
  net::FrameClient client("127.0.0.1", rs.port());
  client.send(test::text_bytes("burst"));
  Bytes got;
  REQUIRE(client.receive(got, 30));
  REQUIRE((got == frame_of(0)));
  // Wait until frame 1's first bytes have arrived (bytes_received() counts partial frames),
  // so it has certainly begun and must be finished; the 18 after it wait on the 10 Mbit/s link.
  const std::size_t frame0_bytes = client.bytes_received();
  int received = 1;
  while (client.bytes_received() == frame0_bytes) {
    if (client.receive(got, 0.001)) {  // frame 1 completed within one wait: count it
      REQUIRE((got == frame_of(received)));
      ++received;
    }
  }
  client.send(test::text_bytes("cancel"));
  for (;;) {
    REQUIRE(client.receive(got, 30));
    if (got == test::text_bytes("done")) break;
    CHECK((got == frame_of(received)));  // in order and intact: a begun frame was finished, not cut
    ++received;
  }
  INFO("data frames received: " << received);
  CHECK(received >= 2);
  CHECK(received < kFrames);
}

TEST_CASE("stop() from another thread returns run() with all connections closed", "[net]") {
  RunningServer rs(small_limits(), {}, reverse_echo);
  std::vector<std::unique_ptr<net::FrameClient>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<net::FrameClient>("127.0.0.1", rs.port()));
    REQUIRE(round_trip(*clients.back(), test::text_bytes("hi")));
  }
  REQUIRE(rs.stop_and_join(30));  // hang detection: stop() must end run(), however loaded the machine
  CHECK(rs.server().connections() == 0);
  CHECK(rs.count_log("closed: server stopping") == 3);
  for (auto& c : clients) {
    Bytes got;
    try {
      c->receive(got, 30);
      FAIL("no EOF after stop");
    } catch (const Error& e) {
      CHECK_THAT(e.what(), Catch::Contains("connection closed by peer"));
    }
  }
}

namespace {
std::atomic<net::FrameServer*> g_signal_target{nullptr};
extern "C" void stop_on_signal(int) {
  if (net::FrameServer* s = g_signal_target.load()) s->stop();
}
}  // namespace

TEST_CASE("a SIGTERM handler that calls stop() shuts the server down", "[net]") {
  RunningServer rs(small_limits(), {}, reverse_echo);
  net::FrameClient client("127.0.0.1", rs.port());
  REQUIRE(round_trip(client, test::text_bytes("hi")));
  struct sigaction action {
  }, previous{};
  action.sa_handler = stop_on_signal;
  sigemptyset(&action.sa_mask);
  REQUIRE(sigaction(SIGTERM, &action, &previous) == 0);
  g_signal_target = &rs.server();
  std::raise(SIGTERM);
  const bool returned = rs.wait_returned(30);  // hang detection
  g_signal_target = nullptr;
  sigaction(SIGTERM, &previous, nullptr);
  CHECK(returned);
  CHECK(rs.count_log("closed: server stopping") == 1);
}

TEST_CASE("handlers may close their connection, a throwing handler closes only its own", "[net]") {
  RunningServer rs(small_limits(), {}, [](net::Connection& c, Bytes&& m) {
    if (m == test::text_bytes("bye")) {
      c.send(test::text_bytes("farewell"));  // queued, then dropped with the connection
      c.close("client said bye");
      c.send(test::text_bytes("ignored"));  // after close(): ignored, not an error
    } else if (m == test::text_bytes("throw")) {
      throw Error(ErrorKind::Data, "handler refused the request");
    } else {
      reverse_echo(c, std::move(m));
    }
  });
  net::FrameClient good("127.0.0.1", rs.port());
  {
    net::FrameClient a("127.0.0.1", rs.port());
    a.send(test::text_bytes("bye"));
    net::FrameClient b("127.0.0.1", rs.port());
    b.send(test::text_bytes("throw"));
    CHECK(rs.wait_log("closed: client said bye"));
    CHECK(rs.wait_log("closed: request handler failed: handler refused the request"));
  }
  CHECK(round_trip(good, test::text_bytes("fine")));
}

TEST_CASE("construction errors name what is wrong", "[net]") {
  auto handler = [](net::Connection&, Bytes&&) {};
  auto kind_and_message = [](auto&& make) -> std::pair<ErrorKind, std::string> {
    try {
      make();
    } catch (const Error& e) {
      return {e.kind(), e.what()};
    }
    return {ErrorKind::Other, "no error"};
  };
  auto [k1, m1] = kind_and_message([&] { net::FrameServer s("not an address!", 0, {}, {}, handler); });
  CHECK(k1 == ErrorKind::Usage);
  CHECK_THAT(m1, Catch::Contains("not an address!"));

  auto [k2, m2] = kind_and_message([&] { net::FrameServer s("127.0.0.1", 70000, {}, {}, handler); });
  CHECK(k2 == ErrorKind::Usage);
  CHECK_THAT(m2, Catch::Contains("70000"));

  net::FrameServer taken("127.0.0.1", 0, {}, {}, handler);
  auto [k3, m3] = kind_and_message([&] { net::FrameServer s("127.0.0.1", taken.port(), {}, {}, handler); });
  CHECK(k3 == ErrorKind::Other);
  CHECK_THAT(m3, Catch::Contains("127.0.0.1:" + std::to_string(taken.port())) && Catch::Contains("errno"));

  // A port held bound but not listening: connect is refused, and no other process can take
  // the port meanwhile (a port bound and released could be reused by anyone before connect).
  test::BoundPort held;
  REQUIRE(held.port() > 0);
  const int free_port = held.port();
  auto [k4, m4] = kind_and_message([&] { net::FrameClient c("127.0.0.1", free_port, 30); });
  CHECK(k4 == ErrorKind::Other);
  CHECK_THAT(m4, Catch::Contains("127.0.0.1:" + std::to_string(free_port)) && Catch::Contains("errno"));
}
