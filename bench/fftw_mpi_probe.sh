#!/usr/bin/env bash
# Compiles bench/fftw_mpi_probe.cpp (needs libfftw3-mpi-dev) and runs it for K = 1..KMAX on a
# P³ array (P = 630: the 512³ phantom at pad 0.2), one thread per rank. Prints JSON lines.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-fftwmpi.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
[ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpicxx -O2 -o "$tmp/probe" "$root/bench/fftw_mpi_probe.cpp" -lfftw3f_mpi -lfftw3f
for k in $(seq 1 "${KMAX:-2}"); do
  OMP_NUM_THREADS=1 mpirun --oversubscribe -np "$k" "$tmp/probe" "${P:-630}" "${PLANNER:-estimate}" < /dev/null
done
