#!/usr/bin/env bash
# Builds fwvr-bench (if needed) in build-bench/ and runs the FVR stage suite (issue 2).
#   bench/run_bench.sh            full suite: bench/results/fvr_stages.json + REPORT.md section
#   bench/run_bench.sh --quick    CI smoke (< 60 s warm): bench/results/fvr_stages_quick.json
# Extra arguments go to fwvr-bench (--device SEL, --views N, --data DIR, --json-out FILE, ...).
# BUILD_DIR overrides the build directory; JOBS the make parallelism (default 2: the
# machine's 2 cores are shared).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DFWVR_BUILD_TESTS=OFF >/dev/null
fi
make -C "$build" -j"${JOBS:-2}" fwvr_bench >/dev/null
exec "$build/bench/fwvr-bench" "$@"
