// The stream over loopback TCP: StreamServer in a thread, StreamClient and raw frame
// clients as peers. References are computed with the same renderer before the server
// thread starts (the renderer is not shared across threads).
#include <catch2/catch.hpp>

#include <atomic>
#include <cstring>
#include <mutex>
#include <regex>
#include <thread>
#include <tuple>

#include "fwvr/error.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/stream.hpp"
#include "net/client.hpp"
#include "net/frame.hpp"
#include "net/server.hpp"
#include "test_stream_support.hpp"

using namespace fwvr;
using namespace fwvr::stream;
using streamtest::fixture;

namespace {

// Level images M..0 of a view, from the local renderer.
std::vector<Image> reference(streamtest::Fixture& f, const View& view) {
  f.renderer.start(view, f.geometry);
  std::vector<Image> out;
  for (int level = f.renderer.levels(); level >= 0; --level) out.push_back(f.renderer.image(level));
  return out;
}

// A StreamServer on an ephemeral loopback port, run on its own thread, its log kept.
class ServerThread {
 public:
  ServerThread(FwvrRenderer& renderer, StreamServerOptions options) {
    options.log = [this](const std::string& line) {
      std::lock_guard lock(mutex_);
      lines_.push_back(line);
    };
    server_ = std::make_unique<StreamServer>(renderer, nullptr, options);
    thread_ = std::thread([this] { server_->run(); });
  }
  ~ServerThread() {
    server_->stop();
    thread_.join();
  }
  int port() const { return server_->port(); }
  std::string log() {
    std::lock_guard lock(mutex_);
    std::string all;
    for (auto& l : lines_) all += l + "\n";
    return all;
  }
  // Waits until the log holds `text`; gives up after 30 s (hang detection, not a deadline).
  bool wait_for_log(const std::string& text) {
    for (int i = 0; i < 3000; ++i) {
      if (log().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

 private:
  std::unique_ptr<StreamServer> server_;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

std::uint32_t id_of(const Bytes& m) {  // every message carries its request id at offset 6
  std::uint32_t id = 0;
  if (m.size() >= 10) std::memcpy(&id, m.data() + 6, 4);
  return id;
}

}  // namespace

TEST_CASE("stream: two clients over loopback get their own views, level by level", "[stream]") {
  auto& f = fixture();
  const View a = View::degrees(25, 310), b = View::degrees(140, 35);
  auto ref_a = reference(f, a), ref_b = reference(f, b);
  StreamServerOptions o;
  o.low_watermark_bytes = 1;  // one chunk queued at a time: the rest come from the idle callback
  ServerThread server(f.renderer, o);
  // Two clients on their own threads, both streams in flight at once; each reconstructs on
  // the shared client device (its own kernels and FFT plans; the queue is thread-safe).
  struct Result {
    std::vector<StreamLevel> levels;
    StreamHeader header;
    std::string error;
  };
  Result ra, rb;
  auto client = [&](const View& view, Result& out) {
    try {
      StreamClient c("127.0.0.1", server.port());
      out.header = c.fetch({1, view, Mode::at_rest, Element::float32}, streamtest::client_device(),
                           [&](const StreamLevel& l) { out.levels.push_back(l); });
    } catch (const std::exception& e) {
      out.error = e.what();
    }
  };
  std::thread ta(client, a, std::ref(ra)), tb(client, b, std::ref(rb));
  ta.join();
  tb.join();
  for (auto [r, ref, other] : {std::tuple{&ra, &ref_a, &ref_b}, {&rb, &ref_b, &ref_a}}) {
    INFO(r->error);
    REQUIRE(r->error.empty());
    REQUIRE(r->levels.size() == ref->size());
    std::size_t last_bytes = 0;
    for (std::size_t i = 0; i < r->levels.size(); ++i) {
      const auto& l = r->levels[i];
      CHECK(l.level == r->header.levels - int(i));
      INFO("level " << l.level << " rel L2 " << rel_l2(l.image, (*ref)[i]));
      CHECK(rel_l2(l.image, (*ref)[i]) <= 1e-5);  // float32: as the recorded stream
      CHECK(l.bytes_so_far > last_bytes);
      last_bytes = l.bytes_so_far;
    }
    // The other view is far off: the results are not crossed.
    CHECK(rel_l2(r->levels.back().image, other->back()) > 0.05);
  }
  CHECK(server.log().find("request 1") != std::string::npos);
}

TEST_CASE("stream: a new request cancels what is still queued for the old view", "[stream]") {
  auto& f = fixture();
  const View a = View::degrees(60, 20), b = View::degrees(100, 200);
  auto ref_b = reference(f, b);
  StreamServerOptions o;
  // ≈ 14 kB of coefficients take ≈ 1.1 s: the old stream is still queued when request 2 follows
  // its header, unless this thread stalls for a second (at 1 Mbit/s, 0.1 s decided it).
  o.bandwidth_mbit = 0.1;
  o.low_watermark_bytes = 1;  // and mostly not even encoded yet: the cancel saves that work
  ServerThread server(f.renderer, o);
  net::FrameClient raw("127.0.0.1", server.port());
  raw.send(encode(Request{1, a, Mode::at_rest, Element::float32}));
  Bytes m;
  REQUIRE(raw.receive(m, 30));
  REQUIRE(message_type(m) == MessageType::header);
  const int chunks_a = decode_header(m).chunk_count;
  raw.send(encode(Request{2, b, Mode::at_rest, Element::float32}));
  std::vector<Bytes> answer_b;
  int old_chunks = 0;
  for (;;) {
    REQUIRE(raw.receive(m, 30));
    if (id_of(m) == 1) {
      old_chunks += message_type(m) == MessageType::chunk;
      CHECK(message_type(m) != MessageType::end);  // the old stream never completes
      continue;
    }
    answer_b.push_back(m);
    if (message_type(m) == MessageType::end) break;
  }
  INFO("chunks of the cancelled view received: " << old_chunks << " of " << chunks_a);
  CHECK(old_chunks < chunks_a);
  // The server logged the cancel with how much of the old stream it had produced.
  REQUIRE(server.wait_for_log("request 1 cancelled by request 2"));
  std::smatch produced;
  const std::string log = server.log();
  REQUIRE(std::regex_search(log, produced, std::regex("cancelled by request 2 after ([0-9]+) of ([0-9]+) chunks")));
  CHECK(std::stoi(produced[1]) < std::stoi(produced[2]));
  // The stream that did arrive is the second view's, complete and exact.
  StreamHeader h = decode_header(answer_b.front());
  CHECK(h.id == 2);
  StreamReconstructor rec(streamtest::client_device(), h);
  for (std::size_t i = 1; i + 1 < answer_b.size(); ++i) rec.add(decode_chunk(answer_b[i], h));
  REQUIRE(rec.complete());
  CHECK(rel_l2(rec.image(), ref_b.back()) <= 1e-5);
}

TEST_CASE("stream: bad peers lose their connection with a logged reason, good clients are still served", "[stream]") {
  auto& f = fixture();
  const View v = View::degrees(45, 45);
  auto ref = reference(f, v);
  ServerThread server(f.renderer, {});
  StreamClient good("127.0.0.1", server.port());
  auto fetch_ok = [&] {
    Image last;
    good.fetch({1, v, Mode::at_rest, Element::int16}, streamtest::client_device(),
               [&](const StreamLevel& l) { last = l.image; });
    CHECK(rel_l2(last, ref.back()) <= 1e-3);  // int16 (bound tested in test_stream.cpp)
  };
  fetch_ok();
  auto closed_by_server = [&](const Bytes& message, const std::string& reason) {
    net::FrameClient bad("127.0.0.1", server.port());
    bad.send(message);
    Bytes m;
    try {
      while (bad.receive(m, 30)) {}
      FAIL("the server kept the connection open");
    } catch (const Error& e) {
      CHECK(std::string(e.what()).find("closed") != std::string::npos);
    }
    CHECK(server.wait_for_log(reason));
  };
  closed_by_server(Bytes{'H', 'E', 'L', 'L', 'O'}, "bad request: stream request: field 'magic'");
  Bytes wrong_version = encode(Request{5, v});
  wrong_version[4] = 9;
  closed_by_server(wrong_version, "field 'version' = 9");
  Bytes truncated = encode(Request{5, v});
  truncated.resize(20);
  closed_by_server(truncated, "field 'phi' truncated");
  fetch_ok();  // the good client, connected all along, is still served
  // A request the volume cannot answer is refused with an Error message, not a crash.
  CHECK_THROWS_WITH(good.fetch({9, View{3.5, 0}, Mode::at_rest, Element::float32}, streamtest::client_device(), {}),
                    Catch::Contains("refused request 9"));
  fetch_ok();
}

TEST_CASE("stream: the client refuses a corrupted, truncated or foreign stream with Error(Data)", "[stream]") {
  auto& f = fixture();
  StreamSource source(f.renderer);
  const auto good = source.answer({1, View::degrees(70, 120), Mode::at_rest, Element::float32});
  std::vector<Bytes> answer;
  std::mutex mutex;
  // A fake server answering every request (the client asks for id 1) with a doctored recording.
  net::FrameServer fake(
      "127.0.0.1", 0, {}, {},
      [&](net::Connection& c, std::vector<std::uint8_t>&&) {
        std::lock_guard lock(mutex);
        for (const Bytes& b : answer) c.send(b);
      },
      {}, [](const std::string&) {});
  std::thread t([&] { fake.run(); });
  auto refused = [&](std::vector<Bytes> doctored, const std::string& needle) {
    {
      std::lock_guard lock(mutex);
      answer = std::move(doctored);
    }
    StreamClient client("127.0.0.1", fake.port());
    try {
      client.fetch({1, View::degrees(70, 120), Mode::at_rest, Element::float32}, streamtest::client_device(), {}, 5);
      return std::string("accepted");
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::Data) return std::string("not Error(Data): ") + e.what();
      return std::string(e.what()).find(needle) != std::string::npos ? std::string()
                                                                     : std::string("no '") + needle + "': " + e.what();
    }
  };
  auto with = [&](std::size_t index, const std::function<void(Bytes&)>& change) {
    auto copy = good;
    change(copy[index]);
    return copy;
  };
  CHECK(refused(with(1, [](Bytes& b) { b[0] = 'X'; }), "unknown magic") == "");
  CHECK(refused(with(1, [](Bytes& b) { b[4] = 3; }), "version") == "");
  CHECK(refused(with(2, [](Bytes& b) { b.resize(b.size() - 9); }), "crc32") == "");
  CHECK(refused(with(2, [](Bytes& b) { b[b.size() / 2] ^= 1; }), "crc32") == "");
  CHECK(refused(with(0, [](Bytes& b) { b[12] ^= 1; }), "crc32") == "");
  auto reordered = good;
  std::swap(reordered[2], reordered[3]);
  CHECK(refused(reordered, "out of order") == "");
  auto missing = good;
  missing.erase(missing.begin() + 2);
  CHECK(refused(missing, "out of order") == "");
  fake.stop();
  t.join();
}

TEST_CASE("stream: a client that stops reading and a connection flood cannot hurt the others", "[stream]") {
  auto& f = fixture();
  const View v = View::degrees(45, 300);
  auto ref = reference(f, v);
  StreamServerOptions o;
  o.max_clients = 3;
  o.max_queued_bytes = 2u << 20;  // bytes queued per connection, at most
  // The queue bound, not the stall timeout, must close the peer that never reads: a stall
  // timeout short enough to race it would make the verdict depend on how fast levels render.
  o.stall_timeout_s = 120;
  ServerThread server(f.renderer, o);
  StreamClient good("127.0.0.1", server.port());
  auto fetch_ok = [&] {
    Image last;
    good.fetch({1, v, Mode::at_rest, Element::float32}, streamtest::client_device(),
               [&](const StreamLevel& l) { last = l.image; });
    CHECK(rel_l2(last, ref.back()) <= 1e-5);
  };
  // A peer asks for a 1200² image (≈ 4 MB of level-1 details, beyond the queue bound and
  // the socket buffers) and never reads: its connection is closed, the server's queue for it
  // never exceeded the bound (send() beyond it closes instead of queueing).
  net::FrameClient lazy("127.0.0.1", server.port());
  lazy.send(encode(Request{1, v, Mode::at_rest, Element::float32, 1200, 1200, 0}));
  CHECK(server.wait_for_log("send queue full"));
  fetch_ok();
  // An image beyond the server's size limit is refused by an Error message.
  CHECK_THROWS_WITH(good.fetch({2, v, Mode::at_rest, Element::float32, 5000, 5000, 0}, streamtest::client_device(), {}),
                    Catch::Contains("limit of 2048"));
  // A flood: connections beyond max_clients are closed at once, the good client keeps going.
  std::vector<std::unique_ptr<net::FrameClient>> flood;
  for (int i = 0; i < 6; ++i) flood.push_back(std::make_unique<net::FrameClient>("127.0.0.1", server.port()));
  CHECK(server.wait_for_log("too many clients"));
  fetch_ok();
  flood.clear();
  fetch_ok();
}
