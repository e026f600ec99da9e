#pragma once
// The optional taper of a volume's cut faces (SpectrumOptions::taper_planes): a volume that
// ends in a non-zero plane jumps to 0 at its box, and the band-limited model rings at that
// jump. The taper continues each such boundary plane outwards over N planes with a raised
// cosine, so the jump becomes a smooth roll-off that the padding then surrounds.
//
// What it does to the line integrals: the tapered volume adds, beyond a cut face of axis a,
// the planes m = 1..N holding the boundary plane b times w_m = (1 + cos(π m/(N+1)))/2. Since
// Σ_m cos(π m/(N+1)) = 0, a ray parallel to axis a through a boundary voxel of value b gains
// exactly b·s_a·N/2 (the voxel sum of the added planes); an oblique ray gains the integral of
// the taper over its path through those planes. The shadow mask keeps the original volume's
// box, so rays that cross only taper planes (true value 0) are still cleared, and rays that
// meet no taper plane are unchanged except for the reduced ringing.
#include <array>
#include <cstddef>

#include "fwvr/render.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::detail {

struct TaperedVolume {
  Volume volume;                    // the original voxels at index offset `lo`, plus the taper planes
  std::array<std::size_t, 3> lo{};  // planes added before the first plane, per axis
  std::array<std::size_t, 3> hi{};  // ... after the last plane
  bool any() const { return lo[0] + lo[1] + lo[2] + hi[0] + hi[1] + hi[2] > 0; }
};

// Largest SpectrumOptions::taper_planes accepted.
inline constexpr int kMaxTaperPlanes = 64;

// The volume with `planes` taper planes beyond each face whose boundary plane holds a
// non-zero voxel (faces that are already 0 get none). A volume without voxels (a header
// probed for a plan) gets them on every face, with dims only. Error(Usage) for planes outside
// 0..kMaxTaperPlanes, Error(Data) for a voxel count that does not match the dims.
TaperedVolume taper_cut_faces(const Volume& volume, int planes);
// The same without the voxels: which faces, and the tapered dims (what a plan needs).
TaperedVolume taper_faces(const Volume& volume, int planes);

// A geometry planned on `tapered.volume`, moved to the frame of `original`: the image and
// slice grids follow the original dims (so the shadow mask is the original box), and the box
// centre is the tapered box's centre in the original's world coordinates. box_offset keeps
// counting voxels of the tapered volume.
void to_original_frame(SpectrumGeometry& g, const Volume& original, const TaperedVolume& tapered);

}  // namespace fwvr::detail
