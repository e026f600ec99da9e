// Client side of the stream: the partial reconstruction of Algorithm 2 (steps 3–4) from
// chunks, on the client's own device, with exactly the operations FwvrImpl uses (the
// non-pyramidal add_approximation / add_details, then the inverse FFT), so each level's
// image equals the local FwvrRenderer::image(K).
#include <chrono>
#include <cmath>
#include <map>

#include "base/messages.hpp"
#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "fwvr/stream.hpp"
#include "pipeline/ifft.hpp"
#include "pipeline/quantise.hpp"
#include "pipeline/wavelet.hpp"
#include "render/shadow_mask.hpp"
#include "stream/hermitian.hpp"

namespace fwvr {

using namespace stream;

namespace {

// sup over ν of the largest singular value of the 1-D synthesis modulation matrix
// [[H(ν), G(ν)], [H(ν+½), G(ν+½)]] / √2: the norm of one synthesis step on ℓ² (1 for
// orthonormal wavelets, where that matrix is unitary). Sampled on 4096 frequencies.
double synthesis_norm(const fwvr::detail::WaveletFilter& filter) {
  double best = 0;
  const int samples = 4096;
  for (int i = 0; i <= samples; ++i) {
    const double nu = 0.5 * i / samples;
    auto a = filter.at(nu), b = filter.at(nu + 0.5);
    // M^H M = [[p, x], [conj x, q]]
    const double p = std::norm(a.h) + std::norm(b.h), q = std::norm(a.g) + std::norm(b.g);
    const std::complex<double> x = std::conj(a.h) * a.g + std::conj(b.h) * b.g;
    const double lambda = 0.5 * (p + q) + std::sqrt(0.25 * (p - q) * (p - q) + std::norm(x));
    best = std::max(best, std::sqrt(lambda / 2.0));
  }
  return best;
}

}  // namespace

struct StreamReconstructor::Impl {
  StreamHeader header;
  fwvr::detail::DeviceState& state;
  FftBackend backend;
  fwvr::detail::WaveletFilter filter;
  std::unique_ptr<fwvr::detail::FourierWavelet> transform;
  std::map<int, std::unique_ptr<fwvr::detail::InverseFft2d>> ffts;  // by size
  cl_mem_flags flags = CL_MEM_READ_WRITE;
  cl::Mem accum;                                  // level-0 plane of the current level (non-pyramidal)
  cl::Mem top;                                    // C^M
  std::map<int, std::array<cl::Mem, 3>> details;  // D^{j,τ} received
  int chunks = 0;
  int level = -1;
  double sum_sq_bound = 0;  // Σ of the squared int16 error bounds, each over n² (spatial units)
  double norm_r = 1;

  Impl(Device& device, const StreamHeader& h, FftBackend fft)
      : header(h), state(fwvr::detail::state_of(device)), backend(fft), filter(make_filter(h.wavelet)) {
    const int N = h.slice_size;
    transform = std::make_unique<fwvr::detail::FourierWavelet>(state, filter, N, N, h.levels);
    flags = inverse_fft(N).slice_flags();
    accum = fwvr::detail::create_buffer(state, flags, std::size_t(N) * N * sizeof(cl_float2), "stream reconstruction");
    norm_r = synthesis_norm(filter);
  }

  static fwvr::detail::WaveletFilter make_filter(const std::string& name) {
    try {
      return fwvr::detail::WaveletFilter::make(name);
    } catch (const Error&) {
      fail(ErrorKind::Data,
           "stream header: field 'wavelet' = '" + base::printable_line(name) + "' is not a wavelet this build knows");
    }
  }

  fwvr::detail::InverseFft2d& inverse_fft(int size) {
    auto& f = ffts[size];
    if (!f) f = fwvr::detail::make_inverse_fft(state, backend, size);
    return *f;
  }

  cl::Mem upload(const std::complex<float>* half, int n, const char* purpose) {
    auto full = stream::detail::full_plane(half, n);
    return fwvr::detail::create_buffer(state, flags | CL_MEM_COPY_HOST_PTR, full.size() * sizeof(cl_float2), purpose,
                                       full.data());
  }

  void add_bound(const Chunk& c) {
    if (c.element != Element::int16) return;
    // Per bin |Δre|, |Δim| ≤ 0.504 s, so |Δ|² ≤ 2 (0.504 s)²; a half-plane bin stands for
    // at most 2 bins of the full array.
    const double sum_s2 =
        stream::detail::sum_of_squared_scales(c.scales.data(), c.arrays, c.size, c.columns(), c.quant_block);
    sum_sq_bound += 2.0 * 2.0 * kInt16StepBound * kInt16StepBound * sum_s2 / (double(c.size) * c.size);
  }

  void add(const Chunk& c) {
    const int M = header.levels;
    auto bad = [&](const std::string& what) {
      fail(ErrorKind::Data, "stream chunk " + std::to_string(chunks + 1) + ": " + what);
    };
    if (c.id != header.id)
      bad("request id " + std::to_string(c.id) + " differs from the header's " + std::to_string(header.id));
    if (chunks >= header.chunk_count)
      bad("more chunks than the " + std::to_string(header.chunk_count) + " the header announced");
    // Order: C^M, then D^M, D^{M−1}, …, D^1.
    const bool want_approx = chunks == 0;
    const int want_level = want_approx ? M : M - (chunks - 1);
    if ((c.kind == ChunkKind::approximation) != want_approx || c.level != want_level)
      bad(std::string("out of order: got ") + (c.kind == ChunkKind::approximation ? "the approximation" : "details") +
          " of level " + std::to_string(c.level) + ", expected " + (want_approx ? "the approximation" : "details") +
          " of level " + std::to_string(want_level));
    if (c.size != header.slice_size >> c.level || c.values.size() != std::size_t(c.arrays) * c.size * c.columns())
      bad("size does not match the header");
    const std::size_t plane = std::size_t(c.size) * c.columns();
    if (c.kind == ChunkKind::approximation) {
      top = upload(c.values.data(), c.size, "stream C^M");
      transform->add_approximation(top.get(), accum.get());
      level = M;
    } else {
      std::array<cl::Mem, 3> d;
      for (int t = 0; t < 3; ++t)
        d[std::size_t(t)] = upload(c.values.data() + plane * std::size_t(t), c.size, "stream details");
      std::array<cl_mem, 3> raw{d[0].get(), d[1].get(), d[2].get()};
      transform->add_details(c.level, raw, accum.get());
      details[c.level] = std::move(d);
      level = c.level - 1;
    }
    add_bound(c);
    ++chunks;
  }

  // Coefficients finite on the wire (float32 near 3e38) can still overflow float32 in the
  // synthesis or the inverse FFT: such a stream is bad data, never a NaN image.
  void require_finite(const Image& out) const {
    for (float v : out.pixels)
      if (!std::isfinite(v))
        fail(ErrorKind::Data, "stream: the coefficients of level " + std::to_string(level) +
                                  " overflow float32 in the inverse transforms (the image holds non-finite values)");
  }

  Image image(bool native) {
    if (level < 0) fail(ErrorKind::Usage, "stream: image() before the first chunk");
    const auto& g = header.geometry;
    FrameTimes ft;
    if (!native || level == 0) {
      Image out(g.width, g.height);
      inverse_fft(header.slice_size).execute(accum.get(), std::size_t(header.slice_size), out, ft);
      require_finite(out);
      fwvr::detail::zero_outside_box(out, g, header.view, header.box);
      return out;
    }
    // Native: C^K by pyramidal synthesis from C^M and the details received (perfect
    // reconstruction makes it the FWD's C^K, which FwvrRenderer transforms), then the
    // inverse FFT of its own size, scaled by 2^K as FwvrImpl::image does.
    const int M = header.levels;
    cl::Mem from_owned;
    cl_mem from = top.get();
    for (int j = M - 1; j >= level; --j) {
      const int n = header.slice_size >> j;
      cl::Mem to =
          fwvr::detail::create_buffer(state, flags, std::size_t(n) * n * sizeof(cl_float2), "stream native level");
      auto& d = details.at(j + 1);
      std::array<cl_mem, 3> raw{d[0].get(), d[1].get(), d[2].get()};
      transform->synthesize(j, from, &raw, to.get());
      from_owned = std::move(to);
      from = from_owned.get();
    }
    const int scale = 1 << level, n = header.slice_size >> level;
    Image out((g.width + scale - 1) / scale, (g.height + scale - 1) / scale);
    inverse_fft(n).execute(from, std::size_t(n), out, ft);
    for (float& v : out.pixels) v *= float(scale);
    require_finite(out);
    return out;
  }

  double bound() const {
    if (header.element != Element::int16 || level < 0) return 0;
    const double n0 = header.slice_size;
    return n0 * n0 * std::pow(norm_r, 2.0 * header.levels) * std::sqrt(sum_sq_bound);
  }
};

StreamReconstructor::StreamReconstructor(Device& device, const StreamHeader& header, FftBackend fft)
    : impl_(std::make_unique<Impl>(device, header, fft)) {}
StreamReconstructor::~StreamReconstructor() = default;
StreamReconstructor::StreamReconstructor(StreamReconstructor&&) noexcept = default;
StreamReconstructor& StreamReconstructor::operator=(StreamReconstructor&&) noexcept = default;
const StreamHeader& StreamReconstructor::header() const { return impl_->header; }
void StreamReconstructor::add(const Chunk& chunk) { impl_->add(chunk); }
int StreamReconstructor::level() const { return impl_->level; }
bool StreamReconstructor::complete() const { return impl_->chunks == impl_->header.chunk_count; }
Image StreamReconstructor::image(bool native) { return impl_->image(native); }
double StreamReconstructor::int16_error_bound() const { return impl_->bound(); }

}  // namespace fwvr
