#pragma once
// Which stored bins of the half-spectrum one DeviceSpectrum holds, computes and owns: the one
// description that every stage reads, so that a new way of choosing bins is a new producer
// instead of a new parameter of every stage.
//   plane stage   (plane_stage.cpp, spectrum_partition.cpp): the plane values its columns come
//                 from (plane_values);
//   column stage  (column_fft.cpp): the columns and stored z computed, and the box of the device
//                 buffer they are written to;
//   slice         (slice.cpp, slice_extract.cl): the buffer's box and the rows owned.
// Producers: whole_footprint (every bin), partition_footprint (one part's slab of stored rows,
// fwvr/partition.hpp) and known_views_footprint (the bins a known set of views reads,
// spectrum_reads.cpp).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "fwvr/render.hpp"

namespace fwvr::detail {

struct BinFootprint {
  std::array<long, 3> stored{};  // the whole stored half-spectrum's extent (x, y, z)
  // The stored y rows owned, [own_begin, own_end): a slice point belongs to the spectrum that
  // owns the row of its first kernel tap (a partition's parts sum their slices).
  long own_begin = 0, own_end = 0;
  // The box of stored bins the device buffer holds, [box_begin, box_end) per axis in stored
  // coordinates: the buffer is laid out as this box (x fastest).
  std::array<long, 3> box_begin{}, box_end{};
  // Per stored column y·sx + x: the stored z computed, [z_lo, z_hi) (z_hi <= z_lo: none of
  // the column). Both empty: every column of the box over the box's z.
  std::vector<std::int32_t> z_lo, z_hi;
  std::size_t bins = 0;  // the bins computed (Σ over the columns)

  bool limits_columns() const { return !z_lo.empty(); }
  long box_size(int a) const { return box_end[std::size_t(a)] - box_begin[std::size_t(a)]; }
  std::size_t box_bins() const {
    return std::size_t(box_size(0)) * std::size_t(box_size(1)) * std::size_t(box_size(2));
  }
  // Whether column (x, y) of the box is computed, and its stored z.
  bool read(long x, long y) const {
    if (!limits_columns()) return true;
    const std::size_t c = std::size_t(y * stored[0] + x);
    return z_hi[c] > z_lo[c];
  }
  std::pair<long, long> z_range(long x, long y) const {
    if (!limits_columns()) return {box_begin[2], box_end[2]};
    const std::size_t c = std::size_t(y * stored[0] + x);
    return {z_lo[c], z_hi[c]};
  }
  // The hull of row y's z ranges (empty when no column of it is computed).
  std::pair<long, long> row_z_range(long y) const {
    if (!limits_columns()) return {box_begin[2], box_end[2]};
    long lo = stored[2], hi = 0;
    for (long x = box_begin[0]; x < box_end[0]; ++x)
      if (read(x, y)) {
        const auto [a, b] = z_range(x, y);
        lo = std::min(lo, a), hi = std::max(hi, b);
      }
    return {lo, hi};
  }
  // Another part holds some of the rows (a partition of more than one part).
  bool partial_rows() const { return own_begin != 0 || own_end != stored[1]; }
  double fraction() const { return double(bins) / (double(stored[0]) * double(stored[1]) * double(stored[2])); }
};

// Offsets of bin (0, 0, 0) inside the stored array, per axis.
std::array<int, 3> stored_origin(const SpectrumGeometry& g);
// Every stored bin, all rows owned.
BinFootprint whole_footprint(const SpectrumGeometry& g);
// Part `part` of `parts` (fwvr::part_rows at the int16 block's rows): its owned rows, and
// the box of the rows it holds (owned plus the kernel's width - 1 beyond); the whole spectrum
// for a single part.
BinFootprint partition_footprint(const SpectrumGeometry& g, int kernel_width, int part, int parts);
// `g` as held in the footprint's box: stored[] the box's extent and, int16, its scale blocks
// (g itself for the whole footprint).
SpectrumGeometry footprint_geometry(const SpectrumGeometry& g, const BinFootprint& footprint);
// The plane-spectrum values (offsets cy·hx + cx in a plane of hx·P_y) that the footprint's
// computed columns come from, ascending and unique.
std::vector<std::int64_t> plane_values(const SpectrumGeometry& g, const BinFootprint& footprint);

}  // namespace fwvr::detail
