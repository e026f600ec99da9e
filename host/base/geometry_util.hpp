#pragma once
// Shared by the readers that carry an index-to-world transform (NRRD, MetaImage, DICOM): unit
// columns, the orthogonality check, LPS conversion.
#include <array>
#include <string>

#include "fwvr/volume.hpp"

namespace fwvr::base {

// `columns[c]` (one vector per index axis, any length > 0) → a direction matrix with unit
// columns and their lengths in `lengths`. Error(Data) naming `what` when they are not
// orthogonal within 1e-4 (a sheared grid: its slices are not central slices of one spectrum).
Mat3 unit_columns(const std::array<std::array<double, 3>, 3>& columns, std::array<double, 3>& lengths,
                  const std::string& path, const std::string& what);
// Multiplies world x, y and/or z by -1 (e.g. RAS → LPS: x and y).
void flip_world_axes(std::array<double, 3>& origin, Mat3& direction, bool flip_x, bool flip_y, bool flip_z = false);
// Origin that puts the volume's centre at the world origin (a transform without an origin).
std::array<double, 3> centred_origin(const Mat3& direction, const std::array<double, 3>& spacing,
                                     const std::array<std::size_t, 3>& dims);
// "(1, 0, 0)"-style text of a vector, and a matrix's columns, for messages and `fwvr info`.
std::string vector_text(const std::array<double, 3>& v);

}  // namespace fwvr::base
