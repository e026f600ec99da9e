// Framing: the byte layout, the incremental reader under every way of splitting the
// stream, its bounds, and its rejection of bad lengths; plus host:port parsing.
#include <catch2/catch.hpp>

#include <random>

#include "fwvr/error.hpp"
#include "net/client.hpp"
#include "net/frame.hpp"
#include "test_net_support.hpp"

using namespace fwvr;
using fwvr::test::Bytes;

namespace {

// A stream of frames with sizes spanning 1 byte to past the 64 KiB mark, plus the frames themselves.
std::pair<Bytes, std::vector<Bytes>> sample_stream(std::size_t max_size) {
  std::vector<Bytes> frames;
  const std::size_t sizes[] = {1, 2, 3, 4, 5, 255, 256, 1000, 65535, 65536, 65537, max_size};
  std::uint32_t seed = 1;
  for (std::size_t s : sizes) frames.push_back(test::random_bytes(s, seed++));
  Bytes stream;
  for (const auto& f : frames) net::append_frame(stream, f.data(), f.size());
  return {stream, frames};
}

// Feeds `stream` in pieces chosen by `next_piece`, draining after each feed as the server does.
std::vector<Bytes> parse_in_pieces(const Bytes& stream, std::size_t max,
                                   const std::function<std::size_t()>& next_piece) {
  net::FrameReader reader(max);
  std::vector<Bytes> out;
  Bytes frame;
  std::size_t pos = 0, most_held = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min(next_piece(), stream.size() - pos);
    reader.feed(stream.data() + pos, n);
    pos += n;
    while (reader.next(frame)) out.push_back(frame);
    most_held = std::max(most_held, reader.buffered());
  }
  // Once drained, only a partial frame can remain: at most its 4-byte prefix and max - 1 body bytes.
  CHECK(most_held < max + net::kFramePrefixBytes);
  CHECK(reader.buffered() == 0);
  return out;
}

}  // namespace

TEST_CASE("append_frame writes a little-endian u32 length then the message", "[net]") {
  const Bytes msg = test::random_bytes(0x010203, 7);
  Bytes out = {0xAA};  // appends, never overwrites
  net::append_frame(out, msg.data(), msg.size());
  REQUIRE(out.size() == 1 + 4 + msg.size());
  CHECK(out[0] == 0xAA);
  CHECK(Bytes(out.begin() + 1, out.begin() + 5) == test::le32(0x010203));
  CHECK((Bytes(out.begin() + 5, out.end()) == msg));
  CHECK_THROWS_AS(net::append_frame(out, msg.data(), 0), Error);
}

TEST_CASE("FrameReader gives the same frames however the stream is split", "[net]") {
  const std::size_t max = 70000;
  const auto [stream, frames] = sample_stream(max);

  SECTION("all at once") {
    CHECK((parse_in_pieces(stream, max, [] { return std::size_t(1) << 30; }) == frames));
  }
  SECTION("byte by byte") {
    CHECK((parse_in_pieces(stream, max, [] { return std::size_t(1); }) == frames));
  }
  SECTION("random splits") {
    for (std::uint32_t seed = 0; seed < 5; ++seed) {
      std::mt19937 rng(seed);
      std::uniform_int_distribution<std::size_t> piece(1, 9000);
      CHECK((parse_in_pieces(stream, max, [&] { return piece(rng); }) == frames));
    }
  }
}

TEST_CASE("FrameReader holds frames until popped and accepts exactly max_frame_bytes", "[net]") {
  net::FrameReader reader(10);
  Bytes stream;
  const Bytes a = test::random_bytes(10, 1), b = test::random_bytes(3, 2);
  net::append_frame(stream, a.data(), a.size());
  net::append_frame(stream, b.data(), b.size());
  reader.feed(stream.data(), stream.size() - 1);  // b is one byte short
  Bytes got;
  REQUIRE(reader.next(got));
  CHECK(got == a);
  CHECK_FALSE(reader.next(got));
  CHECK(reader.buffered() == 4 + 3 - 1);
  reader.feed(stream.data() + stream.size() - 1, 1);
  REQUIRE(reader.next(got));
  CHECK(got == b);
  CHECK_FALSE(reader.next(got));
  CHECK(reader.buffered() == 0);
}

TEST_CASE("FrameReader rejects length 0 and lengths above the limit as soon as the prefix arrives", "[net]") {
  auto expect_data_error = [](std::uint32_t length, std::size_t max, const std::string& named) {
    net::FrameReader reader(max);
    const Bytes prefix = test::le32(length);
    reader.feed(prefix.data(), 3);  // 3 bytes: the length is not known yet, so no verdict
    try {
      reader.feed(prefix.data() + 3, 1);
      FAIL("length " << length << " was accepted");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Data);
      CHECK_THAT(e.what(), Catch::Contains(named));
    }
    // The reader stays failed rather than resynchronising on garbage.
    const Bytes more = {1, 2, 3, 4};
    CHECK_THROWS_AS(reader.feed(more.data(), more.size()), Error);
  };
  expect_data_error(0, 100, "length 0");
  expect_data_error(101, 100, "101");
  expect_data_error(0xFFFFFFFFu, net::kDefaultMaxFrameBytes, "4294967295");
}

TEST_CASE("parse_host_port splits host:port and rejects malformed text", "[net]") {
  CHECK(net::parse_host_port("127.0.0.1:8080") == std::pair<std::string, int>("127.0.0.1", 8080));
  CHECK(net::parse_host_port("example.org:1") == std::pair<std::string, int>("example.org", 1));
  CHECK(net::parse_host_port("[::1]:65535") == std::pair<std::string, int>("::1", 65535));
  for (const char* bad : {"", "host", "host:", ":80", "host:0", "host:65536", "host:8x", "::1:80", "[::1]80", "h:-1"}) {
    INFO(bad);
    try {
      net::parse_host_port(bad);
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK_THAT(e.what(), Catch::Contains(std::string("'") + bad + "'"));
    }
  }
}
