// fwvr/experimental/slice_stage.hpp on the library's internals. This file is the only
// place outside the pipeline that sees the spectrum, the slice extractor and the device
// state; the benchmarks reach them through the header above.
#include "fwvr/experimental/slice_stage.hpp"

#include <chrono>
#include <cmath>

#include "cl/cl_error.hpp"
#include "cl/device_state.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::experimental {

struct SliceStage::Impl {
  detail::DeviceState& state;
  detail::DeviceSpectrum spectrum;
  detail::SliceExtractor extractor;
  cl::Mem out;
  std::size_t out_points = 0;
  void* mapped = nullptr;         // the spectrum, mapped for reading by the reference loop
  void* mapped_scales = nullptr;  // int16: the block scales
  std::vector<std::complex<float>> reference;

  Impl(Device& device, const Volume& volume, const SpectrumOptions& options)
      : state(detail::state_of(device)),
        spectrum(detail::build_device_spectrum(state, volume, options)),
        extractor(state, spectrum) {}
  ~Impl() {
    if (mapped) clEnqueueUnmapMemObject(state.queue.get(), spectrum.buffer.get(), mapped, 0, nullptr, nullptr);
    if (mapped_scales)
      clEnqueueUnmapMemObject(state.queue.get(), spectrum.scales.get(), mapped_scales, 0, nullptr, nullptr);
    clFinish(state.queue.get());
  }

  detail::SliceGrid grid(const ImageGeometry& image) const {
    return {detail::slice_grid_size(spectrum.geometry, image), image};
  }
  // The output buffer for a grid (re-created when the size changes).
  cl_mem output(const detail::SliceGrid& g) {
    const std::size_t points = std::size_t(g.size / 2 + 1) * std::size_t(g.size);
    if (points != out_points) {
      out = detail::create_buffer(state, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, points * sizeof(cl_float2),
                                  "experimental slice");
      out_points = points;
    }
    return out.get();
  }
  // Mapped once and kept mapped (legal while kernels only read it): a map per view would
  // wake the runtime's worker threads right before the timed loop.
  void* map(cl_mem buffer, std::size_t bytes) {
    cl_int err = CL_SUCCESS;
    void* p = clEnqueueMapBuffer(state.queue.get(), buffer, CL_TRUE, CL_MAP_READ, 0, bytes, 0, nullptr, nullptr, &err);
    cl::check(err, "clEnqueueMapBuffer(experimental slice stage)");
    return p;
  }
};

SliceStage::SliceStage(Device& device, const Volume& volume, const SpectrumOptions& options)
    : impl_(std::make_unique<Impl>(device, volume, options)) {}
SliceStage::~SliceStage() = default;
SliceStage::SliceStage(SliceStage&&) noexcept = default;
SliceStage& SliceStage::operator=(SliceStage&&) noexcept = default;

const SpectrumGeometry& SliceStage::geometry() const { return impl_->spectrum.geometry; }
const PreprocessTimes& SliceStage::preprocess_times() const { return impl_->spectrum.times; }
int SliceStage::taps() const {
  return impl_->spectrum.kernel.width * impl_->spectrum.kernel.width * impl_->spectrum.kernel.width;
}
int SliceStage::slice_size(const ImageGeometry& image) const { return impl_->grid(image).size; }

double SliceStage::run_device(const View& view, const ImageGeometry& image) {
  auto g = impl_->grid(image);
  return impl_->extractor.extract(view, g, impl_->output(g));
}

std::vector<std::complex<float>> SliceStage::device_slice() const {
  std::vector<std::complex<float>> host(impl_->out_points);
  if (host.empty()) return host;
  cl::check(clEnqueueReadBuffer(impl_->state.queue.get(), impl_->out.get(), CL_TRUE, 0, host.size() * sizeof(cl_float2),
                                host.data(), 0, nullptr, nullptr),
            "clEnqueueReadBuffer(experimental slice)");
  return host;
}

double SliceStage::run_reference(const View& view, const ImageGeometry& image) {
  Impl& s = *impl_;
  const auto& g = s.spectrum.geometry;
  if (!s.mapped) {
    s.mapped = s.map(s.spectrum.buffer.get(), g.spectrum_bytes());
    if (g.precision == Precision::int16) s.mapped_scales = s.map(s.spectrum.scales.get(), g.scale_bytes());
  }
  auto grid = s.grid(image);
  auto tables = detail::make_slice_tables(g, view, grid);
  s.reference.resize(std::size_t(grid.size / 2 + 1) * std::size_t(grid.size));
  auto t0 = std::chrono::steady_clock::now();
  if (g.precision == Precision::int16)
    detail::extract_slice_host(static_cast<const std::int16_t*>(s.mapped), static_cast<const float*>(s.mapped_scales),
                               g, s.spectrum.kernel, tables, grid.size, s.reference.data());
  else
    detail::extract_slice_host(static_cast<const std::complex<float>*>(s.mapped), g, s.spectrum.kernel, tables,
                               grid.size, s.reference.data());
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

const std::vector<std::complex<float>>& SliceStage::reference_slice() const { return impl_->reference; }

SpectrumSamples SliceStage::spectrum_samples(const View& view, const ImageGeometry& image) {
  run_device(view, image);
  const std::vector<std::complex<float>> slice = device_slice();
  const auto& g = impl_->spectrum.geometry;
  const auto grid = impl_->grid(image);
  const auto t = detail::make_slice_tables(g, view, grid);
  const int M = grid.size, mh = M / 2 + 1;
  const Vec3 u = view.u(), v = view.v();
  SpectrumSamples out;
  for (int n = 0; n < M; ++n) {
    if (n == M / 2) continue;
    const int ns = n < M / 2 ? n : n - M;
    for (int m = 0; m < M / 2; ++m) {
      std::array<double, 3> w{};
      bool in_band = true;
      for (int a = 0; a < 3; ++a) {
        w[a] = grid.step() * (m * u[a] + ns * v[a]);
        in_band = in_band && std::fabs(w[a] * g.spacing[a]) < 0.5 - 1e-6;
      }
      if (!in_band) continue;
      const auto& pc = t.col_phase[std::size_t(m + M / 2)];
      const auto& pr = t.row_phase[std::size_t(ns + M / 2)];
      const std::complex<double> phase =
          std::complex<double>(pc.s[0], pc.s[1]) * std::complex<double>(pr.s[0], pr.s[1]);
      out.values.emplace_back(std::complex<double>(slice[std::size_t(n) * std::size_t(mh) + std::size_t(m)]) / phase);
      out.omega.push_back(w);
    }
  }
  return out;
}

}  // namespace fwvr::experimental
