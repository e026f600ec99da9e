#pragma once
// Client–server progressive rendering (paper sections 1 and 2.3.3): the server holds the
// volume's spectrum, extracts a view's slice and decomposes it (steps 1–2 of Algorithm 2,
// or interpolates C^M from a stack, Algorithm 3); the client, which never sees the volume,
// reconstructs each level as its coefficients arrive (steps 3–4: FWR + inverse FFT).
//
//   // server                                            // client
//   fwvr::StreamServer server(renderer, nullptr, {});    fwvr::StreamClient client("127.0.0.1", port);
//   server.run();  // until stop()                      client.fetch(request, device, [](const fwvr::StreamLevel& l) {
//   ... });
//
// ============================ Wire format, version 1 ============================
// Every message is one frame (net/frame.hpp: u32 little-endian length L, then L bytes),
// on a socket and in a recorded stream file alike. All integers and floats are
// little-endian; f32/f64 are IEEE-754. Every message starts with a 4-byte magic naming
// its type and a u16 version (= 1).
//
// Request (client → server), 46 bytes:
//   "FWVQ" | u16 version | u32 request_id | f64 theta | f64 phi (radians, DESIGN.md view)
//   | u8 mode (0 interactive: approximation only, 1 at rest: all levels)
//   | u8 element (1 float32, 2 int16) | u16 reserved (0)
//   | i32 width | i32 height | f64 pixel      (0, 0, 0 = the server's default geometry;
//                                              width 0 with pixel > 0: keep the field of view)
// StreamHeader (server → client, first message of a stream), 114 bytes:
//   "FWVC" | u16 version | u32 request_id | f64 theta | f64 phi | u8 mode | u8 element
//   | u8 source (0 direct FWVR, 1 interpolated from the stack) | u8 levels M (1..8)
//   | i32 width | i32 height | f64 pixel     (the image geometry served)
//   | i32 slice_size N (level-0 bins per side, a multiple of 2^(M+1))
//   | u16 quant_block B (int16: B × B bins per scale; 0 = one scale per row; float32: 0)
//   | u16 chunk_count (chunks that follow: 1 interactive, M + 1 at rest)
//   | f64 box[3] (the volume's world extent N·s per axis: full-size images are 0 outside
//     the shadow of this box, as the server's own renders are)
//   | char[32] wavelet (DESIGN.md name, NUL-padded) | u32 crc32 (zlib, of all bytes before it)
// Chunk (server → client, chunk_count of them, C^M first, then D^M, D^{M−1}, …, D^1):
//   "FWVK" | u16 version | u32 request_id | u8 kind (0 approximation C^M, 1 details D^{j,1..3})
//   | u8 level j | u8 element | u8 arrays (1 for C^M, 3 for D^{j,τ}, τ = 1, 2, 3)
//   | u32 size n (= N / 2^j, bins per side of each full array)
//   | u32 columns c (= n/2 + 1: the arrays are spectra of real signals, so only the
//                    Hermitian half-plane, columns 0..n/2 of every row, is sent)
//   | u16 quant_block (as the header) | u16 reserved (0)
//   | u32 count (complex values = arrays · n · c) | u32 scale_count
//   | f32 scales[scale_count]   (int16 only: per array, row-major blocks of B × B bins of
//                                the n × c half-plane, edge blocks smaller; 0 for float32)
//   | payload: count × (f32 re, f32 im)  or  count × (i16 re, i16 im)
//     (array-major, then row-major n × c, DFT order as host/pipeline/wavelet.hpp)
//   | u32 crc32 (zlib, of all bytes before it)
// End (after the last chunk):   "FWVE" | u16 version | u32 request_id | u32 chunk_count
// Error (instead of a stream):  "FWVX" | u16 version | u32 request_id | u16 length | length bytes UTF-8 (≤ 1024)
//
// Decoding validates every field (magic, version, enums, sizes against the header,
// counts against the message length, finite values, CRC32) and throws Error(Data)
// naming the message and the field; it never reads out of bounds.
//
// int16 payloads (the paper's 2-byte shorts): each block's scale is
// s = float(max(|re|, |im|) over the block / 32767), values q = round(x / s) clamped to
// ±32767, decoded as x̂ = q · s. Per real component |x̂ − x| ≤ 0.504 · s (half a step,
// plus float rounding of the product: 32767 · 2^-24 < 0.002 steps, doubled for margin).
// One scale per row of the half-plane (B = 0) is the default: measured on the CThead
// (bench/stream_bench.cpp, REPORT.md "stream"), it gives a lower error than 8 × 8 blocks
// at about the same bytes (n scales per array against n·(n/2+1)/64), and 4 × 4 blocks are
// better still for 4–5 % more bytes; B is a server option (fwvr serve --quant-block).
// The image error follows (StreamReconstructor::int16_error_bound): with the unnormalised
// DFTs, ‖Δimage‖₂ ≤ N² · R^{2M} · sqrt(Σ_arrays Σ_bins 2 · 2 · (0.504 s)² / n²) for the
// level-K image (the sum over the arrays received; the factor 2 · 2: both components, and a
// half-plane bin stands for up to two bins), R = the norm of one 1-D synthesis step on ℓ²
// (1 for orthonormal wavelets, where the bound is Parseval's; the M steps from C^M to the
// level-0 plane give R^{2M} in 2-D).
// ================================================================================
#include <array>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "fwvr/device.hpp"
#include "fwvr/export.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/image.hpp"
#include "fwvr/render.hpp"
#include "fwvr/view.hpp"

namespace fwvr {

class ViewStack;

namespace stream {

using Bytes = std::vector<std::uint8_t>;

constexpr std::uint16_t kWireVersion = 1;
constexpr int kMaxLevels = 8;
constexpr int kMaxSliceSize = 16384;  // bins per side of the level-0 slice grid
constexpr std::size_t kMaxErrorText = 1024;
constexpr int kDefaultQuantBlock = 0;  // one scale per half-plane row (measured best per byte)
// |x̂ − x| ≤ kInt16StepBound · s per real component (see above).
constexpr double kInt16StepBound = 0.504;

enum class Mode : std::uint8_t { interactive = 0, at_rest = 1 };
enum class Element : std::uint8_t { float32 = 1, int16 = 2 };
enum class Source : std::uint8_t { direct = 0, stack = 1 };
enum class ChunkKind : std::uint8_t { approximation = 0, details = 1 };
enum class MessageType { request, header, chunk, end, error, unknown };

FWVR_API std::string element_name(Element e);  // "float32" | "int16"
FWVR_API std::string mode_name(Mode m);        // "interactive" | "at-rest"
FWVR_API std::string source_name(Source s);    // "direct" | "stack"

struct FWVR_API Request {
  std::uint32_t id = 0;
  View view;
  Mode mode = Mode::at_rest;
  Element element = Element::float32;
  int width = 0, height = 0;  // 0 = the server's default
  double pixel = 0;           // 0 = the server's default
};

struct FWVR_API StreamHeader {
  std::uint32_t id = 0;
  View view;
  Mode mode = Mode::at_rest;
  Element element = Element::float32;
  Source source = Source::direct;
  int levels = 0;
  ImageGeometry geometry;
  int slice_size = 0;
  int quant_block = 0;
  int chunk_count = 0;
  std::array<double, 3> box{};  // world extent N·s of the volume per axis
  std::string wavelet;
};

struct FWVR_API Chunk {
  std::uint32_t id = 0;
  ChunkKind kind = ChunkKind::approximation;
  int level = 0;
  Element element = Element::float32;
  int size = 0;    // n: bins per side of each full array
  int arrays = 1;  // 1 (C^M) or 3 (D^{j,τ})
  int quant_block = 0;
  std::vector<std::complex<float>> values;  // arrays × n × (n/2+1) half-planes, dequantised
  std::vector<float> scales;                // int16: the block scales as sent
  int columns() const { return size / 2 + 1; }
};

struct FWVR_API End {
  std::uint32_t id = 0;
  int chunk_count = 0;
};

struct FWVR_API ErrorMessage {
  std::uint32_t id = 0;
  std::string text;
};

// The message's type from its magic (unknown for anything else, including < 4 bytes).
FWVR_API MessageType message_type(const Bytes& message);

FWVR_API Bytes encode(const Request& r);
FWVR_API Bytes encode(const StreamHeader& h);
FWVR_API Bytes encode(const End& e);
FWVR_API Bytes encode(const ErrorMessage& e);
// `values`: arrays × n × (n/2+1) complex half-planes (float). int16 quantises them in
// blocks of quant_block² (0: per row). Error(Usage) for inconsistent arguments.
FWVR_API Bytes encode_chunk(std::uint32_t id, ChunkKind kind, int level, int size, Element element, int quant_block,
                            const std::complex<float>* values);

// Each throws Error(Data) naming the message and field on anything malformed.
FWVR_API Request decode_request(const Bytes& message);
FWVR_API StreamHeader decode_header(const Bytes& message);
// Validates the chunk against the stream's header too (id, element, level, sizes).
FWVR_API Chunk decode_chunk(const Bytes& message, const StreamHeader& header);
FWVR_API End decode_end(const Bytes& message);
FWVR_API ErrorMessage decode_error(const Bytes& message);

// A recorded stream: the frames of one request's answer, back to back, exactly as on the
// socket (u32 length + message each).
FWVR_API void write_recording(const std::string& path, const std::vector<Bytes>& messages);
FWVR_API std::vector<Bytes> read_recording(const std::string& path);  // Error(Data) naming the file for bad framing

}  // namespace stream

// Server side: turns a request into the header and the chunks (from the FWVR pyramid of
// `renderer`, or C^M interpolated from `stack` for interactive requests when one is given
// and the geometry is the stack's). `renderer` (and `stack`) must outlive it.
class FWVR_API StreamSource {
 public:
  // `geometry`: the image a request with size 0 gets (width 0: the renderer's default).
  explicit StreamSource(FwvrRenderer& renderer, ViewStack* stack = nullptr,
                        int quant_block = stream::kDefaultQuantBlock, const ImageGeometry& geometry = {});
  ~StreamSource();
  StreamSource(StreamSource&&) noexcept;
  StreamSource& operator=(StreamSource&&) noexcept;

  // One request's answer. begin() does the device work (slice + FWD, or the stack
  // interpolation) and copies the coefficients to the host, so the renderer is free for
  // the next request; the chunks are encoded lazily, one per next() call.
  class Job {
   public:
    Job();
    ~Job();
    Job(Job&&) noexcept;
    Job& operator=(Job&&) noexcept;
    const stream::StreamHeader& header() const;
    // Header, C^M, D^M … D^1 (at rest), End; false when all were produced.
    bool next(stream::Bytes& message);
    int produced() const;  // messages produced so far
    bool done() const;

   private:
    friend class StreamSource;
    struct State;
    std::unique_ptr<State> s_;
  };
  // Error(Usage) for a request the renderer cannot serve (view, geometry, levels).
  Job begin(const stream::Request& request);
  // All messages of a request at once (tests, recordings).
  std::vector<stream::Bytes> answer(const stream::Request& request);
  ImageGeometry default_geometry() const;
  // Requests for images wider or taller than this are refused (Error(Usage)): each costs
  // a slice grid of that size on the device and its pyramid on the host.
  void set_max_image_side(int pixels);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Client side: the reconstruction of one stream on the client's own device, built from
// the header alone (no volume): FourierWavelet for (N, M, wavelet) + the inverse FFT.
class FWVR_API StreamReconstructor {
 public:
  StreamReconstructor(Device& device, const stream::StreamHeader& header, FftBackend fft = FftBackend::automatic);
  ~StreamReconstructor();
  StreamReconstructor(StreamReconstructor&&) noexcept;
  StreamReconstructor& operator=(StreamReconstructor&&) noexcept;

  const stream::StreamHeader& header() const;
  // Adds the next chunk; Error(Data) when it is out of order (C^M, then D^M … D^1) or
  // does not belong to this stream.
  void add(const stream::Chunk& chunk);
  // Level of the image the chunks so far give (M after C^M, j − 1 after D^j); −1 before any.
  int level() const;
  bool complete() const;  // every chunk the header announced has arrived
  // The current level's image: full size (W × H at Δ), equal to the local
  // FwvrRenderer::image(level()); native: ⌈W/2^K⌉ × ⌈H/2^K⌉ at 2^K·Δ as FwvrRenderer's.
  Image image(bool native = false);
  // int16 streams: the a-priori bound on ‖image − float32 image‖₂ of the current level
  // from the scales received (wire-format comment); 0 for float32.
  double int16_error_bound() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One level as a client receives it.
struct FWVR_API StreamLevel {
  int level = 0;
  Image image;
  double ms_since_request = 0;   // when its chunk had arrived (before reconstruction)
  double reconstruct_ms = 0;     // FWR + inverse FFT on the client
  std::size_t bytes_so_far = 0;  // frame bytes (prefixes included) since the request, up to this level's chunk
  std::size_t chunk_bytes = 0;   // this level's chunk message
};

// "host:port" → (host, port); Error(Usage) naming the text otherwise.
FWVR_API std::pair<std::string, int> parse_host_port(const std::string& text);

// A blocking client over TCP (fwvr::net underneath).
class FWVR_API StreamClient {
 public:
  // Error(Other) naming host:port when the server is unreachable.
  StreamClient(const std::string& host, int port, double connect_timeout_s = 5);
  ~StreamClient();
  StreamClient(const StreamClient&) = delete;
  StreamClient& operator=(const StreamClient&) = delete;

  void send(const stream::Request& request);
  // Receives the answer to the last request sent (older streams are skipped), reconstructs
  // each level as it arrives and calls on_level; returns the header. Error(Data) for a bad
  // stream or an Error message from the server, Error(Other) on a timeout (no frame for
  // timeout_s) or a closed connection.
  stream::StreamHeader receive(Device& device, const std::function<void(const StreamLevel&)>& on_level,
                               double timeout_s = 30, bool native = false, FftBackend fft = FftBackend::automatic);
  // send() + receive().
  stream::StreamHeader fetch(const stream::Request& request, Device& device,
                             const std::function<void(const StreamLevel&)>& on_level, double timeout_s = 30,
                             bool native = false, FftBackend fft = FftBackend::automatic);
  std::size_t bytes_received() const;
  // The raw messages of the last receive() (header … End), e.g. to record the stream.
  const std::vector<stream::Bytes>& last_messages() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct FWVR_API StreamServerOptions {
  std::string bind = "127.0.0.1";
  int port = 0;               // 0 = ephemeral
  double bandwidth_mbit = 0;  // link model per connection (0 = unlimited)
  double latency_ms = 0;
  int max_clients = 16;
  double idle_timeout_s = 60;
  double stall_timeout_s = 10;
  std::size_t max_queued_bytes = 256u << 20;
  // A chunk is produced only while the connection's queue holds less than this, so a new
  // request (which clears the queue) also saves the work of the chunks not yet made. It
  // must cover bandwidth × (latency + idle period), or the link idles between chunks (the
  // link model delays each frame by the latency from when it is queued): 1 MB is 0.8 s at
  // 10 Mbit/s.
  std::size_t low_watermark_bytes = 1u << 20;
  int quant_block = stream::kDefaultQuantBlock;  // int16 payloads: B × B bins per scale (0: per row)
  ImageGeometry geometry;                        // the default image (width 0: the renderer's)
  int max_image_side = 2048;                     // larger requested images are refused (their D^1
                                                 // chunk must fit the client's 64 MB frame limit)
  std::function<void(const std::string&)> log;   // one line per event; default: stderr
};

// The serving loop: a FrameServer answering requests with StreamSource jobs, one job per
// connection (a new request cancels the queued frames and the rest of the old job).
class FWVR_API StreamServer {
 public:
  StreamServer(FwvrRenderer& renderer, ViewStack* stack, const StreamServerOptions& options);
  ~StreamServer();
  int port() const;
  void run();   // until stop()
  void stop();  // thread-safe and async-signal-safe
  std::size_t connections() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fwvr
