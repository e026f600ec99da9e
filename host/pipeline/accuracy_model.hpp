#pragma once
// The a-priori error model behind fwvr::plan_accuracy (fwvr/accuracy.hpp).
//
// Slice extraction interpolates the padded spectrum with a kernel φ. Since the spectrum is
// periodic (P bins per axis), the interpolated spectrum is the transform of the padded
// volume's periodic extension times φ̂(x/P) per axis, at every sample position x. Divided
// beforehand by φ̂(u/P) (deapodisation), the box itself comes out exact; what is left are
// its copies at u + mP (m ≠ 0), scaled by φ̂(u/P + m)/φ̂(u/P). In an image they land
// wherever the view projects them, on the object or off it, and the image's own period
// (the slice grid) wraps the far ones back in, so the model counts all of them: looking
// along the axis they pile up on one ray and add with their signs, looking across it they
// fall apart and add in squares; a plane's factor is the larger of |Σ_m| and √Σ_m² over
// 0 < |m| ≤ 8 (the transforms of the kernels here fall off at least as 1/m beyond). Without
// deapodisation the box itself is scaled by w(u/P)·φ̂(u/P) ≠ 1 as well.
//
// For an axis the error factor e(u) is taken as an RMS over the box's planes, weighted by
// the plane's mass Σ|V|: a line integral through the copy is a mass-weighted mean of e, and
// the RMS bounds that mean (Jensen) and equals the image ratio for a view across the axis
// of a uniform box. Copies along different axes are displaced in different directions, so
// they add as a root sum of squares; the apodisation terms share the object's position and
// add linearly.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "fwvr/render.hpp"
#include "fwvr/volume.hpp"
#include "pipeline/kernel_function.hpp"

namespace fwvr::detail {

// Σ|V| over each plane of the box, per axis (x planes, y planes, z planes), in one pass. With
// a slab-input partition each part sums its planes and the sums are added over the parts
// (collective): every part gets the whole volume's profile.
using MassProfile = std::array<std::vector<double>, 3>;
MassProfile mass_profile(const Volume& volume, const std::array<std::size_t, 3>& offset,
                         const std::array<std::size_t, 3>& box, const SpectrumPartition* partition = nullptr);

// φ̂ of a kernel tabulated on ξ ∈ [0, 9] cycles per bin (an even function), interpolated
// with Catmull–Rom pieces: the model needs it at N·17 points for hundreds of settings.
class TransformTable {
 public:
  explicit TransformTable(const KernelFunction& kernel);
  double operator()(double xi) const;
  // The table as a cache file holds it: a header naming what it is the table of (kernel,
  // width, β, the grid's start, step and count, the layout), the values and a CRC over both;
  // and back: nullopt for bytes that are not a whole, intact table of `kernel` on this grid
  // (a valid table of another kernel, renamed to this one's file, is refused too).
  std::string serialise() const;
  static std::optional<TransformTable> deserialise(const std::string& bytes, const KernelFunction& kernel);

 private:
  TransformTable() = default;
  static constexpr int kPerUnit = 256;
  static constexpr double kMax = 9.0;
  std::int32_t kernel_ = -1, width_ = 0;
  double beta_ = 0;
  std::vector<double> values_;
};
// The table of a kernel and β, made once per process, and kept across processes in the cache
// directory (cache_file.hpp): its quadrature costs tens of ms of every planned process.
const TransformTable& transform_table(const KernelFunction& kernel);
// The cache file name of a kernel's table (its kind, β and the table layout's version).
std::string transform_table_file(const KernelFunction& kernel);

struct AxisError {
  double copies = 0;       // the displaced copies (aliasing)
  double apodisation = 0;  // the box's own scaling error (0 when deapodised)
};
// The model's two factors for one axis of N planes padded to P, in two steps: the per-plane
// factors of a layout (copies² and apodisation² at each plane's position), which axes of equal
// N and P share, then their mass-weighted rms.
struct AxisFactors {
  std::vector<double> copies, apod;
};
AxisFactors axis_factors(const KernelFunction& kernel, std::size_t n, std::size_t p, bool deapodize, bool prefilter);
AxisError axis_error(const AxisFactors& factors, const std::vector<double>& mass);
// Σ apodisation + √Σ copies².
double combine_axes(const std::array<AxisError, 3>& axes);

// Relative rounding error of the image: float32 FFTs lose ≈ u·√(log₂ n) rms (u = 2⁻²⁴) per
// transform of n points, the 3-D one and the slice's 2-D one, taken twice for the weights,
// phases and interpolation sums around them; int16 storage adds an LSB of its block scale.
double rounding_error(Precision precision, const std::array<std::size_t, 3>& padded, int slice_size);

}  // namespace fwvr::detail
