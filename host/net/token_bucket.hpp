#pragma once
// The link model's rate limiter: a token bucket in bytes. Tokens accrue at the link's
// byte rate. While the sender is idle (nothing ready, waiting out the latency, or the
// peer's window is full) the bucket holds at most a small burst: one MTU-sized packet
// plus 1 ms of traffic, so a throttled sender never runs ahead of the modelled link.
// While the sender is backlogged on the bucket itself, a real link would have kept
// transmitting, so tokens keep accruing up to kCatchUpSeconds of traffic: a server
// thread woken late by a busy machine catches up instead of losing link time.
#include <cstddef>

namespace fwvr::net {

class TokenBucket {
 public:
  // bytes_per_s <= 0 means unlimited: allowance() is always `want`.
  TokenBucket(double bytes_per_s, double now_s);

  bool unlimited() const { return rate_ <= 0; }
  // How many of `want` bytes may be written now (0 if the bucket holds fewer than
  // min(want, kMinWrite)); tiny writes are avoided because each costs a syscall and a packet.
  // A result below `want` marks the sender as backlogged on the bucket.
  std::size_t allowance(std::size_t want, double now_s);
  // Records that `n` bytes were written.
  void consume(std::size_t n);
  // The sender stopped for a reason other than the bucket (queue empty, latency, peer window full).
  void idle() { backlogged_ = false; }
  // The earliest time at which allowance(want) would be non-zero.
  double ready_at(std::size_t want, double now_s);

  static constexpr double kMinWrite = 1500;        // one Ethernet MTU
  static constexpr double kCatchUpSeconds = 0.05;  // longest scheduling delay made up for

 private:
  void refill(double now_s);

  double rate_;      // bytes per second
  double burst_;     // capacity while idle
  double catch_up_;  // capacity while backlogged
  double tokens_;
  double last_s_;
  bool backlogged_ = false;
};

}  // namespace fwvr::net
