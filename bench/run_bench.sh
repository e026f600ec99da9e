#!/usr/bin/env bash
# The benchmark suite: builds fwvr-bench if needed, runs every study, draws the charts (bench/plots.py)
# and writes REPORT.md (bench/summarize.py) from the JSON.
#   bench/run_bench.sh          full suite (<= 30 min on the 2-core VM; study times in suite_timing.json;
#                               refreshes the README's headline numbers when the results go to bench/results)
#   bench/run_bench.sh --quick  CI smoke (<= 3 min): *_quick.json, *_quick.png, REPORT_quick.md
# --device SEL and --data DIR go to every study. Environment: BUILD_DIR (default build-bench, configured
# Release if new), JOBS (make parallelism, default 2), BENCH (comma-separated subset of: fvr table1
# peers compact interp scaling stability stream), RESULTS_DIR (default bench/results; a scratch directory
# keeps noisy runs away from the published numbers). Peers (plastimatch, FINUFFT) come from
# scripts/install-peers.sh, missing ones are reported as skipped; the FINUFFT venv is BUILD_DIR/peers-venv
# (FWVR_PEERS_PYTHON overrides).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
results="${RESULTS_DIR:-$root/bench/results}"
quick=false
common=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=true ;;
    --device | --data) common+=("$1" "${2:?$1 needs a value}"); shift ;;
    --device=* | --data=*) common+=("$1") ;;
    -h | --help) sed -n '2,12p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_bench.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
# In the order they run: cheap and central ones first.
suite=(fvr table1 peers compact interp scaling stability stream tolerance)
wanted() { [[ -z "${BENCH:-}" || ",$BENCH," == *",$1,"* ]]; }

if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DFWVR_BUILD_TESTS=OFF >/dev/null
fi
make -C "$build" -j"${JOBS:-2}" fwvr_bench >/dev/null
bin="$build/bench/fwvr-bench"
py="${FWVR_PEERS_PYTHON:-}"
[[ -z "$py" && -x "$build/peers-venv/bin/python" ]] && py="$build/peers-venv/bin/python"
mkdir -p "$results"

timing="" status=0 start=$SECONDS
for study in "${suite[@]}"; do
  wanted "$study" || continue
  args=("$study" --out "$results" "${common[@]}")
  $quick && args+=(--quick)
  ! $quick && [[ "$study" == fvr ]] && args+=(--all-devices)  # the cross-device table, full run only
  [[ "$study" == peers && -n "$py" ]] && args+=(--python "$py")
  log=/dev/null
  ! $quick && [[ "$study" == interp ]] && log="$results/interp_bench.log"  # the console summary of Figs. 3-5
  echo "=== [$(date -u +%H:%M:%S) +$((SECONDS - start))s] fwvr-bench ${args[*]}"
  t0=$SECONDS rc=0
  "$bin" "${args[@]}" 2> >(tee "$log" >&2) || rc=$?
  echo "=== $study: exit $rc after $((SECONDS - t0))s"
  [[ $rc -ne 0 ]] && status=$rc
  timing+="${timing:+,}{\"program\":\"fwvr-bench $study\",\"exit\":$rc,\"seconds\":$((SECONDS - t0))}"
done
total=$((SECONDS - start))
echo "=== suite: ${total}s ($((total / 60))m$((total % 60))s), exit $status"
sfx="" && $quick && sfx=_quick
if [[ -z "${BENCH:-}" ]]; then  # a subset's time is not the suite's
  printf '{"generated":"%s","quick":%s,"total_seconds":%d,"exit":%d,"programs":[%s]}\n' \
    "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "$quick" "$total" "$status" "$timing" >"$results/suite_timing$sfx.json"
fi
qflag=() && $quick && qflag=(--quick)
/usr/bin/python3 "$root/bench/plots.py" "$results" "${qflag[@]}" || status=$?
readme=() && [[ "$results" -ef "$root/bench/results" ]] && ! $quick && readme=("$root/README.md")
/usr/bin/python3 "$root/bench/summarize.py" "$results" "${readme[@]}" "${qflag[@]}" || status=$?
exit $status
