#pragma once
// A NIfTI-1 single file (.nii) built byte by byte from the field offsets of the NIfTI-1
// standard (nifti1.h), for tests that need one without a writer: the fuzz seeds and the
// truncation cases.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace niftitest {

inline void put(std::string& h, std::size_t at, const void* v, std::size_t n) { std::memcpy(&h[at], v, n); }
inline void put16(std::string& h, std::size_t at, std::int16_t v) { put(h, at, &v, 2); }
inline void put32(std::string& h, std::size_t at, std::int32_t v) { put(h, at, &v, 4); }
inline void putf(std::string& h, std::size_t at, float v) { put(h, at, &v, 4); }

// nx × ny × nz int16 voxels `values` (x fastest), pixdim (sx, sy, sz), little-endian, with a
// qform (identity rotation, code 1) at `offset` and scl_slope/scl_inter as given.
inline std::string nifti1_int16(int nx, int ny, int nz, const std::vector<std::int16_t>& values, float sx = 1,
                                float sy = 1, float sz = 1, float slope = 0, float inter = 0,
                                const float offset[3] = nullptr) {
  std::string h(352, '\0');  // 348-byte header + 4-byte extender (no extensions)
  put32(h, 0, 348);          // sizeof_hdr
  const std::int16_t dim[8] = {3, std::int16_t(nx), std::int16_t(ny), std::int16_t(nz), 1, 1, 1, 1};
  put(h, 40, dim, sizeof dim);
  put16(h, 70, 4);   // datatype DT_INT16
  put16(h, 72, 16);  // bitpix
  const float pixdim[8] = {1, sx, sy, sz, 1, 1, 1, 1};
  put(h, 76, pixdim, sizeof pixdim);
  putf(h, 108, 352);  // vox_offset
  putf(h, 112, slope);
  putf(h, 116, inter);
  put16(h, 252, 1);  // qform_code NIFTI_XFORM_SCANNER_ANAT
  put16(h, 254, 0);  // sform_code
  if (offset) {
    putf(h, 268, offset[0]);
    putf(h, 272, offset[1]);
    putf(h, 276, offset[2]);
  }
  std::memcpy(&h[344], "n+1\0", 4);
  std::string data(values.size() * 2, '\0');
  std::memcpy(data.data(), values.data(), data.size());
  return h + data;
}

}  // namespace niftitest
