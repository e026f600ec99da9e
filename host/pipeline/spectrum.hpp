#pragma once
// The padded, deapodised, Hermitian half-spectrum of a volume, resident on the device.
#include <array>
#include <complex>
#include <cstdint>
#include <exception>
#include <functional>
#include <string>
#include <vector>

#include "cl/cl_handles.hpp"
#include "cl/device_state.hpp"
#include "fwvr/render.hpp"
#include "pipeline/bin_footprint.hpp"
#include "pipeline/fftw_util.hpp"
#include "pipeline/kernel_function.hpp"
#include "pipeline/spectrum_options.hpp"

namespace fwvr::detail {

// Smallest even n' ≥ n whose prime factors are 2, 3, 5, 7 (fast FFT sizes).
std::size_t fast_even_size(std::size_t n);
// Smallest multiple of `multiple` ≥ n that is 2·3·5·7-smooth.
std::size_t fast_size_multiple(std::size_t n, std::size_t multiple);

// fwvr::plan_spectrum for a given box (no voxel scan): what plan_memory uses for absurd sizes.
SpectrumGeometry plan_spectrum_box(const Volume& volume, std::array<std::size_t, 3> box_offset,
                                   std::array<std::size_t, 3> box, const StorageOptions& storage,
                                   const KernelOptions& kernel);
// Bounding box of |v| > threshold (whole volume if none), at least 2 voxels per axis. With a
// slab-input partition each part scans its planes and the parts' boxes are joined (collective).
void content_box(const Volume& volume, float threshold, std::array<std::size_t, 3>& offset,
                 std::array<std::size_t, 3>& box, const SpectrumPartition* partition = nullptr);
// The z-planes of a volume `depth` planes deep that its voxels hold: all of them, or under a
// slab-input partition this part's part_planes.
PlaneRange partition_planes(std::size_t depth, const SpectrumPartition* partition);
// Error(Usage) for a taper of a slab input (its faces need every boundary plane on one part).
void refuse_slab_taper(const StorageOptions& storage, const ScopeOptions& scope);
// partition_planes of `volume`, checked: Error(Data) when the voxel count does not match them, and
// refuse_slab_taper.
PlaneRange checked_partition_planes(const Volume& volume, const StorageOptions& storage, const ScopeOptions& scope);
// The memory plan for a spectrum geometry (the library's own numbers). With a partition of
// more than one part: this part's, for its held rows of a kernel `kernel_width` wide, and its
// share of the plane spectra (its own planes and their send buffer: 2/K of them).
// `max_memory`: SpectrumOptions::max_memory (0: the default budget; size_t(-1): none, which the
// planner uses to tell a setting the budget excludes from one the host or device cannot hold).
MemoryPlan plan_memory(const SpectrumGeometry& g, std::size_t volume_voxels, const ImageGeometry& image,
                       const DeviceInfo& device, const SpectrumPartition* partition = nullptr, int kernel_width = 1,
                       std::size_t max_memory = 0);
// FWVR_MEMORY_LIMIT_MB in bytes (a cap on every memory the plan compares with, for tests and
// shared machines); size_t(-1) when unset.
std::size_t env_memory_limit();
// "123 MiB" / "12.5 GiB": the memory plan's unit in messages.
std::string mib(std::size_t bytes);
// Throws Error(plan.problem_kind) with plan.problem when the plan does not fit.
void require_fits(const MemoryPlan& plan);

struct DeviceSpectrum {
  SpectrumGeometry geometry;
  KernelFunction kernel;
  cl::Mem buffer;  // float2 or short2 [stored z][stored y][stored x]
  cl::Mem scales;  // int16: float per scale block [z][y][x]; float32: one unused float
  MemoryPlan plan;
  PreprocessTimes times;
  double fft_plan_ms = 0;  // FFTW planning inside the preprocessing stages
  // The bins held here: `buffer` holds the footprint's box, the slice counts only the points
  // whose first tap row it owns (all, or a partition's slab: fwvr/partition.hpp), and with
  // known views only the bins their slices read were computed.
  BinFootprint footprint;
  // SpectrumOptions::known_views: their slice_bins_key()s, the only views served (empty: any
  // view), and the fraction of the stored bins computed for them (1: all).
  std::vector<std::string> served;
  double built_fraction = 1.0;
  bool partitioned() const { return footprint.partial_rows(); }
  // slice_extract.cl options: kernel + precision (+ scale block sizes).
  std::string build_options() const;
  // Offsets of bin (0,0,0) inside the stored array, per axis.
  std::array<int, 3> origin() const { return stored_origin(geometry); }
};

// The preprocessing pipeline, stage by stage (spectrum.cpp strings them together):
//  1. plane_stage.cpp — per z-plane of the box: the kernel's separable pre-weight
//     (deapodisation), zero padding and the 2-D real-to-complex FFT (x, y);
//  2. column_fft.cpp — per slab of stored rows: the z FFT of every stored column, the
//     centring phases, the halo and (int16) the block quantisation, straight into the
//     mapped device buffer.
// No padded 3-D array is ever held: peak = volume + the box's plane spectra + spectrum.
// Per-axis facts about the centred placement. Voxel i sits at world (n + δ)·s with
// n = i - ⌊N/2⌋ the (wrapped) index in the padded array and δ = 1/2 for even N.
struct AxisLayout {
  long n_size, p_size;
  double delta;  // 0 or 1/2
  double sign;   // G(k + P) = sign · G(k): -1 for even N (half-integer positions)
  long to_array(long i) const {
    long n = i - n_size / 2;
    return n < 0 ? n + p_size : n;
  }
  double position(long i) const { return static_cast<double>(i - n_size / 2) + delta; }
};

inline AxisLayout axis_layout(std::size_t n, std::size_t p) {
  bool even = n % 2 == 0;
  return {static_cast<long>(n), static_cast<long>(p), even ? 0.5 : 0.0, even ? -1.0 : 1.0};
}

// Output of stage 1: the 2-D spectra of the box's weighted, padded z-planes.
struct PlaneSpectra {
  std::array<AxisLayout, 3> axes;
  long hx = 0;                             // complex columns of the r2c output, P_x/2 + 1
  std::size_t plane_complex = 0;           // hx · P_y values per plane
  FftwBuffer<std::complex<float>> planes;  // [box z][P_y][hx], or [box z][index.size()]
  // Compact planes (a partition's share): each plane holds only the values at these offsets
  // (cy·hx + cx in a whole plane), ascending. Empty: whole planes.
  std::vector<std::int64_t> index;
  double ms = 0;
  double plan_ms = 0;  // of which FFTW planning
};
// Which planes stage 1 transforms and what it keeps of them: box z-planes [z_begin, z_end)
// (a partition's share; the whole box: 0 .. box[2]) of a volume holding the z-planes `held`
// (partition_planes); `keep` (ascending offsets cy·hx + cx, plane_values): compact planes holding
// only those values (index = keep), empty: whole planes.
struct PlaneShare {
  PlaneRange held;
  long z_begin = 0, z_end = 0;
  std::vector<std::int64_t> keep;
};
PlaneSpectra weight_pad_planes(const Volume& volume, const SpectrumGeometry& g, const KernelFunction& kernel,
                               const KernelOptions& options, const PlaneShare& share);

// Stage 2: writes the stored half-spectrum (float2 or short2) of the footprint's computed
// columns and z into `mapped`, laid out as the footprint's box (the rest of the box is left
// as it is), and, for int16, the per-block scales of the box (whole blocks: the box's first
// row is a multiple of the block's rows). Consumes (frees) the planes. Returns its
// milliseconds; FFTW's planning time adds to plan_ms.
double column_ffts(PlaneSpectra& planes, const SpectrumGeometry& g, const BinFootprint& footprint, void* mapped,
                   std::vector<float>& scales, double& plan_ms);

// Where stored column (x, y) comes from in the plane spectra: the canonical (cx, cy), whether
// it is conjugated, and sign·phase of the x, y centring (the z phase is per stored z).
struct ColumnSource {
  long cx = 0, cy = 0;  // cy in [0, P_y)
  bool conj = false;
  std::complex<double> phase;
};
// The sources of every x of stored row y (`phase` tables as column_ffts builds them).
void column_sources(const std::array<AxisLayout, 3>& axes, std::array<int, 3> origin, long sx, long y,
                    const std::array<std::vector<std::complex<double>>, 3>& phase, ColumnSource* out);

// A partition's stage 1: this part's z-planes through weight_pad_planes, then the all-to-all
// that gives every part the plane values its footprint reads (partition_footprint,
// plane_values): compact planes of every box z-plane, ready for stage 2 on its rows (the
// transport's own figures time the exchange). `held`: the z-planes `volume` holds
// (partition_planes). `failed`: what this part threw before (memory plan, values); it still joins
// the exchange, so every part fails together: this one with its error, the others with
// PartitionPeerFailed.
PlaneSpectra exchange_planes(const Volume& volume, PlaneRange held, const SpectrumGeometry& g,
                             const KernelFunction& kernel, const KernelOptions& options,
                             const SpectrumPartition& partition, std::exception_ptr failed);

// Pads (volume centre at the world origin), applies the kernel's separable pre-weight,
// runs the 3-D real-to-complex FFT (FFTW, host), turns it into the spectrum of the
// centred volume, G(k) = Σ V e^{-2πi k·p/(P s)}, adds the halo and uploads it.
// `planned` (optional) is called once the layout and kernel are known and before the
// per-voxel work, e.g. to build the slice program meanwhile.
DeviceSpectrum build_device_spectrum(DeviceState& device, const Volume& volume, const SpectrumOptions& options,
                                     const std::function<void(const DeviceSpectrum&)>& planned = {});

// The same spectrum rebuilt from another volume of the same grid into its own buffer (the
// plan, kernel, FFT sizes and device memory reused): a whole float32 spectrum without taper
// or crop, as the projector pair keeps (fwvr/projector.hpp).
void rebuild_device_spectrum(DeviceState& device, DeviceSpectrum& spectrum, const Volume& volume,
                             const SpectrumOptions& options);

}  // namespace fwvr::detail
