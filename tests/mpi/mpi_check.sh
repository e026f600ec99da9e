#!/usr/bin/env bash
# The MPI layer's checks (CTest, registered when built with FWVR_MPI), on the 64³ Gaussians
# phantom, whose FFT sizes the suite already uses:
#   batch   render --views under mpirun -np 1, 2, 3 (FVR; FWVR levels 0 and 1 at -np 2 and 3): each view's
#           .npy is byte-identical to the single process's (cmp), timings.json has every rank
#   spectrum render --split spectrum under -np 1, 2, 3 (FVR at each K; FWVR levels 0 and 1, int16
#           and es8 at one K each): each view's .npy is byte-identical to the single process's
#           (every point is computed by exactly one rank, so the sums add zeros), rank 0 alone
#           writes, timings.json has every rank's exchange and reduction and rank 0's frames
#   stack   precompute under -np 2, 3: the .fwvs file is byte-identical
#   badfile a missing volume file on rank 1 of 2 (rank 0 renders the phantom): exit 3 within 30 s, one line naming rank and file,
#           no output left; the same for a memory plan refused on rank 1 only (views split,
#           and spectrum split: in its preprocessing), and for an output file rank 1 cannot
#           write (the line names the view's index in the job)
#   killed  rank 1 of 2 SIGKILLed mid-batch: non-zero exit within 30 s of the signal, the
#           launcher names the rank (OpenMPI ends the job when a rank dies); views split, then
#           spectrum split (rank 1 dies between two slice reductions)
#   hang    rank 1 of 2 stopped (SIGSTOP) mid-batch: FWVR_MPI_TIMEOUT=5 ends the job with
#           rank 0's line within 30 s of the signal; both splits
# Usage: mpi_check.sh FWVR_CLI CASE
set -euo pipefail
cli=$1
case_name=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-mpi.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
export FWVR_FFTW_PLANNER=estimate
[ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run_mpi() { local k=$1; shift; mpirun --oversubscribe -np "$k" "$@"; }
vol=phantom:gaussians:64
printf '90 0\n45 30\n10 200\n135 77\n170 310\n' > "$tmp/views.txt"

fail() { echo "mpi_check $case_name: $*" >&2; exit 1; }
# Runs "$@" with its output kept aside (progress lines), shown only if it fails.
quiet() { "$@" > "$tmp/log" 2>&1 || { cat "$tmp/log" >&2; fail "failed: $*"; }; }
same_views() {  # dir_a dir_b: every view file byte-identical
  local n=0
  for f in "$1"/view_*.npy; do
    cmp -s "$f" "$2/$(basename "$f")" || fail "$2/$(basename "$f") differs from the single process's"
    n=$((n + 1))
  done
  [ "$n" -eq 5 ] || fail "$1 holds $n views, expected 5"
  [ "$(ls "$2"/view_*.npy | wc -l)" -eq 5 ] || fail "$2 does not hold 5 views"
}
ranks_in() { python3 -c "import json,sys; print(len(json.load(open(sys.argv[1])).get('ranks', [0])))" "$1"; }
# Runs "$@"; fails unless it ends with a non-zero status within 30 s of the failure: the
# epoch second in $tmp/failed_at when the case writes one (the signal), else its start.
bounded() {
  date +%s > "$tmp/started_at"
  set +e
  timeout 120 "$@" > "$tmp/out.txt" 2> "$tmp/err.txt"
  rc=$?
  set -e
  local end from
  end=$(date +%s)
  from=$(cat "$tmp/failed_at" 2> /dev/null || cat "$tmp/started_at")
  elapsed=$((end - from))
  cat "$tmp/err.txt" >&2
  [ "$rc" -ne 0 ] || fail "exit 0, expected a failure"
  [ "$rc" -ne 124 ] || fail "still running after 120 s (a hang)"
  [ "$elapsed" -le 30 ] || fail "ended ${elapsed} s after the failure, more than 30 s"
}

case $case_name in
  batch)
    # FVR at -np 1, 2, 3; each FWVR level (64³: levels 0 and 1) at one K, to keep the case short.
    for run in "fvr:1 2 3" "fwvr --level 0:2" "fwvr --level 1:3"; do
      method=${run%%:*}
      # shellcheck disable=SC2086
      quiet "$cli" render $vol --views "$tmp/views.txt" --method $method -o "$tmp/ref"
      for k in ${run#*:}; do
        # shellcheck disable=SC2086
        quiet run_mpi "$k" "$cli" render $vol --views "$tmp/views.txt" --method $method -o "$tmp/k$k"
        same_views "$tmp/ref" "$tmp/k$k"
        [ "$(ranks_in "$tmp/k$k/timings.json")" -eq "$k" ] || [ "$k" -eq 1 ] || fail "timings.json lacks $k ranks"
        rm -rf "$tmp/k$k"
      done
      echo "batch --method $method: -np ${run#*:} byte-identical to one process"
      rm -rf "$tmp/ref"
    done
    ;;
  spectrum)
    for run in "fvr:1 2 3" "fwvr --level 0:2" "fwvr --level 1:3" "fvr --precision int16:2" "fvr --kernel es8:3"; do
      method=${run%%:*}
      # shellcheck disable=SC2086
      quiet "$cli" render $vol --views "$tmp/views.txt" --method $method -o "$tmp/ref"
      for k in ${run#*:}; do
        # shellcheck disable=SC2086
        quiet run_mpi "$k" "$cli" render $vol --views "$tmp/views.txt" --method $method --split spectrum -o "$tmp/k$k"
        same_views "$tmp/ref" "$tmp/k$k"
        if [ "$k" -gt 1 ]; then
          python3 - "$tmp/k$k/timings.json" "$k" <<'PY' || fail "-np $k: timings.json is not a spectrum split's"
import json, sys
t, k = json.load(open(sys.argv[1])), int(sys.argv[2])
assert t["split"] == "spectrum" and len(t["frames"]) == 5 and len(t["ranks"]) == k
for r in t["ranks"]:
    s = r["spectrum_split"]
    assert s["frames"] == 5 and s["exchange_bytes"] > 0, s
    assert (s["reduce_bytes"] > 0) == (r["rank"] != 0), s
PY
        fi
        rm -rf "$tmp/k$k"
      done
      echo "spectrum --method $method: -np ${run#*:} byte-identical to one process"
      rm -rf "$tmp/ref"
    done
    ;;
  stack)
    # 45°/90° with the default pole refinement: 5 rings, mirrored and directly rendered nodes.
    quiet "$cli" precompute $vol --dtheta 45 --dphi 90 -o "$tmp/ref.fwvs"
    for k in 2 3; do
      quiet run_mpi "$k" "$cli" precompute $vol --dtheta 45 --dphi 90 -o "$tmp/k$k.fwvs"
      cmp "$tmp/ref.fwvs" "$tmp/k$k.fwvs" || fail "-np $k: the stack differs from the single process's"
    done
    echo "stack: -np 2, 3 byte-identical to one process"
    ;;
  badfile)
    # shellcheck disable=SC2016
    bounded mpirun --oversubscribe -np 2 bash -c \
      'v='"$vol"'; [ "$OMPI_COMM_WORLD_RANK" = 1 ] && v='"$tmp"'/missing.npy; exec '"$cli"' render "$v" --views '"$tmp"'/views.txt -o '"$tmp"'/out'
    [ "$rc" -eq 3 ] || fail "exit $rc, expected 3 (bad input data or file)"
    [ "$(grep -c '^fwvr:' "$tmp/err.txt")" -eq 1 ] || fail "expected one fwvr: line on stderr"
    grep -q '^fwvr: rank 1: .*missing.npy' "$tmp/err.txt" || fail "the line does not name rank 1 and the file"
    [ ! -e "$tmp/out" ] || fail "a partial output directory was left"
    echo "badfile: exit 3 after ${elapsed} s"
    # The memory plan refused on rank 1 alone (its limit as if its node had 1 MiB free). With
    # --split spectrum each rank plans its own slab in preprocessing, and rank 1 still joins the
    # exchange, so rank 0 does not wait for it.
    for split in views spectrum; do
      rm -f "$tmp/failed_at"
      # shellcheck disable=SC2016
      bounded mpirun --oversubscribe -np 2 bash -c \
        '[ "$OMPI_COMM_WORLD_RANK" = 1 ] && export FWVR_MEMORY_LIMIT_MB=1; exec '"$cli"' render '"$vol"' --views '"$tmp"'/views.txt --split '"$split"' -o '"$tmp"'/out'
      [ "$(grep -c '^fwvr:' "$tmp/err.txt")" -eq 1 ] || fail "expected one fwvr: line on stderr"
      grep -q '^fwvr: rank 1: .*FWVR_MEMORY_LIMIT_MB' "$tmp/err.txt" || fail "the line does not name rank 1's memory limit"
      [ ! -e "$tmp/out" ] || fail "a partial output directory was left"
      echo "memory limit on rank 1, --split $split: exit $rc after ${elapsed} s"
    done
    # An output rank 1 cannot write (view 4 is a directory in an existing output directory):
    # the line names the view by its index in the job, every rank's views are removed again.
    mkdir -p "$tmp/out/view_0004.npy"
    bounded mpirun --oversubscribe -np 2 "$cli" render $vol --views "$tmp/views.txt" -o "$tmp/out"
    [ "$(grep -c '^fwvr:' "$tmp/err.txt")" -eq 1 ] || fail "expected one fwvr: line on stderr"
    grep -q '^fwvr: rank 1: view 4 (theta 170' "$tmp/err.txt" || fail "the line does not name rank 1 and view 4"
    [ "$(ls "$tmp/out")" = view_0004.npy ] || fail "views of the failed run were left: $(ls "$tmp/out")"
    echo "unwritable output on rank 1: exit $rc after ${elapsed} s"
    ;;
  killed | hang)
    for i in $(seq 1 300); do echo "$((i % 180)) $i"; done > "$tmp/many.txt"
    signal=KILL
    [ "$case_name" = hang ] && signal=STOP
    # Rank 1 (views 150..299) signals itself ($$ is the process that becomes fwvr) once its
    # tenth view is written, so it dies mid-batch.
    # shellcheck disable=SC2016
    # The watchdog's limit only for the hang: a killed rank must end the job by itself.
    limit=300
    [ "$case_name" = hang ] && limit=5
    # Views split: rank 1 renders views 150..299; spectrum split: rank 0 writes every view.
    for split in "views 0160" "spectrum 0010"; do
      rm -rf "$tmp/out" "$tmp/failed_at"
      FWVR_MPI_TIMEOUT=$limit bounded mpirun --oversubscribe -np 2 bash -c \
        'if [ "$OMPI_COMM_WORLD_RANK" = 1 ]; then (until [ -e '"$tmp"'/out/view_'"${split#* }"'.npy ]; do sleep 0.05; done;
         date +%s > '"$tmp"'/failed_at; kill -'"$signal"' $$) & fi; exec '"$cli"' render '"$vol"' --views '"$tmp"'/many.txt --split '"${split% *}"' -o '"$tmp"'/out'
      if [ "$case_name" = hang ]; then
        grep -q '^fwvr: rank 0: .*no answer from the other ranks' "$tmp/err.txt" || fail "rank 0 did not report the hang"
      else
        grep -qi 'signal 9\|killed' "$tmp/err.txt" || fail "nothing names the killed rank"
      fi
      echo "$case_name, --split ${split% *}: exit $rc ${elapsed} s after the signal"
    done
    ;;
  *) fail "unknown case" ;;
esac
