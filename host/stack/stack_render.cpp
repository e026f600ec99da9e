// Interpolated images (Algorithm 3, per frame) and the interaction replay: frames from
// the stack while the view moves, then the exact image refined level by level at rest.
#include <algorithm>
#include <chrono>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "render/shadow_mask.hpp"
#include "stack/stack_impl.hpp"

namespace fwvr {
namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

ViewStack::ViewStack(std::unique_ptr<detail::ViewStackImpl> impl) : impl_(std::move(impl)) {}
ViewStack::ViewStack(ViewStack&&) noexcept = default;
ViewStack& ViewStack::operator=(ViewStack&&) noexcept = default;
ViewStack::~ViewStack() = default;
const StackInfo& ViewStack::info() const { return impl_->info; }

std::vector<std::complex<float>> ViewStack::coefficients(const View& view, ViewScheme scheme) {
  impl_->interpolate(view, scheme == ViewScheme::aligned ? ViewScheme::bilinear : scheme, true);
  return impl_->read(impl_->out.get(), 0);
}

std::vector<std::complex<float>> ViewStack::node(int i, int j) const {
  const auto& info = impl_->info;
  if (i < 0 || i >= info.ntheta || j < 0 || j >= info.ring_nphi[std::size_t(i)])
    fail(ErrorKind::Usage, "stack node index out of range");
  return impl_->read(impl_->stack.get(), std::size_t(info.ring_offset[std::size_t(i)] + j) * impl_->plane_bytes());
}

const std::vector<std::pair<int, int>>& ViewStack::built_nodes() const { return impl_->built; }

void ViewStack::set_node(int i, int j, const std::vector<std::complex<float>>& coefficients) {
  const auto& info = impl_->info;
  if (i < 0 || i >= info.ntheta || j < 0 || j >= info.ring_nphi[std::size_t(i)])
    fail(ErrorKind::Usage, "stack node index out of range");
  if (coefficients.size() * sizeof(cl_float2) != impl_->plane_bytes())
    fail(ErrorKind::Usage, "ViewStack::set_node: " + std::to_string(coefficients.size()) + " coefficients, expected " +
                               std::to_string(info.coef_size) + "²");
  const std::size_t offset = std::size_t(info.ring_offset[std::size_t(i)] + j) * impl_->plane_bytes();
  cl::check(clEnqueueWriteBuffer(impl_->state().queue.get(), impl_->stack.get(), CL_TRUE, offset, impl_->plane_bytes(),
                                 coefficients.data(), 0, nullptr, nullptr),
            "clEnqueueWriteBuffer(stack node)");
}

Image ViewStack::render(const View& view, bool native, ViewScheme scheme, InterpTimes* times) {
  return render(view, impl_->info.geometry, native, scheme, times);
}

Image ViewStack::render(const View& view, const ImageGeometry& geometry, bool native, ViewScheme scheme,
                        InterpTimes* times) {
  const auto& g = impl_->info.geometry;
  if (geometry.width != g.width || geometry.height != g.height || geometry.pixel != g.pixel)
    fail(ErrorKind::Usage, "interp: the image geometry " + std::to_string(geometry.width) + "x" +
                               std::to_string(geometry.height) + " at " + std::to_string(geometry.pixel) +
                               " differs from the stack's " + std::to_string(g.width) + "x" + std::to_string(g.height) +
                               " at " + std::to_string(g.pixel) + " (rebuild the stack for it)");
  const auto t0 = std::chrono::steady_clock::now();
  InterpTimes t;
  bool beyond = false;
  impl_->stored(view, beyond);
  Image out;
  if (scheme == ViewScheme::aligned) {
    out = impl_->aligned(view, native, t);
  } else {
    // Hemisphere stacks: native images beyond θ = π/2 are mirrored in the coefficient
    // domain (their pixel grid does not reflect onto itself); full-size ones in the image.
    t.interp_ms = impl_->interpolate(view, scheme, native);
    WaveletTimes w;
    out = impl_->fwvr->image_from_approximation(impl_->out.get(), g, native, &w);
    t.fwr_ms = w.fwr_ms;
    t.ifft_ms = w.ifft_ms;
  }
  detail::require_finite(out, "interpolated", view);
  if (beyond && !native)
    for (int r = 0; r < out.height; ++r)
      std::reverse(out.pixels.begin() + std::ptrdiff_t(r) * out.width,
                   out.pixels.begin() + std::ptrdiff_t(r + 1) * out.width);
  if (!native && impl_->renderer->fvr().options().mask_shadow) {
    const SpectrumGeometry& sg = impl_->renderer->fvr().spectrum();
    View in_index = view;  // the stack's views are index-frame views
    in_index.index_frame = true;
    detail::zero_outside_shadow(out, g, in_index, sg.dims, sg.spacing);
  }
  t.total_ms = ms_since(t0);
  if (times) *times = t;
  return out;
}

std::vector<OrbitFrame> replay_orbit(ViewStack& stack, FwvrRenderer& renderer, const std::vector<View>& path,
                                     bool native, ViewScheme scheme,
                                     const std::function<void(const OrbitFrame&)>& on_frame, bool keep_images) {
  if (path.empty()) fail(ErrorKind::Usage, "orbit: empty path");
  std::vector<OrbitFrame> frames;
  const int M = stack.info().levels;
  for (const View& v : path) {
    OrbitFrame f;
    f.view = v;
    f.moving = true;
    f.level = M;
    InterpTimes t;
    f.image = stack.render(v, native, scheme, &t);
    f.ms = t.total_ms;
    if (on_frame) on_frame(f);
    if (!keep_images) f.image = Image();
    frames.push_back(std::move(f));
  }
  // At rest: the exact Algorithm 2 image, refined level by level.
  const View rest = path.back();
  const auto t0 = std::chrono::steady_clock::now();
  renderer.start(rest, stack.info().geometry);
  double start_ms = ms_since(t0);
  for (int level = M; level >= 0; --level) {
    OrbitFrame f;
    f.view = rest;
    f.moving = false;
    f.level = level;
    const auto t1 = std::chrono::steady_clock::now();
    f.image = renderer.image(level, native);
    f.ms = ms_since(t1) + (level == M ? start_ms : 0.0);
    if (on_frame) on_frame(f);
    if (!keep_images) f.image = Image();
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace fwvr
