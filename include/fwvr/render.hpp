#pragma once
// Fourier volume rendering (Algorithm 1): a plan in the FFTW/FINUFFT sense.
//   auto device = fwvr::Device::open();
//   fwvr::FvrRenderer fvr(device, volume, {});          // pads, deapodises, 3-D FFT, uploads
//   fwvr::Image img = fvr.render(fwvr::View::degrees(90, 0), fvr.default_geometry());
#include <array>
#include <cstddef>
#include <memory>
#include <string>

#include "fwvr/device.hpp"
#include "fwvr/image.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

// Spectrum interpolation kernels. es4/es6/es8: exponential of semicircle of width 4/6/8.
enum class Interp { nearest, trilinear, keys, bspline3, es4, es6, es8 };
Interp parse_interp(const std::string& name);  // Error(Usage) on unknown names
std::string interp_name(Interp interp);
int interp_width(Interp interp);

enum class FftBackend { automatic, clfft, fftw };
FftBackend parse_fft_backend(const std::string& name);
std::string fft_backend_name(FftBackend backend);

struct SpectrumOptions {
  double pad = 0.2;           // zero-padding fraction per axis (paper: 0.2)
  Interp interp = Interp::es4;
  bool deapodize = true;      // divide the volume by the kernel's per-axis transform
  bool prefilter = true;      // B-spline only: interpolating (prefiltered) spline; no effect once deapodised
};

struct SpectrumGeometry {
  std::array<std::size_t, 3> dims{};     // volume N per axis
  std::array<std::size_t, 3> padded{};   // padded FFT size P per axis (even, 2·3·5·7-smooth)
  std::array<double, 3> spacing{};
  std::array<std::size_t, 3> stored{};   // stored half-spectrum with halo (x, y, z)
  int halo = 0;
  double es_beta = 0;                    // β of the ES kernel, from the oversampling
  std::size_t device_bytes() const { return stored[0] * stored[1] * stored[2] * 8; }
};

struct PreprocessTimes {
  double weight_pad_ms = 0, fft3d_ms = 0, halo_ms = 0, upload_ms = 0, total_ms = 0;
};

struct FrameTimes {
  double tables_ms = 0, slice_ms = 0, ifft_ms = 0, crop_ms = 0, total_ms = 0;
};

struct RenderPlanInfo {
  int fft_size = 0;  // M: the slice grid is (M/2+1) × M half-plane, image period M·Δ
  double frequency_step = 0;  // δω in cycles per world unit
};

namespace detail { class FvrImpl; }

class FvrRenderer {
 public:
  FvrRenderer(Device& device, const Volume& volume, const SpectrumOptions& options = {},
              FftBackend fft = FftBackend::automatic);
  ~FvrRenderer();
  FvrRenderer(FvrRenderer&&) noexcept;
  FvrRenderer& operator=(FvrRenderer&&) noexcept;

  // W = H = ⌈|(Nx sx, Ny sy, Nz sz)| / Δ⌉, Δ = smallest spacing: no view is clipped.
  ImageGeometry default_geometry() const;
  // Renders the line-integral image of one view. `times` (optional) gets per-stage ms.
  Image render(const View& view, const ImageGeometry& geometry, FrameTimes* times = nullptr);

  const SpectrumGeometry& spectrum() const;
  const PreprocessTimes& preprocess_times() const;
  const SpectrumOptions& options() const;
  FftBackend fft_backend() const;  // the backend in use (automatic resolved)
  RenderPlanInfo plan_info(const ImageGeometry& geometry) const;

  detail::FvrImpl& internals() { return *impl_; }  // for the library's own layers (FWVR)

 private:
  std::unique_ptr<detail::FvrImpl> impl_;
};

}  // namespace fwvr
