#pragma once
// A linear projector pair for reconstruction and learning: P maps a volume on a fixed grid to
// the images of a fixed set of views (the FVR images of fwvr/render.hpp, bit for bit), and Pᵀ
// is its exact transpose: the adjoint of the discrete operator as implemented, stage by stage
// (shadow mask, crop, inverse 2-D FFT, slice interpolation with its Hermitian fold and
// Nyquist copies, the halo, the 3-D FFT, padding and pre-weights), so that
// ⟨P x, y⟩ = ⟨x, Pᵀ y⟩ up to float rounding for any x and y (docs/projector.md).
//   fwvr::Projector p(device, grid, views, image);
//   p.forward(x.data(), y.data());   // (N, H, W) images of volume x
//   p.adjoint(y.data(), x.data());   // x = Pᵀ y
#include <cstddef>
#include <memory>
#include <vector>

#include "fwvr/device.hpp"
#include "fwvr/export.hpp"
#include "fwvr/render.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

struct FWVR_API ProjectorTimes {
  double spectrum_ms = 0;  // forward: the spectrum rebuilt from the volume
  double render_ms = 0;    // forward: every view's image (render_many)
  double image_ms = 0;     // adjoint: the images' 2-D transposed FFTs (host)
  double spread_ms = 0;    // adjoint: the slices spread onto the spectrum's bins (device kernel)
  double volume_ms = 0;    // adjoint: the fold, the 3-D transposed FFT and the weights (host)
  double pose_ms = 0;      // pose_vjp: the cotangents' 2-D FFTs and the pose sums
  double total_ms = 0;
};

class FWVR_API Projector {
 public:
  // `grid`: the volume's dims, spacing and transform (its voxels are not read). `views` are
  // world views as for FvrRenderer. The options are SpectrumOptions' (kernel, padding,
  // tolerance planning, mask), except what is not linear in the volume or not transposed:
  // int16 storage (quantisation), crop (a box found from the voxels), taper, partitions and
  // known views are refused (Error(Usage)). The plan is made once, from the grid.
  Projector(Device& device, const Volume& grid, std::vector<View> views, const ImageGeometry& image,
            const SpectrumOptions& options = {});
  ~Projector();
  Projector(Projector&&) noexcept;
  Projector& operator=(Projector&&) noexcept;

  std::size_t volume_values() const;  // Nx·Ny·Nz
  std::size_t image_values() const;   // views · H · W
  const std::vector<View>& views() const;
  const ImageGeometry& image() const;

  // P x: `volume` holds Nx·Ny·Nz floats (x fastest), `images` receives views·H·W floats
  // ((N, H, W) C order). The spectrum is rebuilt from `volume` in place (same plan, same
  // device buffer).
  void forward(const float* volume, float* images);
  // Pᵀ y: every view's image spread into one accumulator of the spectrum's layout, one
  // transposed 3-D FFT at the end. `volume` receives Nx·Ny·Nz floats.
  void adjoint(const float* images, float* volume);

  // The pieces, for other view sets of the same plan:
  void set_volume(const float* volume);                         // the spectrum of `volume`
  void project(const std::vector<View>& views, float* images);  // images of the current spectrum
  void backproject_many(const std::vector<View>& views, const float* images, float* volume);  // Pᵀ of `views`

  // Pose gradients of the current spectrum's images (forward or set_volume first): for view i
  // and cotangent image c_i (`cotangents` + i·H·W), the six numbers ∂⟨c_i, I_i⟩/∂(ω, t) into
  // out[6i .. 6i+5]. ω (out[6i..6i+2]) is a rotation vector in radians about the world (LPS)
  // axes, applied to the view's basis about its isocentre (d, u, v → R(ω)·d, R(ω)·u, R(ω)·v);
  // t (out[6i+3..6i+5]) a translation of the isocentre in world units. At ω = 0, t = 0: the
  // views as given. A shift along d changes nothing (parallel rays), so that component is 0
  // to rounding: 5 effective degrees of freedom. Taken analytically through the spectrum: the
  // kernel's derivative taps for the slice's position, the phase ramp for the shifts
  // (docs/projector.md).
  void pose_vjp(const std::vector<View>& views, const float* cotangents, double* out);

  const SpectrumGeometry& spectrum() const;
  const SpectrumOptions& options() const;
  SpectrumKernel kernel() const;  // the kernel in use (planned, when the options plan it)
  const ProjectorTimes& last_times() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fwvr
