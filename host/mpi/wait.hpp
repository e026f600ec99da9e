#pragma once
// The watchdog of every collective in fwvr_mpi: nonblocking MPI calls completed by polling,
// so a rank that never answers (killed, stuck) ends the job after a bounded wait instead of
// a hang.
#include <mpi.h>

namespace fwvr::mpi::detail {

// Completes `request`. An MPI error, or no completion within timeout_seconds(), prints one
// line naming `what` and this rank, then MPI_Abort(comm, 1): the job cannot go on.
void wait(MPI_Comm comm, MPI_Request& request, const char* what);
// One line on stderr and MPI_Abort(comm, 1).
[[noreturn]] void abort_job(MPI_Comm comm, const char* what, const char* why);

}  // namespace fwvr::mpi::detail
