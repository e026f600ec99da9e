#pragma once
// A blocking client of the frame server: one TCP connection, whole-frame sends, and
// receives with a timeout (Boost.Asio operations run to a deadline) parsed by FrameReader.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "net/frame.hpp"

namespace fwvr::net {

class FrameClient {
 public:
  // Error(Other) naming host:port and errno on failure; timeout applies to connect.
  FrameClient(const std::string& host, int port, double connect_timeout_s = 5,
              std::size_t max_frame_bytes = kDefaultMaxFrameBytes);
  ~FrameClient();
  FrameClient(const FrameClient&) = delete;
  FrameClient& operator=(const FrameClient&) = delete;

  void send(const std::vector<std::uint8_t>& message);  // blocking, whole frame
  // Blocks up to timeout_s for the next complete frame; false on timeout; Error(Data) on a bad frame,
  // Error(Other) "connection closed by peer" on EOF.
  bool receive(std::vector<std::uint8_t>& message, double timeout_s);
  std::size_t bytes_received() const;  // including prefixes

 private:
  struct Impl;  // the Asio context and socket (client.cpp)
  std::unique_ptr<Impl> impl_;
  std::string where_;  // "host:port", for messages
  FrameReader reader_;
  std::size_t bytes_received_ = 0;
};

// "host:port" → pair; Error(Usage) naming the text otherwise.
std::pair<std::string, int> parse_host_port(const std::string& text);

}  // namespace fwvr::net
