#include "net/frame.hpp"

#include <cstring>
#include <limits>
#include <string>

#include "fwvr/error.hpp"

namespace fwvr::net {
namespace {

std::uint32_t read_le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

}  // namespace

void append_frame(std::vector<std::uint8_t>& out, const std::uint8_t* data, std::size_t size) {
  if (size == 0) fail(ErrorKind::Usage, "frame: cannot send an empty message (length 0 is reserved as invalid)");
  if (size > std::numeric_limits<std::uint32_t>::max())
    fail(ErrorKind::Usage, "frame: message of " + std::to_string(size) + " bytes does not fit a u32 length prefix");
  const auto n = static_cast<std::uint32_t>(size);
  const std::uint8_t prefix[kFramePrefixBytes] = {std::uint8_t(n), std::uint8_t(n >> 8), std::uint8_t(n >> 16),
                                                  std::uint8_t(n >> 24)};
  out.insert(out.end(), prefix, prefix + kFramePrefixBytes);
  out.insert(out.end(), data, data + size);
}

FrameReader::FrameReader(std::size_t max_frame_bytes) : max_frame_bytes_(max_frame_bytes) {
  if (max_frame_bytes == 0) fail(ErrorKind::Usage, "frame: max_frame_bytes must be at least 1");
}

void FrameReader::feed(const std::uint8_t* data, std::size_t size) {
  // Drop consumed bytes before growing, so the buffer never holds more than the
  // unconsumed tail plus this feed.
  if (head_ > 0 && (head_ == buf_.size() || head_ >= buf_.size() / 2)) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(head_));
    checked_ -= head_;
    head_ = 0;
  }
  buf_.insert(buf_.end(), data, data + size);
  // Validate every length prefix that is now fully visible, walking frame by frame.
  while (buf_.size() - checked_ >= kFramePrefixBytes) {
    const std::uint32_t length = read_le32(buf_.data() + checked_);
    if (length == 0) fail(ErrorKind::Data, "frame: invalid frame length 0");
    if (length > max_frame_bytes_)
      fail(ErrorKind::Data, "frame: frame length " + std::to_string(length) + " exceeds the limit of " +
                                std::to_string(max_frame_bytes_) + " bytes");
    const std::size_t end = checked_ + kFramePrefixBytes + length;
    if (end > buf_.size()) break;  // body still incomplete; its prefix is already known good
    checked_ = end;
  }
}

bool FrameReader::next(std::vector<std::uint8_t>& frame) {
  // checked_ only ever moves past complete frames, so one is ready exactly when it is ahead of head_.
  if (checked_ == head_) return false;
  const std::size_t length = read_le32(buf_.data() + head_);
  const std::size_t begin = head_ + kFramePrefixBytes;
  frame.assign(buf_.begin() + static_cast<std::ptrdiff_t>(begin),
               buf_.begin() + static_cast<std::ptrdiff_t>(begin + length));
  head_ = begin + length;
  if (head_ == buf_.size()) {
    buf_.clear();
    head_ = checked_ = 0;
  }
  return true;
}

std::size_t FrameReader::buffered() const { return buf_.size() - head_; }

}  // namespace fwvr::net
