// Server side of the stream: a request → the header and the chunks of its view, read
// back from the FWVR pyramid (FwvrImpl::current_) or interpolated from the stack.
#include <algorithm>
#include <cmath>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/stream.hpp"
#include "render/fwvr_impl.hpp"
#include "stream/hermitian.hpp"

namespace fwvr {

using namespace stream;

namespace {

struct PendingChunk {
  ChunkKind kind;
  int level;
  std::vector<std::complex<float>> half;  // arrays × n × (n/2+1)
};

std::vector<std::complex<float>> read_plane(fwvr::detail::DeviceState& state, cl_mem buffer, int n) {
  std::vector<std::complex<float>> v(std::size_t(n) * n);
  cl::check(clEnqueueReadBuffer(state.queue.get(), buffer, CL_TRUE, 0, v.size() * sizeof(v[0]), v.data(), 0, nullptr,
                                nullptr),
            "clEnqueueReadBuffer(stream coefficients)");
  return v;
}

bool same_geometry(const ImageGeometry& a, const ImageGeometry& b) {
  return a.width == b.width && a.height == b.height && a.pixel == b.pixel;
}

}  // namespace

struct StreamSource::Job::State {
  StreamHeader header;
  std::vector<PendingChunk> chunks;
  int produced = 0;
};

StreamSource::Job::Job() = default;
StreamSource::Job::~Job() = default;
StreamSource::Job::Job(Job&&) noexcept = default;
StreamSource::Job& StreamSource::Job::operator=(Job&&) noexcept = default;
const StreamHeader& StreamSource::Job::header() const { return s_->header; }
int StreamSource::Job::produced() const { return s_ ? s_->produced : 0; }
bool StreamSource::Job::done() const { return !s_ || s_->produced >= s_->header.chunk_count + 2; }

bool StreamSource::Job::next(Bytes& message) {
  if (done()) return false;
  State& s = *s_;
  const int i = s.produced++;
  if (i == 0) {
    message = encode(s.header);
  } else if (i <= s.header.chunk_count) {
    PendingChunk& c = s.chunks[std::size_t(i - 1)];
    message = encode_chunk(s.header.id, c.kind, c.level, s.header.slice_size >> c.level, s.header.element,
                           s.header.quant_block, c.half.data());
    std::vector<std::complex<float>>().swap(c.half);  // sent: its host copy is no longer needed
  } else {
    message = encode(End{s.header.id, s.header.chunk_count});
  }
  return true;
}

struct StreamSource::Impl {
  FwvrRenderer* renderer;
  ViewStack* stack;
  int quant_block;
  ImageGeometry geometry;
  int max_side = kMaxImageSide;
};

StreamSource::StreamSource(FwvrRenderer& renderer, ViewStack* stack, int quant_block, const ImageGeometry& geometry)
    : impl_(std::make_unique<Impl>(
          Impl{&renderer, stack, quant_block, geometry.width > 0 ? geometry : renderer.default_geometry()})) {
  if (quant_block < 0 || quant_block > 4096)
    fail(ErrorKind::Usage, "stream: quantisation block " + std::to_string(quant_block) + " outside 0..4096");
  fwvr::detail::validate_geometry(impl_->geometry);
}
StreamSource::~StreamSource() = default;
StreamSource::StreamSource(StreamSource&&) noexcept = default;
StreamSource& StreamSource::operator=(StreamSource&&) noexcept = default;
ImageGeometry StreamSource::default_geometry() const { return impl_->geometry; }
void StreamSource::set_max_image_side(int pixels) { impl_->max_side = std::clamp(pixels, 1, kMaxImageSide); }

StreamSource::Job StreamSource::begin(const Request& q) {
  FwvrRenderer& r = *impl_->renderer;
  auto& impl = fwvr::detail::impl_of(r);
  auto& state = impl.state();
  // The geometry: the server's default unless the request names one (as the CLI's --pixel / --size).
  const ImageGeometry g = impl_->geometry.resized(q.pixel, q.width, q.height);
  fwvr::detail::validate_view(q.view);
  fwvr::detail::validate_geometry(g);
  if (g.width > impl_->max_side || g.height > impl_->max_side)
    fail(ErrorKind::Usage, "stream: image " + std::to_string(g.width) + "x" + std::to_string(g.height) +
                               " exceeds this server's limit of " + std::to_string(impl_->max_side) +
                               " pixels per side");

  Job job;
  job.s_ = std::make_unique<Job::State>();
  StreamHeader& h = job.s_->header;
  h.id = q.id;
  h.view = q.view;
  h.mode = q.mode;
  h.element = q.element;
  h.levels = r.levels();
  h.geometry = g;
  h.slice_size = r.slice_size(g);
  h.quant_block = q.element == Element::int16 ? impl_->quant_block : 0;
  h.chunk_count = q.mode == Mode::interactive ? 1 : h.levels + 1;
  h.wavelet = r.wavelet();
  const SpectrumGeometry& sg = r.fvr().spectrum();
  for (int a = 0; a < 3; ++a) h.box[std::size_t(a)] = double(sg.dims[std::size_t(a)]) * sg.spacing[std::size_t(a)];
  if (h.slice_size > kMaxSliceSize)
    fail(ErrorKind::Usage, "stream: the " + std::to_string(h.slice_size) +
                               "-bin slice grid exceeds the wire format's " + std::to_string(kMaxSliceSize));
  const int M = h.levels, N = h.slice_size;
  auto& chunks = job.s_->chunks;
  PendingChunk top{ChunkKind::approximation, M, {}};
  if (q.mode == Mode::interactive && impl_->stack && same_geometry(impl_->stack->info().geometry, g)) {
    // Algorithm 3: C^M interpolated from the stack, no details.
    h.source = Source::stack;
    auto c = impl_->stack->coefficients(q.view);
    stream::detail::append_half_plane(c.data(), N >> M, top.half);
    chunks.push_back(std::move(top));
    return job;
  }
  h.source = Source::direct;
  r.start(q.view, g);
  const auto& pyramid = impl.pyramid();
  // Copied to the host now: the renderer holds one view, and the next request may replace it.
  auto c = read_plane(state, pyramid.approx[std::size_t(M)].get(), N >> M);
  stream::detail::append_half_plane(c.data(), N >> M, top.half);
  chunks.push_back(std::move(top));
  if (q.mode == Mode::at_rest)
    for (int j = M; j >= 1; --j) {
      PendingChunk d{ChunkKind::details, j, {}};
      for (int tau = 0; tau < 3; ++tau) {
        auto plane = read_plane(state, pyramid.detail[std::size_t(j)][std::size_t(tau)].get(), N >> j);
        stream::detail::append_half_plane(plane.data(), N >> j, d.half);
      }
      chunks.push_back(std::move(d));
    }
  return job;
}

std::vector<Bytes> StreamSource::answer(const Request& q) {
  Job job = begin(q);
  std::vector<Bytes> out;
  Bytes m;
  while (job.next(m)) out.push_back(std::move(m));
  return out;
}

}  // namespace fwvr
