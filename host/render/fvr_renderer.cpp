#include <chrono>
#include <cmath>
#include <algorithm>
#include <map>

#include "fwvr/error.hpp"
#include "fwvr/render.hpp"
#include "render/fvr_impl.hpp"

namespace fwvr {
namespace detail {

using Clock = std::chrono::steady_clock;

void validate_geometry(const ImageGeometry& g) {
  if (g.width < 1 || g.height < 1 || g.width > 16384 || g.height > 16384)
    fail(ErrorKind::Usage, "--size " + std::to_string(g.width) + "x" + std::to_string(g.height) + ": each side must be 1..16384");
  if (!(g.pixel > 0.0) || !std::isfinite(g.pixel)) fail(ErrorKind::Usage, "--pixel " + std::to_string(g.pixel) + ": must be a positive number");
}

void validate_view(const View& v) {
  constexpr double kPi = 3.14159265358979323846;
  if (!std::isfinite(v.theta) || v.theta < -1e-12 || v.theta > kPi + 1e-12)
    fail(ErrorKind::Usage, "--theta " + std::to_string(v.theta * 180 / kPi) + ": must be within [0, 180] degrees");
  if (!std::isfinite(v.phi)) fail(ErrorKind::Usage, "--phi: must be a finite angle");
}

FvrImpl::FvrImpl(Device& device, const Volume& volume, const SpectrumOptions& options, FftBackend fft)
    : device_(device), state_(device.state()), options_(options),
      spectrum_(build_device_spectrum(state_, volume, options)), extractor_(state_, spectrum_),
      backend_(resolve_fft_backend(state_, fft)) {}

FvrImpl::SizeResources& FvrImpl::resources(int size) {
  auto it = sizes_.find(size);
  if (it != sizes_.end()) return it->second;
  SizeResources r;
  r.fft = make_inverse_fft(state_, backend_, size);
  r.slice = create_buffer(state_, r.fft->slice_flags(), std::size_t(size / 2 + 1) * size * sizeof(cl_float2), "slice");
  return sizes_.emplace(size, std::move(r)).first->second;
}

Image FvrImpl::render(const View& view, const ImageGeometry& geometry, FrameTimes* times) {
  validate_geometry(geometry);
  validate_view(view);
  auto t0 = Clock::now();
  FrameTimes t;
  SliceGrid g = grid(geometry);
  auto& res = resources(g.size);
  auto t1 = Clock::now();
  t.slice_ms = extractor_.extract(view, g, res.slice.get());
  t.tables_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count() - t.slice_ms;
  Image image(geometry.width, geometry.height);
  res.fft->execute(res.slice.get(), std::size_t(g.size / 2 + 1), image, t);
  t.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (times) *times = t;
  return image;
}

ImageGeometry FvrImpl::default_geometry() const { return default_image_geometry(spectrum_.geometry.dims, spectrum_.geometry.spacing); }

}  // namespace detail

ImageGeometry default_image_geometry(const std::array<std::size_t, 3>& dims, const std::array<double, 3>& spacing) {
  double pixel = std::min({spacing[0], spacing[1], spacing[2]});
  double diag2 = 0;
  for (int a = 0; a < 3; ++a) diag2 += std::pow(double(dims[a]) * spacing[a], 2);
  int side = static_cast<int>(std::ceil(std::sqrt(diag2) / pixel - 1e-9));
  return {side, side, pixel};
}

FvrRenderer::FvrRenderer(Device& device, const Volume& volume, const SpectrumOptions& options, FftBackend fft)
    : impl_(std::make_unique<detail::FvrImpl>(device, volume, options, fft)) {}
FvrRenderer::~FvrRenderer() = default;
FvrRenderer::FvrRenderer(FvrRenderer&&) noexcept = default;
FvrRenderer& FvrRenderer::operator=(FvrRenderer&&) noexcept = default;

ImageGeometry FvrRenderer::default_geometry() const { return impl_->default_geometry(); }
Image FvrRenderer::render(const View& view, const ImageGeometry& geometry, FrameTimes* times) {
  return impl_->render(view, geometry, times);
}
const SpectrumGeometry& FvrRenderer::spectrum() const { return impl_->spectrum_.geometry; }
const PreprocessTimes& FvrRenderer::preprocess_times() const { return impl_->spectrum_.times; }
const SpectrumOptions& FvrRenderer::options() const { return impl_->options_; }
FftBackend FvrRenderer::fft_backend() const { return impl_->backend_; }
RenderPlanInfo FvrRenderer::plan_info(const ImageGeometry& geometry) const {
  int m = impl_->grid(geometry).size;
  return {m, 1.0 / (m * geometry.pixel)};
}

}  // namespace fwvr
