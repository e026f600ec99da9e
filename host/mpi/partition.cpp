// The spectrum split's transport: SpectrumPartition's collectives on MPI, each a
// nonblocking call completed under the job's bounded wait (wait.hpp).
#include <chrono>
#include <climits>
#include <complex>
#include <exception>

#include "fwvr/error.hpp"
#include "fwvr/mpi.hpp"
#include "mpi/wait.hpp"

namespace fwvr::mpi {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// MPI counts and displacements are ints: the exchange's blocks are refused beyond them.
std::vector<int> to_int_counts(const std::vector<std::size_t>& counts, std::vector<int>& displacements) {
  std::vector<int> out(counts.size());
  displacements.assign(counts.size(), 0);
  std::size_t at = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] > std::size_t(INT_MAX) || at > std::size_t(INT_MAX))
      fail(ErrorKind::Data, "spectrum split: the preprocessing exchange holds " + std::to_string(at + counts[i]) +
                                " complex values per rank, more than MPI's int counts (use more ranks)");
    out[i] = int(counts[i]);
    displacements[i] = int(at);
    at += counts[i];
  }
  return out;
}

}  // namespace

std::shared_ptr<const SpectrumPartition> spectrum_partition(MPI_Comm comm, std::shared_ptr<PartitionStats> stats) {
  auto partition = std::make_shared<SpectrumPartition>();
  MPI_Comm_rank(comm, &partition->part);
  MPI_Comm_size(comm, &partition->parts);
  if (!stats) stats = std::make_shared<PartitionStats>();
  const int me = partition->part;
  partition->all_to_all = [comm, stats, me](const std::complex<float>* send,
                                            const std::vector<std::size_t>& send_counts, std::complex<float>* recv,
                                            const std::vector<std::size_t>& recv_counts, bool failed) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<int> send_at, recv_at;
    std::vector<int> sc, rc;
    std::exception_ptr too_large;
    try {
      sc = to_int_counts(send_counts, send_at);
      rc = to_int_counts(recv_counts, recv_at);
    } catch (...) {
      too_large = std::current_exception();
    }
    // Whether any rank failed before the exchange: then nothing moves and every rank fails
    // (this one with its own error, if it has one).
    int local = failed || too_large ? 1 : 0, any = 0;
    MPI_Request request;
    if (MPI_Iallreduce(&local, &any, 1, MPI_INT, MPI_MAX, comm, &request) != MPI_SUCCESS)
      detail::abort_job(comm, "spectrum exchange", "MPI_Iallreduce failed");
    detail::wait(comm, request, "spectrum exchange");
    if (too_large) std::rethrow_exception(too_large);
    if (any) return false;
    if (MPI_Ialltoallv(send, sc.data(), send_at.data(), MPI_C_FLOAT_COMPLEX, recv, rc.data(), recv_at.data(),
                       MPI_C_FLOAT_COMPLEX, comm, &request) != MPI_SUCCESS)
      detail::abort_job(comm, "spectrum exchange", "MPI_Ialltoallv failed");
    detail::wait(comm, request, "spectrum exchange");
    stats->exchange_ms += ms_since(t0);
    for (std::size_t q = 0; q < send_counts.size(); ++q)
      if (int(q) != me) stats->exchange_bytes += send_counts[q] * sizeof(std::complex<float>);
    return true;
  };
  partition->sum_to_root = [comm, stats, me](std::complex<float>* slice, std::size_t n) {
    const auto t0 = std::chrono::steady_clock::now();
    if (2 * n > std::size_t(INT_MAX))
      fail(ErrorKind::Data, "spectrum split: a slice of " + std::to_string(n) + " values exceeds MPI's int counts");
    auto* values = reinterpret_cast<float*>(slice);
    MPI_Request request;
    const int rc = me == 0 ? MPI_Ireduce(MPI_IN_PLACE, values, int(2 * n), MPI_FLOAT, MPI_SUM, 0, comm, &request)
                           : MPI_Ireduce(values, nullptr, int(2 * n), MPI_FLOAT, MPI_SUM, 0, comm, &request);
    if (rc != MPI_SUCCESS) detail::abort_job(comm, "slice reduction", "MPI_Ireduce failed");
    detail::wait(comm, request, "slice reduction");
    stats->reduce_ms += ms_since(t0);
    if (me != 0) stats->reduce_bytes += n * sizeof(std::complex<float>);
    ++stats->frames;
  };
  partition->all_reduce = [comm](double* values, std::size_t n, SpectrumPartition::Reduce op) {
    if (n > std::size_t(INT_MAX))
      fail(ErrorKind::Data, "spectrum split: a reduction of " + std::to_string(n) + " values exceeds MPI's int counts");
    const MPI_Op mpi_op = op == SpectrumPartition::Reduce::sum   ? MPI_SUM
                          : op == SpectrumPartition::Reduce::min ? MPI_MIN
                                                                 : MPI_MAX;
    MPI_Request request;
    if (MPI_Iallreduce(MPI_IN_PLACE, values, int(n), MPI_DOUBLE, mpi_op, comm, &request) != MPI_SUCCESS)
      detail::abort_job(comm, "slab scan", "MPI_Iallreduce failed");
    detail::wait(comm, request, "slab scan");
  };
  return partition;
}

}  // namespace fwvr::mpi
