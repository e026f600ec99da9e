#pragma once
// The CLI's view of an MPI job (`mpirun -np K fwvr render --views ... | precompute`): rank,
// size, the status agreement of each step, the static share. Built without FWVR_MPI, or run
// without mpirun, it is one rank of one and every call is the plain single-process one.
#include <cstddef>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/run_outputs.hpp"
#include "fwvr/error.hpp"
#include "fwvr/interp.hpp"
#include "fwvr/partition.hpp"

namespace fwvr::cli::cluster {

// main()'s guard: MPI_Init when built with MPI and launched by mpirun (its environment),
// MPI_Finalize at the end.
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

int rank();
int size();
inline bool primary() { return rank() == 0; }

// An error every rank threw together (the agreement of a step): rank 0 alone prints it.
class Agreed : public Error {
 public:
  explicit Agreed(const Error& e) : Error(e) {}
};

// Runs `f` on this rank; then, in a job, every rank learns whether any failed and throws
// the first failure as Agreed.
void step(const std::function<void()>& f);
// After an Agreed failure: this rank's files go, then (rank 0 last) its directories.
void discard_outputs(RunOutputs& outputs);

struct Range {
  std::size_t begin = 0, end = 0;
};
Range share(std::size_t n);  // this rank's static share of n equal-cost items

// An error of render_many over this rank's share, with the view renumbered to the job's
// index (fwvr::mpi::renumber_view; unchanged without a job).
Error in_job_terms(const Error& e, std::size_t share_begin);

// `mine` from every rank, in rank order, on rank 0 (empty elsewhere; {mine} without a job).
std::vector<std::string> gather(const std::string& mine);

// This rank's time in the job's collectives (agreements, gathers: the wait for the other
// ranks included) and the bytes it sent in them.
double comm_ms();
std::size_t comm_bytes();

// --split spectrum: the job's spectrum partition (rank r holds part r; null without a job of
// more than one rank), and what its collectives cost this rank so far.
std::shared_ptr<const SpectrumPartition> spectrum_partition();
struct SplitStats {
  double exchange_ms = 0, reduce_ms = 0;
  std::size_t exchange_bytes = 0, reduce_bytes = 0, frames = 0;
};
SplitStats split_stats();

// ViewStack::build over the job (fwvr::mpi::build_stack): the whole stack on rank 0.
ViewStack build_stack(FwvrRenderer& renderer, const Volume& volume, const ImageGeometry& geometry,
                      const StackOptions& options, const ViewStack::Progress& progress);

}  // namespace fwvr::cli::cluster
