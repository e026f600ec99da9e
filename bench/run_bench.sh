#!/usr/bin/env bash
# Builds the benchmarks (if needed) in build-bench/ and runs them:
#   fwvr-bench   FVR stage suite (issue 2): bench/results/fvr_stages.json + REPORT.md section
#   fwvr-table1  the paper's Table I for FWVR (issue 3): bench/results/fwvr_table1.json + REPORT.md section
#   bench/run_bench.sh            full suite
#   bench/run_bench.sh --quick    CI smoke (< 60 s warm; fwvr-table1 --quick alone < 20 s):
#                                 *_quick.json, REPORT.md untouched
# Extra arguments go to fwvr-bench (--device SEL, --views N, --data DIR, --json-out FILE, ...);
# fwvr-table1 gets only --quick, --device and --data from them. BENCH=fvr or BENCH=table1 runs
# one program only. BUILD_DIR overrides the build directory; JOBS the make parallelism
# (default 2: the machine's 2 cores are shared).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
which="${BENCH:-all}"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DFWVR_BUILD_TESTS=OFF >/dev/null
fi
make -C "$build" -j"${JOBS:-2}" fwvr_bench fwvr_table1 >/dev/null

table1_args=()
args=("$@")
for ((i = 0; i < ${#args[@]}; ++i)); do
  case "${args[i]}" in
    --quick | --device=* | --data=*) table1_args+=("${args[i]}") ;;
    --device | --data) table1_args+=("${args[i]}" "${args[i + 1]:-}"); i=$((i + 1)) ;;
  esac
done

if [[ "$which" == all || "$which" == fvr ]]; then
  "$build/bench/fwvr-bench" "$@"
fi
if [[ "$which" == all || "$which" == table1 ]]; then
  "$build/bench/fwvr-table1" "${table1_args[@]+"${table1_args[@]}"}"
fi
