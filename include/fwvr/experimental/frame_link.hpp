#pragma once
// EXPERIMENTAL: for benchmarks and research; may change.
// A loopback request/answer link with the stream server's link model (latency plus a
// token-bucket bandwidth): each request is answered with the bytes `answer` returns. The
// streaming benchmark sends a whole image through it as the baseline for progressive streams.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "fwvr/export.hpp"

namespace fwvr::experimental {

class FWVR_API FrameLink {
 public:
  FrameLink(double bandwidth_bits_per_s, double latency_ms, std::function<std::vector<std::uint8_t>()> answer);
  ~FrameLink();
  FrameLink(const FrameLink&) = delete;
  FrameLink& operator=(const FrameLink&) = delete;
  // One request and its answer; the answer's bytes on the wire (length prefix included).
  // Error(Other) when no answer arrives within `timeout_s`.
  std::size_t round_trip(double timeout_s = 60);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fwvr::experimental
