#!/usr/bin/env bash
# The benchmark suite, end to end: builds the bench programs (if needed) and runs each.
#   bench/run_bench.sh            full suite: bench/results/*.json, charts and REPORT.md sections
#                                 (budget <= 30 min on the 2-core VM; the measured time of each
#                                 program is written to bench/results/suite_timing.json)
#   bench/run_bench.sh --quick    CI smoke (budget <= 3 min): every program that has a --quick
#                                 mode runs it (*_quick.json; REPORT.md untouched); programs
#                                 without one are listed as skipped
# Other arguments: --device SEL and --data DIR go to every program whose --help offers them.
# Environment:
#   BUILD_DIR   build directory (default build-bench; configured Release if new)
#   JOBS        make parallelism (default 2: the machine's 2 cores are shared)
#   BENCH       comma-separated subset to run, of: fvr table1 pareto peers compact interp
#               scaling stability stream (default: all that bench/CMakeLists.txt defines)
# Peers (plastimatch, FINUFFT) come from scripts/install-peers.sh; missing ones are skipped by
# fwvr-peers, never faked. The FINUFFT venv is BUILD_DIR/peers-venv (FWVR_PEERS_PYTHON overrides).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
subset="${BENCH:-all}"
quick=false
device="" data=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=true ;;
    --device) device="${2:?--device needs a value}"; shift ;;
    --device=*) device="${1#--device=}" ;;
    --data) data="${2:?--data needs a value}"; shift ;;
    --data=*) data="${1#--data=}" ;;
    -h | --help) sed -n '2,18p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_bench.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done

# key:cmake-target:executable, in the order they run (cheap and central ones first).
suite=(fvr:fwvr_bench:fwvr-bench table1:fwvr_table1:fwvr-table1 pareto:fwvr_pareto:fwvr-pareto
       peers:fwvr_peers:fwvr-peers compact:compact_bench:compact-bench interp:fwvr_interp_bench:fwvr-interp-bench
       scaling:fwvr_scaling:fwvr-scaling stability:fwvr_stability:fwvr-stability stream:fwvr_stream_bench:fwvr-stream-bench)
defined() { grep -Eq "^[[:space:]]*fwvr_add_bench\($1[[:space:]]" "$root/bench/CMakeLists.txt"; }
wanted() { [[ "$subset" == all || ",$subset," == *",$1,"* ]]; }

targets=()
for entry in "${suite[@]}"; do
  IFS=: read -r key target exe <<<"$entry"
  if wanted "$key" && defined "$target"; then targets+=("$target"); fi
done
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DFWVR_BUILD_TESTS=OFF >/dev/null
fi
[[ ${#targets[@]} -gt 0 ]] && make -C "$build" -j"${JOBS:-2}" "${targets[@]}" >/dev/null

py="${FWVR_PEERS_PYTHON:-}"
[[ -z "$py" && -x "$build/peers-venv/bin/python" ]] && py="$build/peers-venv/bin/python"

results="$root/bench/results"
timing="[]"
start=$SECONDS
status=0
for entry in "${suite[@]}"; do
  IFS=: read -r key target exe <<<"$entry"
  wanted "$key" || continue
  if ! defined "$target"; then
    [[ "$subset" != all ]] && echo "run_bench.sh: $key: no target $target in bench/CMakeLists.txt: skipped"
    continue
  fi
  bin="$build/bench/$exe"
  if [[ ! -x "$bin" ]]; then  # a target added to bench/CMakeLists.txt after the build above
    echo "=== $exe: not built (target added after this run's build?): skipped"
    continue
  fi
  help="$("$bin" --help 2>&1 || true)"
  offers() { grep -q -- "$1" <<<"$help"; }
  args=()
  if $quick; then
    if ! offers --quick; then echo "=== $exe: no --quick mode: skipped in the smoke run"; continue; fi
    args+=(--quick)
  fi
  [[ -n "$device" ]] && offers --device && args+=(--device "$device")
  [[ -n "$data" ]] && offers --data && args+=(--data "$data")
  # Full run only: the cross-device table of the per-frame benchmark.
  [[ "$key" == fvr ]] && ! $quick && args+=(--all-devices)
  [[ "$key" == peers && -n "$py" ]] && args+=(--python "$py")
  echo "=== [$(date -u +%H:%M:%S) +$((SECONDS - start))s] $exe ${args[*]}"
  t0=$SECONDS
  rc=0
  "$bin" "${args[@]}" || rc=$?
  dt=$((SECONDS - t0))
  echo "=== $exe: exit $rc after ${dt}s"
  [[ $rc -ne 0 ]] && status=$rc
  timing="${timing%]}$([[ "$timing" == "[]" ]] || echo ,){\"program\":\"$exe\",\"args\":\"${args[*]}\",\"exit\":$rc,\"seconds\":$dt}]"
done
total=$((SECONDS - start))
echo "=== suite: ${total}s ($((total / 60))m$((total % 60))s), exit $status"
suffix=""
if $quick; then suffix=_quick; fi
out="$results/suite_timing$suffix.json"
if [[ "$subset" == all ]]; then  # a subset's time is not the suite's
  printf '{"generated":"%s","quick":%s,"total_seconds":%d,"exit":%d,"programs":%s}\n' \
    "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "$quick" "$total" "$status" "$timing" >"$out.tmp" && mv "$out.tmp" "$out"
fi
# A full run also refreshes the REPORT.md preamble and the README's headline numbers from the
# JSON just written (a smoke run leaves both alone).
if ! $quick && [[ "$subset" == all ]]; then
  /usr/bin/python3 "$root/bench/summarize.py" "$results" "$root/README.md" || status=$?
fi
exit $status
