#pragma once
// Each format's reader of some z-planes (fwvr::read_volume_planes dispatches to them): the
// whole volume's header fields, `voxels` holding planes [z_begin, z_end) only.
#include <cstddef>
#include <string>

#include "fwvr/io.hpp"
#include "fwvr/volume.hpp"

namespace fwvr {

Volume read_nrrd_planes(const std::string& path, std::size_t z_begin, std::size_t z_end);
Volume read_metaimage_planes(const std::string& path, std::size_t z_begin, std::size_t z_end);
Volume read_nifti_planes(const std::string& path, std::size_t z_begin, std::size_t z_end);
Volume read_npy_planes(const std::string& path, std::size_t z_begin, std::size_t z_end);
Volume read_raw_planes(const std::string& path, const RawOptions& raw, std::size_t z_begin, std::size_t z_end);

}  // namespace fwvr
