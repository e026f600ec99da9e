#pragma once
// Which stored spectrum bins a known set of views reads (SpectrumOptions::known_views), so
// that preprocessing computes only those: per stored column (x, y), the interval of stored z
// that any of the views' slice stencils touches. A slice plane is a few bins thick, so one
// view reads a few percent of the bins.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/slice.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

struct SpectrumReads {
  long sx = 0, sy = 0, sz = 0;     // the stored extent
  std::vector<std::int32_t> z_lo;  // per column y·sx + x: first stored z read
  std::vector<std::int32_t> z_hi;  // ... one past the last (z_hi <= z_lo: none)
  std::size_t bins = 0;            // Σ (z_hi - z_lo): the bins computed
  // The box of stored bins read, [begin, end) per axis: all the device buffer holds.
  std::array<long, 3> box_begin{}, box_end{};
  long box_size(int a) const { return box_end[std::size_t(a)] - box_begin[std::size_t(a)]; }
  std::size_t box_bins() const {
    return std::size_t(box_size(0)) * std::size_t(box_size(1)) * std::size_t(box_size(2));
  }
  bool read(long x, long y) const { return z_hi[std::size_t(y * sx + x)] > z_lo[std::size_t(y * sx + x)]; }
  double fraction() const { return double(bins) / (double(sx) * double(sy) * double(sz)); }
};

// The bins read by the slices with these tables (make_slice_tables, grid size M) through a
// kernel of `width` taps, on an unpartitioned spectrum of geometry `g`. It walks the points
// exactly as kernels/slice_extract.cl does (the Nyquist sums' mirrored points included) and
// widens every decision the kernel takes in float by a margin, so the result is a superset:
// each point's stencil by one bin per side (a fraction that carries), both sides of the
// Hermitian fold near kx = 0, points within 1e-3 bins of the band edge. The corner box the
// kernel's strip loads for out-of-band points (weights 0, but 0·NaN is NaN), the box's corner
// [0, width]³ in the box's coordinates, is always read.
SpectrumReads spectrum_reads(const SpectrumGeometry& g, std::array<int, 3> origin, int width,
                             const std::vector<SliceTables>& tables, int M);

// The part of a view's tables that decides which bins it reads (bins and fractions, not the
// phases, which follow the isocentre): equal keys read the same bins.
std::string slice_bins_key(const SliceTables& tables);

}  // namespace fwvr::detail
