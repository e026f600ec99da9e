// The blocking stream client: sends a request, reconstructs each level as its chunk
// arrives, and reports time and bytes per level.
#include <chrono>
#include <optional>

#include "base/messages.hpp"
#include "fwvr/error.hpp"
#include "fwvr/stream.hpp"
#include "net/client.hpp"

namespace fwvr {

using namespace stream;

struct StreamClient::Impl {
  net::FrameClient client;
  std::string where;
  std::uint32_t last_id = 0;
  bool sent = false;
  std::chrono::steady_clock::time_point sent_at;
  std::size_t consumed = 0;  // frame bytes (prefix included) taken from the socket since the request
  std::vector<Bytes> messages;
  Impl(const std::string& host, int port, double timeout)
      : client(host, port, timeout), where(host + ":" + std::to_string(port)) {}
};

StreamClient::StreamClient(const std::string& host, int port, double connect_timeout_s)
    : impl_(std::make_unique<Impl>(host, port, connect_timeout_s)) {}
StreamClient::~StreamClient() = default;
std::size_t StreamClient::bytes_received() const { return impl_->client.bytes_received(); }
const std::vector<Bytes>& StreamClient::last_messages() const { return impl_->messages; }

void StreamClient::send(const Request& request) {
  impl_->client.send(encode(request));
  impl_->last_id = request.id;
  impl_->sent = true;
  impl_->sent_at = std::chrono::steady_clock::now();
  impl_->consumed = 0;
}

StreamHeader StreamClient::receive(Device& device, const std::function<void(const StreamLevel&)>& on_level,
                                   double timeout_s, bool native, FftBackend fft) {
  auto& s = *impl_;
  if (!s.sent) fail(ErrorKind::Usage, "stream client: receive() before send()");
  s.messages.clear();
  std::optional<StreamHeader> header;
  std::optional<StreamReconstructor> rec;
  Bytes m;
  for (;;) {
    bool got = false;
    try {
      got = s.client.receive(m, timeout_s);
    } catch (const Error& e) {
      // The connection ending once the answer has begun is a truncated stream: bad data
      // (exit 3, as docs/cli.md promises), not an unreachable server.
      if (e.kind() != ErrorKind::Other || s.client.bytes_received() == 0) throw;
      fail(ErrorKind::Data, "stream from " + s.where + " truncated after " + std::to_string(s.client.bytes_received()) +
                                " bytes" +
                                (header ? " (" + std::to_string(s.messages.size() - 1) + " of " +
                                              std::to_string(header->chunk_count) + " chunks)"
                                        : "") +
                                ": " + e.what());
    }
    if (!got) {
      if (s.client.bytes_received() > 0 && header)
        fail(ErrorKind::Data, "stream from " + s.where + " truncated: no frame for " + std::to_string(timeout_s) +
                                  " s after " + std::to_string(s.messages.size() - 1) + " of " +
                                  std::to_string(header->chunk_count) + " chunks");
      fail(ErrorKind::Other, "stream client: no frame from " + s.where + " for " + std::to_string(timeout_s) + " s");
    }
    const auto arrived = std::chrono::steady_clock::now();
    s.consumed += m.size() + 4;
    switch (message_type(m)) {
      case MessageType::header: {
        StreamHeader h = decode_header(m);
        if (h.id != s.last_id) continue;  // the answer to an older request
        header = h;
        s.messages.clear();
        s.messages.push_back(m);
        rec.emplace(device, h, fft);
        break;
      }
      case MessageType::chunk: {
        if (!header) continue;  // of an older request (its header was skipped)
        Chunk c = decode_chunk(m, *header);
        s.messages.push_back(m);
        auto t0 = std::chrono::steady_clock::now();
        rec->add(c);
        StreamLevel level;
        level.level = rec->level();
        level.image = rec->image(native);
        level.reconstruct_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        level.ms_since_request = std::chrono::duration<double, std::milli>(arrived - s.sent_at).count();
        level.bytes_so_far = s.consumed;
        level.chunk_bytes = m.size();
        if (on_level) on_level(level);
        break;
      }
      case MessageType::end: {
        End e = decode_end(m);
        if (!header || e.id != header->id) continue;
        s.messages.push_back(m);
        if (!rec->complete() || e.chunk_count != header->chunk_count)
          fail(ErrorKind::Data, "stream end: field 'chunk_count' = " + std::to_string(e.chunk_count) +
                                    ", the header announced " + std::to_string(header->chunk_count) +
                                    (rec->complete() ? "" : " and fewer arrived"));
        return *header;
      }
      case MessageType::error: {
        ErrorMessage e = decode_error(m);
        if (e.id != s.last_id && e.id != 0) continue;
        // The server's text is another party's bytes: one printable line, bounded.
        fail(ErrorKind::Data,
             "server " + s.where + " refused request " + std::to_string(e.id) + ": " + base::printable_line(e.text));
      }
      default:
        fail(ErrorKind::Data,
             "stream: a message from " + s.where + " with an unknown magic (" + std::to_string(m.size()) + " bytes)");
    }
  }
}

StreamHeader StreamClient::fetch(const Request& request, Device& device,
                                 const std::function<void(const StreamLevel&)>& on_level, double timeout_s, bool native,
                                 FftBackend fft) {
  send(request);
  return receive(device, on_level, timeout_s, native, fft);
}

}  // namespace fwvr

namespace fwvr {
std::pair<std::string, int> parse_host_port(const std::string& text) { return net::parse_host_port(text); }
}  // namespace fwvr
