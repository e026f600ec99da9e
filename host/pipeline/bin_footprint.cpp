// The footprints of a whole spectrum and of a partition's part, and what the stages derive
// from any footprint (see the header; the known views' producer is in spectrum_reads.cpp).
#include "pipeline/bin_footprint.hpp"

#include <algorithm>

#include "fwvr/partition.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

std::array<int, 3> stored_origin(const SpectrumGeometry& g) {
  return {g.halo, static_cast<int>(g.padded[1] / 2) + g.halo, static_cast<int>(g.padded[2] / 2) + g.halo};
}

BinFootprint whole_footprint(const SpectrumGeometry& g) {
  BinFootprint f;
  f.stored = {long(g.stored[0]), long(g.stored[1]), long(g.stored[2])};
  f.own_begin = 0, f.own_end = f.stored[1];
  f.box_begin = {0, 0, 0};
  f.box_end = f.stored;
  f.bins = g.bins();
  return f;
}

BinFootprint partition_footprint(const SpectrumGeometry& g, int kernel_width, int part, int parts) {
  BinFootprint f = whole_footprint(g);
  if (parts <= 1) return f;
  const RowRange rows =
      part_rows(g.stored[1], kernel_width, g.precision == Precision::int16 ? g.quant_block[1] : 1, part, parts);
  f.own_begin = long(rows.begin), f.own_end = long(rows.end);
  f.box_begin[1] = long(rows.begin), f.box_end[1] = long(rows.held_end);
  f.bins = f.box_bins();
  return f;
}

SpectrumGeometry footprint_geometry(const SpectrumGeometry& g, const BinFootprint& footprint) {
  SpectrumGeometry held = g;
  for (std::size_t a = 0; a < 3; ++a) held.stored[a] = std::size_t(footprint.box_size(int(a)));
  if (g.precision == Precision::int16)
    for (std::size_t a = 0; a < 3; ++a)
      held.scale_blocks[a] = (held.stored[a] + g.quant_block[a] - 1) / g.quant_block[a];
  return held;
}

std::vector<std::int64_t> plane_values(const SpectrumGeometry& g, const BinFootprint& footprint) {
  std::array<AxisLayout, 3> axes;
  for (std::size_t a = 0; a < 3; ++a) axes[a] = axis_layout(g.box[a], g.padded[a]);
  const long sx = footprint.stored[0], hx = axes[0].p_size / 2 + 1;
  const std::array<int, 3> origin = stored_origin(g);
  const std::array<std::vector<std::complex<double>>, 3> no_phase;
  std::vector<ColumnSource> src(static_cast<std::size_t>(sx));
  std::vector<std::int64_t> out;
  if (!footprint.limits_columns()) out.reserve(std::size_t(footprint.box_size(0)) * std::size_t(footprint.box_size(1)));
  for (long y = footprint.box_begin[1]; y < footprint.box_end[1]; ++y) {
    column_sources(axes, origin, sx, y, no_phase, src.data());
    for (long x = footprint.box_begin[0]; x < footprint.box_end[0]; ++x)
      if (footprint.read(x, y)) out.push_back(std::int64_t(src[std::size_t(x)].cy) * hx + src[std::size_t(x)].cx);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace fwvr::detail
