#include "net/token_bucket.hpp"

#include <algorithm>

namespace fwvr::net {

TokenBucket::TokenBucket(double bytes_per_s, double now_s)
    : rate_(bytes_per_s),
      burst_(kMinWrite + bytes_per_s * 1e-3),
      catch_up_(burst_ + bytes_per_s * kCatchUpSeconds),
      tokens_(burst_),
      last_s_(now_s) {}

void TokenBucket::refill(double now_s) {
  if (now_s > last_s_) tokens_ = std::min(backlogged_ ? catch_up_ : burst_, tokens_ + (now_s - last_s_) * rate_);
  last_s_ = std::max(last_s_, now_s);
}

std::size_t TokenBucket::allowance(std::size_t want, double now_s) {
  if (unlimited()) return want;
  refill(now_s);
  const double need = std::min(double(want), kMinWrite);
  const std::size_t allowed = tokens_ < need ? 0 : std::min(want, static_cast<std::size_t>(tokens_));
  backlogged_ = allowed < want;
  return allowed;
}

void TokenBucket::consume(std::size_t n) {
  if (!unlimited()) tokens_ -= double(n);
}

double TokenBucket::ready_at(std::size_t want, double now_s) {
  if (unlimited()) return now_s;
  refill(now_s);
  const double need = std::min(double(want), kMinWrite);
  return tokens_ >= need ? now_s : now_s + (need - tokens_) / rate_;
}

}  // namespace fwvr::net
