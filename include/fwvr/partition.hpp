#pragma once
// A spectrum split over processes (MPI's `--split spectrum`, fwvr/mpi.hpp's
// spectrum_partition): each part holds a slab of the stored half-spectrum's y rows, builds it
// from its own share of the volume's z-planes, and contributes the slice points whose kernel
// support starts in its slab; the parts' slices sum to the whole slice on part 0, which does
// the rest (FVR's inverse FFT, FWVR's transform and levels). The core library knows no
// transport: the two collective steps come in as callbacks, which every part calls at the same
// point of the same call sequence (each renderer call is collective over the parts).
//
// Set SpectrumOptions::partition to render with one. Parts other than 0 return empty images
// (0 × 0) from render(), FwvrRenderer::render() and image(); render_to, render_async and
// render_many refuse a partitioned spectrum (their images would be partial).
#include <complex>
#include <cstddef>
#include <functional>
#include <vector>

#include "fwvr/error.hpp"
#include "fwvr/export.hpp"

namespace fwvr {

struct FWVR_API SpectrumPartition {
  int part = 0;   // this process, 0 .. parts-1
  int parts = 1;  // how many hold a slab
  // Preprocessing's one exchange, an all-to-all: `send` holds send_counts[p] values for part
  // p, one block after another in part order; on return `recv` holds recv_counts[q] values
  // from part q, in part order (both arrays allocated by the caller). Every part calls it,
  // also one that `failed` before it (then with empty buffers): the parts first learn
  // whether any failed, and only if none did the values move. Returns whether they moved.
  std::function<bool(const std::complex<float>* send, const std::vector<std::size_t>& send_counts,
                     std::complex<float>* recv, const std::vector<std::size_t>& recv_counts, bool failed)>
      all_to_all;
  // Per frame: the sum of every part's `slice` (n values) into part 0's `slice`; on the
  // other parts `slice` is input only.
  std::function<void(std::complex<float>* slice, std::size_t n)> sum_to_root;

  // Slab-wise input (optional): with `slab_input`, the Volume given to the renderer and to
  // plan_accuracy / plan_spectrum holds in `voxels` only this part's z-planes,
  // part_planes(dims[2], part, parts), in order (dims stay the whole volume's), so no part
  // ever holds the whole volume. The scans that need every plane (the crop box, the tolerance
  // model's mass profile) then combine the parts' partial results through `all_reduce`, which
  // every part calls at the same point. Not with a taper (its faces need the boundary planes
  // of every axis on one part).
  bool slab_input = false;
  enum class Reduce { sum, min, max };
  // Element-wise reduction of `values` (n of them) over every part, the result on every part.
  std::function<void(double* values, std::size_t n, Reduce op)> all_reduce;
};

// What a healthy part throws when another part failed before the exchange (the other part
// throws its own error): a transport's status agreement reports the failing part's error in
// preference to this one.
class FWVR_API PartitionPeerFailed : public Error {
 public:
  PartitionPeerFailed() : Error(ErrorKind::Other, "another part of the spectrum split failed in preprocessing") {}
};

// The stored y rows of each part: [begin, end) owned (a slice point belongs to the part that
// owns its first kernel tap's row), and [begin, held_end) held (owned plus the kernel's
// width - 1 rows beyond, so an owned point's taps are all local). Rows are split evenly, at
// multiples of `align` (the int16 scale block's rows, else 1).
struct FWVR_API RowRange {
  std::size_t begin = 0, end = 0, held_end = 0;
};
FWVR_API RowRange part_rows(std::size_t stored_rows, int kernel_width, std::size_t align, int part, int parts);

// The volume z-planes [begin, end) part `part` of `parts` reads (an even split of `depth`
// planes): its share of preprocessing's plane stage and, with slab_input, all it holds.
struct FWVR_API PlaneRange {
  std::size_t begin = 0, end = 0;
  std::size_t count() const { return end - begin; }
};
FWVR_API PlaneRange part_planes(std::size_t depth, int part, int parts);

// The names of earlier releases (one range type per axis now: PlaneRange, RowRange).
using VolumePlanes [[deprecated("use fwvr::PlaneRange")]] = PlaneRange;
using SpectrumRows [[deprecated("use fwvr::RowRange")]] = RowRange;
[[deprecated("use fwvr::part_planes")]] inline PlaneRange volume_planes(std::size_t depth, int part, int parts) {
  return part_planes(depth, part, parts);
}
[[deprecated("use fwvr::part_rows")]] inline RowRange spectrum_rows(std::size_t stored_rows, int kernel_width,
                                                                    std::size_t align, int part, int parts) {
  return part_rows(stored_rows, kernel_width, align, part, parts);
}

}  // namespace fwvr
