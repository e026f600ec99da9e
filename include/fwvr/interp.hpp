#pragma once
// Algorithm 3: FWVR with view interpolation. A stack of level-M approximation
// coefficients C^M(θi, φj) is precomputed on a regular angular grid
//   θi = iπ/(Nθ−1), i = 0..Nθ−1 (θ ∈ [0, π]),  φj = 2πj/Nφ, j = 0..Nφ−1,
// held in one device buffer; a view is rendered by interpolating the stack in (θ, φ),
// then the partial reconstruction and inverse FFT of Algorithm 2.
// Why the whole sphere and not the paper's hemisphere θ ≤ π/2 plus DESIGN.md's mirror
// identity: the identity is exact for line integrals (level 0) but not for direct FWVR at
// level M, whose level-M sample grid is not mapped onto itself by c → W−1−c in general;
// mirroring then differs from direct FWVR by that asymmetry (6–15 % relative L2 at level
// 2–3 on the test phantom unless 2^M divides W − 1; tests/test_interp.cpp). The nodes beyond π/2 cost no slice
// extraction: each is the FWD of its mirror partner's level-0 slice, flipped in the Fourier domain (exact at level 0).
// `StackOptions::hemisphere` keeps the paper's half-size layout for comparison.
//   fwvr::FwvrRenderer fwvr(device, volume, {}, {"bspline4", 3});
//   auto stack = fwvr::ViewStack::build(fwvr, volume, fwvr.default_geometry(), {10, 10});
//   stack.save("head.fwvs");
//   fwvr::Image frame = stack.render(fwvr::View::degrees(90, 37), /*native=*/true);
#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "fwvr/export.hpp"
#include "fwvr/fourier_wavelet.hpp"

namespace fwvr {

enum class ViewScheme {
  bilinear,  // the paper's formula (4 nodes)
  cubic,     // Catmull-Rom in θ and φ (16 nodes; through a pole the ring beyond is the ring at φ + π
             // rotated by 180° in plane; hemisphere stacks extrapolate linearly beyond θ = 0 and π/2)
  aligned,   // the bilinear nodes, each reconstructed and rotated in plane onto the view's frame before
             // blending: removes the in-plane rotation cos θ·Δφ between azimuth neighbours (the pole)
};
FWVR_API ViewScheme
parse_view_scheme(const std::string& name);  // "bilinear" | "cubic" | "aligned"; Error(Usage) otherwise
FWVR_API std::string view_scheme_name(ViewScheme scheme);

struct FWVR_API StackOptions {
  double dtheta_deg = 10.0;  // Δθ: Nθ = round(180/Δθ) + 1 rings (90 must be a multiple of Δθ within 1e-6)
  double dphi_deg = 10.0;    // Δφ: Nφ = round(360/Δφ) (360 must be a multiple of Δφ)
  // K: ring i holds ⌈K |cos θi|⌉·Nφ azimuths (at least Nφ), so neighbours in φ differ by an
  // in-plane rotation of at most Δφ/K (near the poles a regular grid blends rotated copies).
  // 1 = the paper's regular grid; 2 (default) makes the pole no worse than the equator (tests).
  int pole_refine = 2;
  // true: the paper's layout, θ ∈ [0, π/2] only (Nθ = 90/Δθ + 1, about half the memory),
  // views beyond π/2 mirrored through DESIGN.md's identity (not exact at level M, see above).
  bool hemisphere = false;
  // Part of a build shared out over several processes (fwvr/mpi.hpp): this build computes
  // every share_count-th work unit from share_index (a unit is one node, with its mirror
  // partner where one is made from it) and leaves the other nodes unset. Each node's
  // coefficients are those of the whole build, so the parts assemble (set_node) into the
  // same stack bit for bit. 0 of 1: the whole stack.
  int share_index = 0, share_count = 1;
};

struct FWVR_API StackInfo {
  int ntheta = 0, nphi = 0;  // rings, and the azimuths of the regular grid (ring i has ring_nphi[i])
  int pole_refine = 1;
  bool hemisphere = false;                  // rings cover θ ∈ [0, π/2] (mirrored beyond) instead of [0, π]
  std::vector<int> ring_nphi, ring_offset;  // per ring: azimuth count, first node index
  int nodes = 0;
  void layout();       // ring_nphi, ring_offset, nodes from ntheta, nphi, pole_refine, hemisphere
  int slice_size = 0;  // level-0 slice grid M
  int coef_size = 0;   // bins per side of C^M: M / 2^levels
  int levels = 0;
  std::string wavelet;
  ImageGeometry geometry;  // the image geometry the stack was built for (fixed)
  std::size_t bytes = 0;   // device (and payload) bytes
  double build_ms = 0;     // wall time of build() (0 after load())
  double dtheta() const;   // radians: (π or π/2) / (Nθ − 1)
  double dphi() const;
};

struct FWVR_API InterpTimes {
  double interp_ms = 0;  // interpolation kernel (device)
  double fwr_ms = 0;     // reconstruction to full size (device; 0 for native)
  double ifft_ms = 0;    // inverse FFT + crop
  double total_ms = 0;   // wall time
};

// A content fingerprint of a volume (dims, spacing and voxels, FNV-1a 64): a stack file
// records it so a stack is never applied to another volume.
FWVR_API std::uint64_t volume_fingerprint(const Volume& volume);

namespace detail {
struct ViewStackImpl;
}

class FWVR_API ViewStack {
 public:
  using Progress = std::function<void(int done, int total)>;
  // Precomputes the stack on the device: one slice + FWD per node with θ ≤ π/2, one flip +
  // FWD per mirror node beyond. `renderer` must outlive the stack; its current view is
  // cleared (call start() again). Error(Usage) for increments that do not divide 90° / 360°.
  static ViewStack build(FwvrRenderer& renderer, const Volume& volume, const ImageGeometry& geometry,
                         const StackOptions& options = {}, const Progress& progress = {});
  // Loads a .fwvs file for `renderer` and `volume`. Error(Data) naming the file and the
  // field for a wrong magic or version, a truncated or altered file (size, CRC32) or a
  // stack made for another volume or other spectrum / wavelet settings.
  static ViewStack load(FwvrRenderer& renderer, const Volume& volume, const std::string& path);
  // Writes the stack (versioned header + payload + CRC32) atomically (temp + rename).
  void save(const std::string& path) const;

  ViewStack(ViewStack&&) noexcept;
  ViewStack& operator=(ViewStack&&) noexcept;
  ~ViewStack();

  const StackInfo& info() const;
  // The interpolated level-M coefficients of a view ((coef_size)² complex, row-major, DFT order);
  // hemisphere stacks: beyond θ = π/2 mirrored in the coefficient domain (index flip +
  // centring phase). Aligned: as bilinear.
  std::vector<std::complex<float>> coefficients(const View& view, ViewScheme scheme = ViewScheme::bilinear);
  // The stored coefficients of node (i, j), j < ring_nphi[i] (φ = 2πj / ring_nphi[i]).
  std::vector<std::complex<float>> node(int i, int j) const;
  // The nodes (i, j) build() computed, in build order: all of them unless
  // StackOptions::share_count > 1 (empty after load()).
  const std::vector<std::pair<int, int>>& built_nodes() const;
  // Overwrites node (i, j) with `coefficients` ((coef_size)² values, as node() returns):
  // assembles a stack built in shares.
  void set_node(int i, int j, const std::vector<std::complex<float>>& coefficients);
  // Algorithm 3's image of a view: native level-M resolution or full size (the stack's
  // geometry). `geometry`, when given, must equal the stack's (Error(Usage) otherwise).
  Image render(const View& view, bool native, ViewScheme scheme = ViewScheme::bilinear, InterpTimes* times = nullptr);
  Image render(const View& view, const ImageGeometry& geometry, bool native, ViewScheme scheme = ViewScheme::bilinear,
               InterpTimes* times = nullptr);

 private:
  explicit ViewStack(std::unique_ptr<detail::ViewStackImpl> impl);
  std::unique_ptr<detail::ViewStackImpl> impl_;
};

// Interaction session (Algorithm 3 then Algorithm 2): frames during motion come from the
// stack; when the view stops, the exact image is refined level by level M..0.
struct FWVR_API OrbitFrame {
  View view;
  bool moving = true;  // true: interpolated from the stack; false: a refinement step at rest
  int level = 0;       // level of the image (M for interpolated frames)
  Image image;
  double ms = 0;  // wall time of this frame
};
// Replays `path`: one interpolated frame per view; then, at the last view (the stop),
// start() + image(M), image(M−1), …, image(0) of the exact renderer (levels − 0 + 1 frames;
// the first carries the start() time).
// keep_images = false streams: each frame's image lives only during its on_frame call, and
// the returned frames carry views, levels and times (memory independent of the path length).
FWVR_API std::vector<OrbitFrame> replay_orbit(ViewStack& stack, FwvrRenderer& renderer, const std::vector<View>& path,
                                              bool native, ViewScheme scheme = ViewScheme::bilinear,
                                              const std::function<void(const OrbitFrame&)>& on_frame = {},
                                              bool keep_images = true);

}  // namespace fwvr
