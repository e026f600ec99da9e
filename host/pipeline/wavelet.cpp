// FourierWavelet: the device side of the Fourier-domain wavelet transform. Builds the
// per-level filter tables once (double on the host, float on the device) and enqueues
// the kernels of kernels/fourier_wavelet.cl on the device's in-order profiling queue.
#include "pipeline/wavelet.hpp"

#include <string>
#include <utility>

#include "cl/cl_error.hpp"
#include "cl/launch.hpp"
#include "fwvr/error.hpp"

namespace fwvr::detail {
namespace {

constexpr const char* kFile = "fourier_wavelet.cl";

cl_float2 f2(std::complex<double> z) { return cl_float2{{float(z.real()), float(z.imag())}}; }
cl_float4 f4(std::complex<double> a, std::complex<double> b) {
  return cl_float4{{float(a.real()), float(a.imag()), float(b.real()), float(b.imag())}};
}

template <typename T>
cl::Mem upload(DeviceState& dev, std::vector<T>& table, const char* purpose) {
  return create_buffer(dev, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, table.size() * sizeof(T), purpose, table.data());
}

// Responses of one axis on the level-0 grid ν = k/N. Level j's responses are these at
// k·2^j (eq. 10: H^j_k = H^0_{k·2^j}), so the filter is evaluated once per bin.
std::vector<WaveletResponse> axis_responses(const WaveletFilter& filter, int n) {
  std::vector<WaveletResponse> r(n);
  for (int k = 0; k < n; ++k) r[k] = filter.at(double(k) / n);
  return r;
}

struct AxisTables {
  std::vector<cl::Mem> analysis, synthesis;  // [j], j = 0..M−1, length N/2^j
  cl::Mem approx;                            // L_M on the level-0 grid (float2)
  std::vector<cl::Mem> details;              // [j], j = 1..M: (L_j, B_j) (float4)
};

AxisTables build_axis(DeviceState& dev, const WaveletFilter& filter, int n, int levels) {
  const auto resp = axis_responses(filter, n);
  AxisTables t;
  for (int j = 0; j < levels; ++j) {
    const int nj = n >> j;
    std::vector<cl_float4> ana(nj), syn(nj);
    for (int k = 0; k < nj; ++k) {
      const auto& w = resp[std::size_t(k) << j];
      ana[k] = f4(std::conj(w.ht), std::conj(w.gt));
      syn[k] = f4(w.h, w.g);
    }
    t.analysis.push_back(upload(dev, ana, "wavelet analysis filter table"));
    t.synthesis.push_back(upload(dev, syn, "wavelet synthesis filter table"));
  }
  // Combined non-pyramidal filters, products formed in double before one rounding.
  std::vector<std::complex<double>> lowpass(n, 1.0);  // L_j, advanced level by level
  t.details.resize(levels + 1);
  for (int j = 1; j <= levels; ++j) {
    std::vector<cl_float4> tab(n);
    for (int k = 0; k < n; ++k) {
      const auto& w = resp[(std::size_t(k) << (j - 1)) % std::size_t(n)];
      const auto band = lowpass[k] * w.g;  // B_j = L_{j−1}(ν) G(2^{j−1}ν)
      lowpass[k] *= w.h;                   // L_j = L_{j−1}(ν) H(2^{j−1}ν)
      tab[k] = f4(lowpass[k], band);
    }
    t.details[j] = upload(dev, tab, "wavelet combined detail filter");
  }
  std::vector<cl_float2> top(n);
  for (int k = 0; k < n; ++k) top[k] = f2(lowpass[k]);
  t.approx = upload(dev, top, "wavelet combined approximation filter");
  return t;
}

void require_size(cl_mem m, std::size_t bytes, const char* what) {
  if (!m) fail(ErrorKind::Other, std::string("internal: FourierWavelet: null buffer for ") + what);
  std::size_t size = 0;
  cl::check(clGetMemObjectInfo(m, CL_MEM_SIZE, sizeof(size), &size, nullptr), "clGetMemObjectInfo");
  if (size < bytes)
    fail(ErrorKind::Other, std::string("internal: FourierWavelet: buffer for ") + what + " holds " +
                               std::to_string(size) + " bytes, needs " + std::to_string(bytes));
}

}  // namespace

struct FourierWavelet::Impl {
  DeviceState& dev;
  WaveletFilter filter;
  int rows, cols, levels;
  AxisTables row_t, col_t;
  cl::Kernel fwd, fwr, fwr_approx, np_approx, np_details;

  Impl(DeviceState& d, const WaveletFilter& f, int r, int c, int m) : dev(d), filter(f), rows(r), cols(c), levels(m) {}

  std::size_t bytes(int j) const { return std::size_t(rows >> j) * std::size_t(cols >> j) * sizeof(cl_float2); }

  // Enqueues `k` over cols × rows work items; returns the event.
  cl::Event launch(cl_kernel k, int nrows, int ncols) {
    return enqueue_kernel(dev, k, "fourier_wavelet", {std::size_t(ncols), std::size_t(nrows)});
  }
  // Waits for the queue and sums the kernels' device times.
  static double finish(std::vector<cl::Event>& events) {
    if (events.empty()) return 0.0;
    cl_event last = events.back().get();
    cl::check(clWaitForEvents(1, &last), "clWaitForEvents(fourier_wavelet)");
    double ms = 0;
    for (auto& e : events) ms += event_ms(e.get());
    return ms;
  }
};

FourierWavelet::FourierWavelet(DeviceState& device, const WaveletFilter& filter, int rows, int cols, int levels) {
  if (levels < 1 || levels > 16)
    fail(ErrorKind::Usage, "wavelet levels " + std::to_string(levels) + ": must be in 1..16");
  const int unit = 1 << levels;
  if (rows <= 0 || cols <= 0 || rows % unit || cols % unit)
    fail(ErrorKind::Usage, "wavelet transform of " + std::to_string(rows) + "x" + std::to_string(cols) + " with " +
                               std::to_string(levels) + " levels: both sizes must be positive multiples of " +
                               std::to_string(unit));
  impl_ = std::make_unique<Impl>(device, filter, rows, cols, levels);
  impl_->row_t = build_axis(device, filter, rows, levels);
  impl_->col_t = build_axis(device, filter, cols, levels);
  impl_->fwd = device.kernel(kFile, "", "fwd_level");
  impl_->fwr = device.kernel(kFile, "", "fwr_level");
  impl_->fwr_approx = device.kernel(kFile, "", "fwr_level_approx");
  impl_->np_approx = device.kernel(kFile, "", "np_approx");
  impl_->np_details = device.kernel(kFile, "", "np_details");
}

FourierWavelet::~FourierWavelet() = default;
FourierWavelet::FourierWavelet(FourierWavelet&&) noexcept = default;
FourierWavelet& FourierWavelet::operator=(FourierWavelet&&) noexcept = default;

int FourierWavelet::rows(int level) const { return impl_->rows >> level; }
int FourierWavelet::cols(int level) const { return impl_->cols >> level; }
int FourierWavelet::levels() const { return impl_->levels; }

FourierWavelet::Pyramid FourierWavelet::allocate_pyramid(cl_mem_flags flags) const {
  Pyramid p;
  p.approx.resize(impl_->levels + 1);
  p.detail.resize(impl_->levels + 1);
  for (int j = 1; j <= impl_->levels; ++j) {
    p.approx[j] = create_buffer(impl_->dev, flags, impl_->bytes(j), "wavelet approximation coefficients");
    for (auto& d : p.detail[j]) d = create_buffer(impl_->dev, flags, impl_->bytes(j), "wavelet detail coefficients");
  }
  return p;
}

double FourierWavelet::analyze(cl_mem c0, Pyramid& pyramid) {
  auto& im = *impl_;
  if (int(pyramid.approx.size()) < im.levels + 1 || int(pyramid.detail.size()) < im.levels + 1)
    fail(ErrorKind::Other, "internal: FourierWavelet::analyze: pyramid has fewer levels than the transform");
  require_size(c0, im.bytes(0), "C^0");
  std::vector<cl::Event> events;
  for (int j = 0; j < im.levels; ++j) {
    cl_mem in = j == 0 ? c0 : pyramid.approx[j].get();
    cl_mem out = pyramid.approx[j + 1].get();
    require_size(out, im.bytes(j + 1), "C^{j+1}");
    for (auto& d : pyramid.detail[j + 1]) require_size(d.get(), im.bytes(j + 1), "D^{j+1}");
    const cl_int r = rows(j), c = cols(j);
    set_args(im.fwd.get(), in, r, c, im.row_t.analysis[j].get(), im.col_t.analysis[j].get(), out,
             pyramid.detail[j + 1][0].get(), pyramid.detail[j + 1][1].get(), pyramid.detail[j + 1][2].get());
    events.push_back(im.launch(im.fwd.get(), r / 2, c / 2));
  }
  return Impl::finish(events);
}

double FourierWavelet::synthesize(int j, cl_mem c_next, const std::array<cl_mem, 3>* details, cl_mem c_out) {
  auto& im = *impl_;
  if (j < 0 || j >= im.levels)
    fail(ErrorKind::Other, "internal: FourierWavelet::synthesize: level " + std::to_string(j) + " not in 0.." +
                               std::to_string(im.levels - 1));
  require_size(c_next, im.bytes(j + 1), "C^{j+1}");
  require_size(c_out, im.bytes(j), "C^j");
  const cl_int r = rows(j), c = cols(j);
  std::vector<cl::Event> events;
  if (details) {
    for (cl_mem d : *details) require_size(d, im.bytes(j + 1), "D^{j+1}");
    set_args(im.fwr.get(), c_next, (*details)[0], (*details)[1], (*details)[2], r, c, im.row_t.synthesis[j].get(),
             im.col_t.synthesis[j].get(), c_out);
    events.push_back(im.launch(im.fwr.get(), r, c));
  } else {
    set_args(im.fwr_approx.get(), c_next, r, c, im.row_t.synthesis[j].get(), im.col_t.synthesis[j].get(), c_out);
    events.push_back(im.launch(im.fwr_approx.get(), r, c));
  }
  return Impl::finish(events);
}

double FourierWavelet::add_approximation(cl_mem c_top, cl_mem c0_accum) {
  auto& im = *impl_;
  require_size(c_top, im.bytes(im.levels), "C^M");
  require_size(c0_accum, im.bytes(0), "C^0 accumulator");
  const cl_int tr = rows(im.levels), tc = cols(im.levels), r = im.rows, c = im.cols;
  set_args(im.np_approx.get(), c_top, tr, tc, r, c, im.row_t.approx.get(), im.col_t.approx.get(), c0_accum);
  std::vector<cl::Event> events;
  events.push_back(im.launch(im.np_approx.get(), r, c));
  return Impl::finish(events);
}

double FourierWavelet::add_details(int j, const std::array<cl_mem, 3>& details, cl_mem c0_accum) {
  auto& im = *impl_;
  if (j < 1 || j > im.levels)
    fail(ErrorKind::Other, "internal: FourierWavelet::add_details: level " + std::to_string(j) + " not in 1.." +
                               std::to_string(im.levels));
  for (cl_mem d : details) require_size(d, im.bytes(j), "D^j");
  require_size(c0_accum, im.bytes(0), "C^0 accumulator");
  const cl_int lr = rows(j), lc = cols(j), r = im.rows, c = im.cols;
  set_args(im.np_details.get(), details[0], details[1], details[2], lr, lc, r, c, im.row_t.details[j].get(),
           im.col_t.details[j].get(), c0_accum);
  std::vector<cl::Event> events;
  events.push_back(im.launch(im.np_details.get(), r, c));
  return Impl::finish(events);
}

}  // namespace fwvr::detail
