// fwvr::Projector: FVR's forward images and their exact transpose, for one plan.
#include "fwvr/projector.hpp"

#include <chrono>
#include <complex>
#include <cstring>

#include "cl/cl_error.hpp"
#include "fwvr/accuracy.hpp"
#include "fwvr/error.hpp"
#include "pipeline/slice_spread.hpp"
#include "pipeline/spectrum_adjoint.hpp"
#include "render/fvr_impl.hpp"
#include "render/shadow_mask.hpp"

namespace fwvr {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// What the pair transposes: the options linear in the volume and whole on this device.
const SpectrumOptions& checked(const SpectrumOptions& o) {
  if (o.precision != Precision::float32)
    fail(ErrorKind::Usage,
         "Projector: precision int16 is not linear in the volume (its quantisation has no "
         "transpose); use float32");
  if (o.crop)
    fail(ErrorKind::Usage,
         "Projector: crop finds its box from the voxels, so it is not one linear map; "
         "leave it off");
  if (o.taper_planes != 0) fail(ErrorKind::Usage, "Projector: taper_planes is not supported; leave it 0");
  if (o.partition) fail(ErrorKind::Usage, "Projector: a partitioned spectrum is not supported");
  if (!o.known_views.empty()) fail(ErrorKind::Usage, "Projector: known_views is not supported (give the views)");
  return o;
}

std::vector<View> checked_views(std::vector<View> views) {
  for (const View& v : views) detail::validate_view(v);
  return views;
}
const ImageGeometry& checked_image(const ImageGeometry& image) {
  detail::validate_geometry(image);
  return image;
}

Volume zero_grid(const Volume& grid) {
  Volume v;
  v.dims = grid.dims;
  v.spacing = grid.spacing;
  v.has_transform = grid.has_transform;
  v.origin = grid.origin;
  v.direction = grid.direction;
  v.source = grid.source.empty() ? "projector grid" : grid.source;
  if (v.count() == 0) fail(ErrorKind::Usage, "Projector: the grid has no voxels (dims 0)");
  v.voxels.assign(v.count(), 0.0f);
  return v;
}
}  // namespace

struct Projector::Impl {
  Impl(Device& device, const Volume& grid, std::vector<View> views_in, const ImageGeometry& image_in,
       const SpectrumOptions& options)
      : views(checked_views(std::move(views_in))),
        image(checked_image(image_in)),
        volume(zero_grid(grid)),
        renderer(device, volume, resolve_spectrum_options(volume, checked(options), device.info()),
                 FftBackend::automatic),
        fvr(detail::impl_of(renderer)),
        spreader(fvr.state_, fvr.spectrum_),
        spectrum_adjoint(fvr.spectrum_.geometry, fvr.spectrum_.kernel, detail::kernel_options(fvr.options_)) {
    volume.voxels.clear();
    volume.voxels.shrink_to_fit();
    const std::size_t bins = fvr.spectrum_.geometry.bins();
    acc = detail::create_buffer(fvr.state_, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, bins * sizeof(cl_float2),
                                "adjoint accumulator");
  }

  void set_volume(const float* x) {
    const auto t0 = Clock::now();
    volume.external = x;
    try {
      detail::rebuild_device_spectrum(fvr.state_, fvr.spectrum_, volume, fvr.options_);
    } catch (...) {
      volume.external = nullptr;
      throw;
    }
    volume.external = nullptr;
    times.spectrum_ms = ms_since(t0);
  }

  void project(const std::vector<View>& v, float* out) {
    const auto t0 = Clock::now();
    renderer.render_many(v, image, out);
    times.render_ms = ms_since(t0);
  }

  void backproject(const std::vector<View>& v, const float* images, float* x) {
    if (!images || !x) fail(ErrorKind::Usage, "Projector: null image or volume pointer");
    for (std::size_t i = 0; i < v.size(); ++i) detail::validate_view(v[i]);
    const auto t0 = Clock::now();
    times.image_ms = times.spread_ms = 0;
    const SpectrumGeometry& sg = fvr.spectrum_.geometry;
    const std::size_t bins = sg.bins();
    cl_command_queue q = fvr.state_.queue.get();
    const cl_float2 zero{{0.0f, 0.0f}};
    cl::check(clEnqueueFillBuffer(q, acc.get(), &zero, sizeof zero, 0, bins * sizeof(cl_float2), 0, nullptr, nullptr),
              "clEnqueueFillBuffer(adjoint accumulator)");
    const detail::SliceGrid grid = fvr.grid(image);
    const std::size_t pixels = std::size_t(image.width) * std::size_t(image.height);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const View index = fvr.index_frame(v[i]);
      const auto t1 = Clock::now();
      slice_adjoint(index, images + i * pixels, grid);
      times.image_ms += ms_since(t1);
      times.spread_ms += spreader.spread(index, grid, slice.data(), acc.get());
    }
    const auto t2 = Clock::now();
    cl_int err = CL_SUCCESS;
    void* mapped =
        clEnqueueMapBuffer(q, acc.get(), CL_TRUE, CL_MAP_READ, 0, bins * sizeof(cl_float2), 0, nullptr, nullptr, &err);
    cl::check(err, "clEnqueueMapBuffer(adjoint accumulator)");
    try {
      spectrum_adjoint.apply(static_cast<const std::complex<float>*>(mapped), x);
    } catch (...) {
      clEnqueueUnmapMemObject(q, acc.get(), mapped, 0, nullptr, nullptr);
      throw;
    }
    cl::check(clEnqueueUnmapMemObject(q, acc.get(), mapped, 0, nullptr, nullptr), "clEnqueueUnmapMemObject(acc)");
    cl::check(clFinish(q), "clFinish(adjoint)");
    times.volume_ms = ms_since(t2);
    times.total_ms = ms_since(t0);
  }

  // The view's slice adjoint of the image at `image`: the mask's and crop's transposes and the
  // c_m-weighted r2c, into `slice`.
  void slice_adjoint(const View& index, const float* image_values, const detail::SliceGrid& grid) {
    const SpectrumGeometry& sg = fvr.spectrum_.geometry;
    const int M = grid.size;
    if (!image_adjoint || image_adjoint_size != M) {
      image_adjoint = std::make_unique<detail::SliceImageAdjoint>(M);
      image_adjoint_size = M;
    }
    const std::size_t pixels = std::size_t(image.width) * std::size_t(image.height);
    masked.resize(pixels);
    slice.resize(std::size_t(M / 2 + 1) * std::size_t(M));
    std::memcpy(masked.data(), image_values, pixels * sizeof(float));
    // The mask is a 0/1 diagonal: its own transpose.
    if (fvr.options_.mask_shadow) detail::zero_outside_shadow(masked.data(), image, index, sg.dims, sg.spacing);
    image_adjoint->apply(masked.data(), image.width, image.height, slice.data());
  }

  void pose_vjp(const std::vector<View>& v, const float* cotangents, double* out) {
    if (!cotangents || !out) fail(ErrorKind::Usage, "Projector::pose_vjp: null image or output pointer");
    for (std::size_t i = 0; i < v.size(); ++i) detail::validate_view(v[i]);
    const auto t0 = Clock::now();
    const SpectrumGeometry& sg = fvr.spectrum_.geometry;
    const detail::SliceGrid grid = fvr.grid(image);
    const std::size_t pixels = std::size_t(image.width) * std::size_t(image.height);
    const double dw = grid.step();
    auto cross = [](const Vec3& a, const Vec3& b) {
      return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    };
    for (std::size_t i = 0; i < v.size(); ++i) {
      const View index = fvr.index_frame(v[i]);
      slice_adjoint(index, cotangents + i * pixels, grid);
      const std::array<double, 8> s = spreader.pose_sums(index, grid, slice.data());
      const Vec3 u = v[i].u(), w = v[i].v(), e = index.centre();
      for (int j = 0; j < 3; ++j) {
        Vec3 axis{0, 0, 0};
        axis[j] = 1;
        // ∂u'/∂ω_j, ∂v'/∂ω_j in the index frame (Dᵀ applied as index_frame applies it to a
        // basis); the phases' ∂cu, ∂cv; the positions' ∂k.
        View derivative;
        derivative.basis = ViewBasis{cross(axis, v[i].direction()), cross(axis, u), cross(axis, w)};
        const View d_index = fvr.index_frame(derivative);
        const Vec3 du = d_index.basis->u, dv = d_index.basis->v;
        double dcu = 0, dcv = 0, dk = 0;
        for (int a = 0; a < 3; ++a) {
          dcu += du[a] * (sg.box_centre[a] - e[a]);
          dcv += dv[a] * (sg.box_centre[a] - e[a]);
          const double bins = dw * double(sg.padded[a]) * sg.spacing[a];
          dk += bins * (s[std::size_t(2 + 2 * a)] * du[a] + s[std::size_t(3 + 2 * a)] * dv[a]);
        }
        out[6 * i + std::size_t(j)] = s[0] * dcu + s[1] * dcv + dk;
        // The isocentre: cu = u'·(c − e'), e' = Dᵀ(iso − centre), so ∂cu/∂t_j = −u_j (world).
        out[6 * i + 3 + std::size_t(j)] = -(s[0] * u[j] + s[1] * w[j]);
      }
    }
    times.pose_ms = ms_since(t0);
  }

  std::vector<View> views;
  ImageGeometry image;
  Volume volume;  // the grid: dims, spacing, transform; voxels only while a spectrum is built
  FvrRenderer renderer;
  detail::FvrImpl& fvr;
  detail::SliceSpreader spreader;
  detail::SpectrumAdjoint spectrum_adjoint;
  cl::Mem acc;
  std::unique_ptr<detail::SliceImageAdjoint> image_adjoint;
  int image_adjoint_size = 0;
  std::vector<float> masked;
  std::vector<std::complex<float>> slice;
  ProjectorTimes times;
};

Projector::Projector(Device& device, const Volume& grid, std::vector<View> views, const ImageGeometry& image,
                     const SpectrumOptions& options)
    : impl_(std::make_unique<Impl>(device, grid, std::move(views), image, options)) {}
Projector::~Projector() = default;
Projector::Projector(Projector&&) noexcept = default;
Projector& Projector::operator=(Projector&&) noexcept = default;

std::size_t Projector::volume_values() const { return impl_->volume.count(); }
std::size_t Projector::image_values() const {
  return impl_->views.size() * std::size_t(impl_->image.width) * std::size_t(impl_->image.height);
}
const std::vector<View>& Projector::views() const { return impl_->views; }
const ImageGeometry& Projector::image() const { return impl_->image; }

void Projector::forward(const float* volume, float* images) {
  if (!volume || !images) fail(ErrorKind::Usage, "Projector::forward: null volume or image pointer");
  const auto t0 = Clock::now();
  impl_->set_volume(volume);
  impl_->project(impl_->views, images);
  impl_->times.image_ms = impl_->times.spread_ms = impl_->times.volume_ms = 0;
  impl_->times.total_ms = ms_since(t0);
}
void Projector::adjoint(const float* images, float* volume) {
  impl_->times.spectrum_ms = impl_->times.render_ms = 0;
  impl_->backproject(impl_->views, images, volume);
}
void Projector::set_volume(const float* volume) {
  if (!volume) fail(ErrorKind::Usage, "Projector::set_volume: null volume pointer");
  impl_->set_volume(volume);
}
void Projector::project(const std::vector<View>& views, float* images) {
  if (!images) fail(ErrorKind::Usage, "Projector::project: null image pointer");
  impl_->project(views, images);
}
void Projector::backproject_many(const std::vector<View>& views, const float* images, float* volume) {
  impl_->backproject(views, images, volume);
}
const SpectrumGeometry& Projector::spectrum() const { return impl_->fvr.spectrum_.geometry; }
const SpectrumOptions& Projector::options() const { return impl_->fvr.options_; }
SpectrumKernel Projector::kernel() const { return impl_->fvr.spectrum_.kernel.kernel; }
void Projector::pose_vjp(const std::vector<View>& views, const float* cotangents, double* out) {
  impl_->pose_vjp(views, cotangents, out);
}
const ProjectorTimes& Projector::last_times() const { return impl_->times; }

}  // namespace fwvr
