#pragma once
// Length-prefixed framing shared by sockets and recorded stream files:
// u32 little-endian length L (1 <= L <= max_frame_bytes), then L message bytes.
// The framing knows nothing about what a message means; that is host/stream/'s job.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace fwvr::net {

constexpr std::size_t kDefaultMaxFrameBytes = 64u << 20;
constexpr std::size_t kFramePrefixBytes = 4;

// Appends the 4-byte length prefix and the message to `out`.
// Throws fwvr::Error(Usage) for an empty message or one whose length does not fit in u32.
void append_frame(std::vector<std::uint8_t>& out, const std::uint8_t* data, std::size_t size);

// Incremental parser: feed() bytes as they arrive, next() pops complete frames.
// A bad length prefix is reported as soon as its 4 bytes have been fed (before any of
// the body is buffered), and the reader stays failed: every later feed() throws again.
// buffered() stays below max + 4 + the size of one feed() when the caller pops all
// ready frames after each feed() (the server reads in 64 KiB chunks).
class FrameReader {
 public:
  explicit FrameReader(std::size_t max_frame_bytes = kDefaultMaxFrameBytes);
  void feed(const std::uint8_t* data,
            std::size_t size);                  // throws fwvr::Error(Data) naming the length for L == 0 or L > max
  bool next(std::vector<std::uint8_t>& frame);  // true and the frame's message bytes when one is complete
  std::size_t buffered() const;                 // bytes held (bounded by max + 4)

 private:
  std::size_t max_frame_bytes_;
  // Unconsumed bytes live in buf_[head_, buf_.size()); frames before checked_ have had their
  // length prefix validated, so a bad length is reported as soon as its 4 bytes arrive.
  std::vector<std::uint8_t> buf_;
  std::size_t head_ = 0;
  std::size_t checked_ = 0;
};

}  // namespace fwvr::net
