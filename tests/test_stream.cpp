// The coefficient stream: wire format, producer (StreamSource), recorded
// streams and the client's reconstruction (StreamReconstructor), against the local
// FwvrRenderer images. 32³ phantom, M = 2, one slice-grid size: the whole tag is quick.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstring>
#include <random>

#include "fwvr/error.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/metrics.hpp"
#include "fwvr/phantom.hpp"
#include "fwvr/stream.hpp"
#include "test_io_helpers.hpp"
#include "test_stream_support.hpp"
#include "test_support.hpp"

using namespace fwvr;
using namespace fwvr::stream;
using streamtest::fixture;
using streamtest::l2_diff;

namespace {

// Decodes a whole recorded answer into images, one per level (full size, or native).
struct Replayed {
  StreamHeader header;
  std::vector<Image> images;  // level M first
  std::vector<int> levels;
  std::vector<double> bounds;  // int16_error_bound() after each chunk
};
Replayed replay(const std::vector<Bytes>& messages, bool native = false) {
  Replayed out;
  REQUIRE(messages.size() >= 3);
  out.header = decode_header(messages.front());
  StreamReconstructor rec(streamtest::client_device(), out.header);
  for (std::size_t i = 1; i + 1 < messages.size(); ++i) {
    rec.add(decode_chunk(messages[i], out.header));
    out.levels.push_back(rec.level());
    out.images.push_back(rec.image(native));
    out.bounds.push_back(rec.int16_error_bound());
  }
  CHECK(rec.complete());
  End e = decode_end(messages.back());
  CHECK(e.chunk_count == out.header.chunk_count);
  return out;
}

std::vector<std::complex<float>> random_half_planes(int arrays, int n, std::mt19937& rng) {
  // Spectrum-like: magnitudes falling off by 4 decades from DC, so block scales matter.
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<std::complex<float>> v(std::size_t(arrays) * n * (n / 2 + 1));
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::size_t col = i % std::size_t(n / 2 + 1), row = (i / std::size_t(n / 2 + 1)) % std::size_t(n);
    const double f = std::hypot(double(col), double(std::min(row, std::size_t(n) - row))) / n;
    const float amp = float(1e3 * std::pow(1e-4, f));
    v[i] = {amp * g(rng), amp * g(rng)};
  }
  return v;
}

}  // namespace

TEST_CASE("stream: every message round-trips through encode and decode", "[stream]") {
  Request q{7, View::degrees(33, 250), Mode::interactive, Element::int16, 100, 80, 0.5};
  Bytes qb = encode(q);
  CHECK(qb.size() == 46);  // the documented size
  Request q2 = decode_request(qb);
  CHECK(q2.id == 7);
  CHECK(q2.view.theta == q.view.theta);
  CHECK(q2.view.phi == q.view.phi);
  CHECK(q2.mode == Mode::interactive);
  CHECK(q2.element == Element::int16);
  CHECK((q2.width == 100 && q2.height == 80 && q2.pixel == 0.5));

  StreamHeader h;
  h.id = 9;
  h.view = View::degrees(10, 20);
  h.levels = 2;
  h.geometry = {60, 50, 1.25};
  h.slice_size = 72;
  h.element = Element::int16;
  h.quant_block = 8;
  h.chunk_count = 3;
  h.source = Source::direct;
  h.wavelet = "bspline4";
  h.box = {40.0, 36.0, 66.0};
  Bytes hb = encode(h);
  CHECK(hb.size() == 114);
  StreamHeader h2 = decode_header(hb);
  CHECK((h2.id == 9 && h2.levels == 2 && h2.slice_size == 72 && h2.quant_block == 8 && h2.chunk_count == 3));
  CHECK((h2.geometry.width == 60 && h2.geometry.height == 50 && h2.geometry.pixel == 1.25 && h2.wavelet == "bspline4"));
  CHECK(h2.box == h.box);

  CHECK(decode_end(encode(End{9, 3})).chunk_count == 3);
  CHECK(decode_error(encode(ErrorMessage{9, "no such view"})).text == "no such view");

  // Chunks: float32 is bit-exact; int16 within 0.504 of a step per real component.
  std::mt19937 rng(5);
  StreamHeader f = h;
  f.element = Element::float32;
  f.quant_block = 0;
  for (int level : {1, 2}) {
    const ChunkKind kind = level == 2 ? ChunkKind::approximation : ChunkKind::details;
    const int arrays = kind == ChunkKind::approximation ? 1 : 3, n = 72 >> level;
    auto values = random_half_planes(arrays, n, rng);
    Chunk exact = decode_chunk(encode_chunk(9, kind, level, n, Element::float32, 0, values.data()), f);
    CHECK(exact.values == values);
    for (int block : {8, 0}) {
      StreamHeader hq = h;
      hq.quant_block = block;
      Bytes cb = encode_chunk(9, kind, level, n, Element::int16, block, values.data());
      CHECK(cb.size() < encode_chunk(9, kind, level, n, Element::float32, 0, values.data()).size() * 0.6);
      Chunk c = decode_chunk(cb, hq);
      REQUIRE(c.values.size() == values.size());
      const int cols = n / 2 + 1, bh = block ? block : 1, bw = block ? block : cols;
      const int nbx = (cols + bw - 1) / bw, nby = (n + bh - 1) / bh;
      double worst = 0;  // error in steps of the block's scale
      for (std::size_t i = 0; i < values.size(); ++i) {
        const int a = int(i / (std::size_t(n) * cols)), r = int(i / cols) % n, col = int(i % cols);
        const float s = c.scales[std::size_t(a) * nbx * nby + std::size_t(r / bh) * nbx + col / bw];
        REQUIRE(s > 0);
        worst = std::max({worst, std::fabs(double(c.values[i].real()) - values[i].real()) / s,
                          std::fabs(double(c.values[i].imag()) - values[i].imag()) / s});
      }
      INFO("block " << block << ": worst error " << worst << " steps");
      CHECK(worst <= kInt16StepBound);
      CHECK(worst >= 0.3);  // the rounding really happened (a uniform error reaches near 0.5)
    }
  }
}

TEST_CASE("stream: a recorded stream replays to the local FwvrRenderer image of every level", "[stream]") {
  auto& f = fixture();
  const View view = View::degrees(63, 141);
  StreamSource source(f.renderer);
  auto messages = source.answer({1, view, Mode::at_rest, Element::float32});
  iotest::TempDir dir;
  write_recording(dir.file("view.fwvrec"), messages);
  auto replayed = read_recording(dir.file("view.fwvrec"));
  REQUIRE(replayed == messages);
  Replayed full = replay(replayed), native = replay(replayed, true);
  const int M = f.renderer.levels();
  CHECK(full.header.source == Source::direct);
  CHECK(full.header.chunk_count == M + 1);
  CHECK(full.header.slice_size == f.renderer.slice_size(f.geometry));
  f.renderer.start(view, f.geometry);
  for (int i = 0; i <= M; ++i) {
    const int level = M - i;
    CHECK(full.levels[std::size_t(i)] == level);
    // float32 payloads: the client runs the same float operations as the local renderer;
    // only the Hermitian half-plane (restored by symmetry) and rounding differ: ≤ 1e-5.
    Image local = f.renderer.image(level);
    INFO("level " << level << " full-size rel L2 " << rel_l2(full.images[std::size_t(i)], local));
    CHECK(rel_l2(full.images[std::size_t(i)], local) <= 1e-5);
    Image local_native = f.renderer.image(level, true);
    REQUIRE(native.images[std::size_t(i)].width == local_native.width);
    INFO("native rel L2 " << rel_l2(native.images[std::size_t(i)], local_native));
    // Native: the client synthesises C^K from C^M + details (perfect reconstruction),
    // the local renderer takes the FWD's C^K: equal up to float rounding of M − K steps.
    CHECK(rel_l2(native.images[std::size_t(i)], local_native) <= 1e-5);
    CHECK(full.bounds[std::size_t(i)] == 0.0);
  }
  // Level 0 is the FVR image too (the test of the whole chain against Algorithm 1).
  CHECK(rel_l2(full.images.back(), f.renderer.fvr().render(view, f.geometry)) <= 1e-4);
}

TEST_CASE("stream: int16 payloads stay within the bound stated from the scales", "[stream]") {
  // Orthonormal (ortho-spline4, R = 1: the bound is Parseval's) and biorthogonal
  // (bspline4, the bound carries the synthesis norm R^{2M}).
  for (auto* fx : {&streamtest::ortho_fixture(), &fixture()}) {
    auto& f = *fx;
    const View view = View::degrees(120, 300);
    StreamSource source(f.renderer);
    Replayed exact = replay(source.answer({2, view, Mode::at_rest, Element::float32}));
    auto q = source.answer({3, view, Mode::at_rest, Element::int16});
    std::size_t bytes_f = 0, bytes_q = 0;
    for (auto& m : source.answer({2, view, Mode::at_rest, Element::float32})) bytes_f += m.size();
    for (auto& m : q) bytes_q += m.size();
    CHECK(bytes_q < 0.6 * bytes_f);  // 4 bytes per value instead of 8, plus 1/64 of scales
    Replayed quant = replay(q);
    for (std::size_t i = 0; i < quant.images.size(); ++i) {
      const double err = l2_diff(quant.images[i], exact.images[i]);
      INFO(f.renderer.wavelet() << " level " << quant.levels[i] << ": ‖Δ‖ " << err << " bound " << quant.bounds[i]
                                << " rel " << rel_l2(quant.images[i], exact.images[i]));
      CHECK(err <= quant.bounds[i]);
      CHECK(quant.bounds[i] > 0);
      // 15-bit steps, one scale per row: the image is good to well under 1e-3.
      CHECK(rel_l2(quant.images[i], exact.images[i]) <= 1e-3);
    }
  }
}

TEST_CASE("stream: interactive requests send C^M only, from the stack when one is loaded", "[stream]") {
  auto& f = fixture();
  const int M = f.renderer.levels();
  const View view = View::degrees(37, 77);
  StreamSource direct(f.renderer);
  Replayed d = replay(direct.answer({4, view, Mode::interactive, Element::float32}));
  CHECK(d.header.source == Source::direct);
  CHECK(d.header.chunk_count == 1);
  REQUIRE(d.levels == std::vector<int>{M});
  f.renderer.start(view, f.geometry);
  CHECK(rel_l2(d.images[0], f.renderer.image(M)) <= 1e-5);

  ViewStack stack = ViewStack::build(f.renderer, f.volume, f.geometry, {30, 60, 1});
  StreamSource interp(f.renderer, &stack);
  Replayed s = replay(interp.answer({5, view, Mode::interactive, Element::float32}));
  CHECK(s.header.source == Source::stack);
  REQUIRE(s.images.size() == 1);
  CHECK(rel_l2(s.images[0], stack.render(view, false)) <= 1e-5);
  // An at-rest request ignores the stack: exact coefficients, all levels.
  Replayed r = replay(interp.answer({6, view, Mode::at_rest, Element::float32}));
  CHECK(r.header.source == Source::direct);
  f.renderer.start(view, f.geometry);
  CHECK(rel_l2(r.images.back(), f.renderer.image(0)) <= 1e-5);
  // A geometry other than the stack's is served directly.
  Replayed g = replay(interp.answer({7, view, Mode::interactive, Element::float32, 40, 40, 0}));
  CHECK(g.header.source == Source::direct);
  CHECK((g.header.geometry.width == 40 && g.images[0].width == 40));
}

TEST_CASE("stream: bad requests are refused with Error(Usage); bad chunk order with Error(Data)", "[stream]") {
  auto& f = fixture();
  StreamSource source(f.renderer);
  CHECK_THROWS_AS(source.begin({1, View{4.0, 0.0}, Mode::at_rest, Element::float32}), Error);  // θ > π
  auto messages = source.answer({8, View::degrees(20, 30), Mode::at_rest, Element::float32});
  StreamHeader h = decode_header(messages[0]);
  auto expect_data = [](auto&& fn, const char* needle) {
    try {
      fn();
      FAIL("accepted");
    } catch (const Error& e) {
      INFO(e.what());
      CHECK(e.kind() == ErrorKind::Data);
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
    }
  };
  {
    StreamReconstructor rec(streamtest::client_device(), h);
    expect_data([&] { rec.add(decode_chunk(messages[2], h)); }, "out of order");  // D^M before C^M
  }
  {
    StreamReconstructor rec(streamtest::client_device(), h);
    rec.add(decode_chunk(messages[1], h));
    expect_data([&] { rec.add(decode_chunk(messages[3], h)); }, "out of order");  // D^{M−1} before D^M
  }
  StreamHeader other = h;
  other.id = 99;
  expect_data([&] { decode_chunk(messages[1], other); }, "request_id");
  StreamHeader unknown = h;
  unknown.wavelet = "nonesuch";
  expect_data([&] { StreamReconstructor(streamtest::client_device(), decode_header(encode(unknown))); }, "wavelet");
}

TEST_CASE("stream: malformed messages throw Error(Data) naming the field, never read out of bounds", "[stream][fuzz]") {
  auto& f = fixture();
  StreamSource source(f.renderer);
  auto messages = source.answer({11, View::degrees(80, 10), Mode::at_rest, Element::int16});
  const StreamHeader h = decode_header(messages[0]);
  const Bytes& chunk = messages[1];
  auto field_error = [&](const Bytes& m, const std::string& needle) {
    try {
      switch (message_type(m)) {
        case MessageType::chunk:
          decode_chunk(m, h);
          break;
        case MessageType::header:
          decode_header(m);
          break;
        default:
          decode_request(m);
          break;
      }
      return std::string("accepted");
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::Data) return std::string("wrong kind: ") + e.what();
      if (std::string(e.what()).find(needle) == std::string::npos)
        return std::string("does not name ") + needle + ": " + e.what();
      return std::string();
    }
  };
  Bytes wrong_magic = chunk;
  wrong_magic[3] = 'Z';
  CHECK(field_error(wrong_magic, "magic") == "");  // unknown type: decoded as a request, refused by magic
  Bytes wrong_version = chunk;
  wrong_version[4] = 2;
  CHECK(field_error(wrong_version, "version") == "");
  CHECK(field_error(Bytes(chunk.begin(), chunk.begin() + std::ptrdiff_t(chunk.size() / 2)), "crc32") == "");
  CHECK(field_error(Bytes(chunk.begin(), chunk.begin() + 5), "version") == "");
  Bytes flipped = chunk;
  flipped[chunk.size() / 3] ^= 0x04;
  CHECK(field_error(flipped, "crc32") == "");
  Bytes header_flipped = messages[0];
  header_flipped[30] ^= 0x80;
  CHECK(field_error(header_flipped, "crc32") == "");
  Bytes request = encode(Request{1, View::degrees(10, 10)});
  request[26] = 7;  // mode
  CHECK(field_error(request, "mode") == "");
  request = encode(Request{1, View::degrees(10, 10), Mode::at_rest, Element::float32, -5, 3, 0});
  CHECK(field_error(request, "width") == "");
  request = encode(Request{1, View::degrees(10, 10)});
  request.push_back(0);
  CHECK(field_error(request, "length") == "");

  // Random mutations of every message kind: each decode either succeeds (a request has
  // no CRC, so some flips are valid requests) or throws Error(Data); nothing else.
  std::mt19937 rng(2026);
  std::vector<Bytes> seeds = messages;
  seeds.push_back(encode(Request{3, View::degrees(1, 2), Mode::interactive, Element::int16, 0, 0, 0}));
  seeds.push_back(encode(ErrorMessage{3, "x"}));
  int accepted = 0, refused = 0, chunks_accepted = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Bytes m = seeds[std::size_t(trial) % seeds.size()];
    const Bytes original = m;
    switch (rng() % 4) {
      case 0:
        m[rng() % m.size()] ^= std::uint8_t(1u << (rng() % 8));
        break;  // one bit
      case 1:
        m.resize(rng() % m.size());
        break;  // truncated
      case 2:
        for (int k = 0; k < 8; ++k) m[rng() % m.size()] = std::uint8_t(rng());
        break;
      default:
        m.insert(m.end(), rng() % 16 + 1, std::uint8_t(rng()));
        break;  // trailing junk
    }
    try {
      switch (message_type(m)) {
        case MessageType::request:
          decode_request(m);
          break;
        case MessageType::header:
          decode_header(m);
          break;
        case MessageType::chunk:
          decode_chunk(m, h);
          chunks_accepted += m != original;
          break;
        case MessageType::end:
          decode_end(m);
          break;
        case MessageType::error:
          decode_error(m);
          break;
        case MessageType::unknown:
          decode_request(m);
          break;
      }
      ++accepted;
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::Data) FAIL("not Error(Data): " << e.what());
      ++refused;
    }
  }
  INFO("accepted " << accepted << ", refused " << refused);
  CHECK(refused > 2000);
  CHECK(chunks_accepted == 0);  // CRC32 catches every altered chunk (≤ 8 changed bytes, truncation, junk)
  // Random bytes with a valid magic and version.
  for (int trial = 0; trial < 500; ++trial) {
    Bytes m(rng() % 200);
    for (auto& b : m) b = std::uint8_t(rng());
    const char* magics[] = {"FWVQ", "FWVC", "FWVK", "FWVE", "FWVX"};
    if (m.size() >= 6) {
      std::memcpy(m.data(), magics[trial % 5], 4);
      m[4] = 1;
      m[5] = 0;
    }
    try {
      switch (message_type(m)) {
        case MessageType::header:
          decode_header(m);
          break;
        case MessageType::chunk:
          decode_chunk(m, h);
          break;
        case MessageType::end:
          decode_end(m);
          break;
        case MessageType::error:
          decode_error(m);
          break;
        default:
          decode_request(m);
          break;
      }
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::Data) FAIL("not Error(Data): " << e.what());
    }
  }
}
