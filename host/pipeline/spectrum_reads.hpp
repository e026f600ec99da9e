#pragma once
// Which stored spectrum bins a known set of views reads (SpectrumOptions::known_views), so
// that preprocessing computes only those: their BinFootprint, per stored column (x, y) the
// interval of stored z that any of the views' slice stencils touches. A slice plane is a few
// bins thick, so one view reads a few percent of the bins.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/bin_footprint.hpp"
#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

// The bins read by the slices with these tables (make_slice_tables, grid size M) through a
// kernel of `width` taps, on an unpartitioned spectrum of geometry `g`. It walks the points
// exactly as kernels/slice_extract.cl does (the Nyquist sums' mirrored points included) and
// widens every decision the kernel takes in float by a margin, so the result is a superset:
// each point's stencil by one bin per side (a fraction that carries), both sides of the
// Hermitian fold near kx = 0, points within 1e-3 bins of the band edge. The corner box the
// kernel's strip loads for out-of-band points (weights 0, but 0·NaN is NaN), the box's corner
// [0, width]³ in the box's coordinates, is always read. The footprint's box is the box of the
// bins read, and it owns every row.
BinFootprint known_views_footprint(const SpectrumGeometry& g, int width, const std::vector<SliceTables>& tables, int M);

// The part of a view's tables that decides which bins it reads (bins and fractions, not the
// phases, which follow the isocentre): equal keys read the same bins.
std::string slice_bins_key(const SliceTables& tables);

}  // namespace fwvr::detail
