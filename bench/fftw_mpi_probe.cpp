// FFTW-MPI's slab-decomposed 3-D r2c on a P³ real array, timed per rank: the alternative
// the spectrum split's preprocessing was weighed against (bench/results/mpi_scaling.md).
// Not built by CMake (an optional library): bench/fftw_mpi_probe.sh compiles and runs it.
//   mpirun -np K fftw_mpi_probe P [estimate|measure]
// Prints one JSON line from rank 0: P, K, plan and execute ms (max over ranks), the local
// array's bytes per rank and the bytes its transpose sends per rank.
#include <fftw3-mpi.h>
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  fftwf_mpi_init();
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const ptrdiff_t p = argc > 1 ? std::atol(argv[1]) : 256;
  const unsigned flags =
      (argc > 2 && std::strcmp(argv[2], "measure") == 0 ? FFTW_MEASURE : FFTW_ESTIMATE) | FFTW_MPI_TRANSPOSED_OUT;
  ptrdiff_t n0 = 0, start0 = 0, n1 = 0, start1 = 0;
  const ptrdiff_t local =
      fftwf_mpi_local_size_3d_transposed(p, p, p / 2 + 1, MPI_COMM_WORLD, &n0, &start0, &n1, &start1);
  float* data = fftwf_alloc_real(2 * local);
  auto now = [] { return std::chrono::steady_clock::now(); };
  auto t0 = now();
  fftwf_plan plan =
      fftwf_mpi_plan_dft_r2c_3d(p, p, p, data, reinterpret_cast<fftwf_complex*>(data), MPI_COMM_WORLD, flags);
  double plan_ms = std::chrono::duration<double, std::milli>(now() - t0).count();
  // The real slab: n0 planes of P rows of 2(P/2+1) floats (in-place padding).
  for (ptrdiff_t i = 0; i < n0 * p * 2 * (p / 2 + 1); ++i) data[i] = float((i * 2654435761u) % 1000) * 1e-3f;
  MPI_Barrier(MPI_COMM_WORLD);
  t0 = now();
  fftwf_execute(plan);
  double exec_ms = std::chrono::duration<double, std::milli>(now() - t0).count();
  double in[2] = {plan_ms, exec_ms}, worst[2];
  MPI_Reduce(in, worst, 2, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  if (rank == 0)
    std::printf(
        "{\"P\": %td, \"ranks\": %d, \"plan_ms\": %.1f, \"execute_ms\": %.1f, \"local_bytes\": %td, "
        "\"transpose_bytes_sent_per_rank\": %.0f}\n",
        p, size, worst[0], worst[1], ptrdiff_t(2 * local * sizeof(float)),
        double(2 * local * sizeof(float)) * double(size - 1) / double(size));
  fftwf_destroy_plan(plan);
  fftwf_free(data);
  fftwf_mpi_cleanup();
  MPI_Finalize();
  return 0;
}
