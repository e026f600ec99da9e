#pragma once
// Fourier-wavelet volume rendering (Algorithm 2) with progressive refinement.
//   fwvr::FwvrRenderer r(device, volume, {}, {"bspline4", 3});
//   r.start(view, r.default_geometry());    // slice + Fourier-wavelet decomposition (FWD)
//   Image coarse = r.image(3);              // approximation from C^3 alone
//   Image sharper = r.image(2);             // + details of level 3, reusing the level-3 work
//   Image exact = r.image(0);               // = the FVR image
#include <memory>
#include <string>

#include "fwvr/export.hpp"
#include "fwvr/render.hpp"

namespace fwvr {

struct FWVR_API WaveletOptions {
  std::string wavelet =
      "bspline4";          // DESIGN.md names: haar, bspline1..4, ortho-spline1..4, bior2.2, bior4.4, db2..db10
  int levels = 0;          // M; 0 = from the data size as the paper does (2 for 128³, 3 for 256³)
  bool pyramidal = false;  // reconstruct level by level (eq. 12) instead of the non-pyramidal combined filters
};

// M the paper would pick for a volume: log2(largest dimension) − 5, at least 1.
FWVR_API int default_levels(const Volume& volume);

struct FWVR_API WaveletTimes {
  double slice_ms = 0;   // slice extraction (device)
  double expand_ms = 0;  // half-plane → full plane (device)
  double fwd_ms = 0;     // Fourier-wavelet decomposition, all levels (device)
  double fwr_ms = 0;     // reconstruction for the image just returned (device)
  double ifft_ms = 0;    // inverse 2-D FFT + crop of the image just returned
  double total_ms = 0;   // wall time of the call
};
FWVR_API StageTimes stage_times(const WaveletTimes& t);

class FwvrRenderer;
namespace detail {
class FwvrImpl;
FwvrImpl& impl_of(FwvrRenderer& renderer);  // the library's own access (hidden symbol)
}  // namespace detail

class FWVR_API FwvrRenderer {
 public:
  FwvrRenderer(Device& device, const Volume& volume, const SpectrumOptions& spectrum = {},
               const WaveletOptions& wavelet = {}, FftBackend fft = FftBackend::automatic);
  ~FwvrRenderer();
  FwvrRenderer(FwvrRenderer&&) noexcept;
  FwvrRenderer& operator=(FwvrRenderer&&) noexcept;

  int levels() const;
  const std::string& wavelet() const;
  ImageGeometry default_geometry() const;

  // Steps 1–2 of Algorithm 2 for one view: the slice C⁰ and its decomposition into C^M
  // and D^{j,τ}, kept on the device for the image() calls that follow.
  WaveletTimes start(const View& view, const ImageGeometry& geometry);
  // The image at level K (0 ≤ K ≤ M): the partial reconstruction from C^M and the details
  // of levels K+1..M. Full size: W × H pixels at Δ, reusing the reconstruction of the
  // previous, coarser call (refinement adds one level's details per step). Native: the
  // level's own resolution, ⌈W/2^K⌉ × ⌈H/2^K⌉ pixels at 2^K·Δ (pixel (r, c) is level-0
  // pixel (2^K r, 2^K c)), values scaled so that they are line integrals and pixel sum × area is kept.
  Image image(int level, bool native = false, WaveletTimes* times = nullptr);
  // start() + image(): one call.
  Image render(const View& view, const ImageGeometry& geometry, int level, bool native = false,
               WaveletTimes* times = nullptr);

  FvrRenderer& fvr();  // the underlying FVR plan (same spectrum), e.g. to compare level 0 with FVR
  int slice_size(const ImageGeometry& geometry) const;  // M of the slice grid (a multiple of 2^(levels+1))

 private:
  friend detail::FwvrImpl& detail::impl_of(FwvrRenderer& renderer);
  std::unique_ptr<detail::FwvrImpl> impl_;
};

}  // namespace fwvr
