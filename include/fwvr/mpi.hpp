#pragma once
// Scale-out over MPI (built with -DFWVR_MPI=ON, library fwvr_mpi on top of libfwvr; the core
// library knows nothing of MPI). Every function is collective over `comm`: all its ranks call
// it with the same arguments (the volume, views and options of the whole job).
//   MPI_Init(&argc, &argv);
//   fwvr::FvrRenderer fvr(device, volume, {});            // each rank preprocesses once
//   fwvr::mpi::render_views(MPI_COMM_WORLD, fvr, views, geometry,
//                           [&](std::size_t i, const fwvr::ImageRef& img, const fwvr::FrameTimes&) { ... });
// Failures are errors, not hangs: a step that throws on any rank throws the same
// fwvr::Error (kind and message of the lowest failing rank, "rank R: ..." prefixed) on every
// rank, once all ranks reach the step's end (agree()). A rank that never answers (killed,
// stuck) makes the others print one line and MPI_Abort after FWVR_MPI_TIMEOUT seconds
// (default 300) of waiting; OpenMPI's launcher itself ends the job at once when a rank dies.
#include <mpi.h>

#include <cstddef>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "fwvr/interp.hpp"
#include "fwvr/partition.hpp"
#include "fwvr/render.hpp"

namespace fwvr::mpi {

// A static share: items [begin, end) of n for `rank` of `size`, contiguous, in order, sizes
// differing by at most one. Static suffices for views: every view of a batch costs the same
// (one slice of the same grid, one inverse FFT of the same size), so a dynamic queue would
// only add messages.
struct Range {
  std::size_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};
Range share(std::size_t n, int rank, int size);

// The status agreement closing a step: `local` is what this rank's step threw (null: it
// succeeded). Returns when every rank succeeded; else throws on every rank (see above).
void agree(MPI_Comm comm, std::exception_ptr local);
// Runs `work` on this rank, then agree().
template <class Work>
void step(MPI_Comm comm, Work&& work) {
  std::exception_ptr local;
  try {
    work();
  } catch (...) {
    local = std::current_exception();
  }
  agree(comm, local);
}

// Renders this rank's share of `views` (FvrRenderer::render_many, pipelined); `sink` gets
// the views' global indices. Images equal a single process's bit for bit (the same renderer
// and geometry per view). Returns the share. Ends with agree().
Range render_views(MPI_Comm comm, FvrRenderer& renderer, const std::vector<View>& views, const ImageGeometry& geometry,
                   const ViewSink& sink);

// render_many's errors name a view by its index in the batch it was given ("view I (theta
// ..."): `message` with I renumbered to I + offset, the index in the whole job's list.
std::string renumber_view(const std::string& message, std::size_t offset);

// ViewStack::build over the ranks: each builds every K-th work unit (StackOptions::share_*),
// rank 0 gathers the nodes in order and returns the whole stack, bit-identical to
// ViewStack::build in one process; the other ranks return their partial stacks. `progress`
// counts this rank's nodes.
ViewStack build_stack(MPI_Comm comm, FwvrRenderer& renderer, const Volume& volume, const ImageGeometry& geometry,
                      StackOptions options = {}, const ViewStack::Progress& progress = {});

// The spectrum split (--split spectrum): a SpectrumPartition over `comm`'s ranks, rank r
// holding part r (fwvr/partition.hpp). Preprocessing's exchange is one MPI_Alltoallv, each
// frame's sum one MPI_Reduce to rank 0, both under the bounded wait below; `stats` (optional)
// counts their time and the bytes this rank sent. Put it in SpectrumOptions::partition and
// make every renderer call on every rank:
//   options.partition = fwvr::mpi::spectrum_partition(MPI_COMM_WORLD, stats);
//   fwvr::FvrRenderer fvr(device, volume, options);       // each rank: its slab only
//   fwvr::Image img = fvr.render(view, geometry);          // rank 0: the image; others: 0 × 0
struct PartitionStats {
  double exchange_ms = 0, reduce_ms = 0;             // in the all-to-all / the reductions, waiting included
  std::size_t exchange_bytes = 0, reduce_bytes = 0;  // sent by this rank (to other ranks)
  std::size_t frames = 0;                            // reductions made
};
std::shared_ptr<const SpectrumPartition> spectrum_partition(MPI_Comm comm, std::shared_ptr<PartitionStats> stats = {});

// `mine` from every rank to `root`, in rank order (empty elsewhere): reports, timings.
std::vector<std::string> gather_strings(MPI_Comm comm, const std::string& mine, int root = 0);

// MPI_Barrier with the same bounded wait.
void barrier(MPI_Comm comm);

// Seconds a rank waits for the others at a collective step before it aborts the job
// (FWVR_MPI_TIMEOUT, default 300).
double timeout_seconds();

}  // namespace fwvr::mpi
