#!/usr/bin/env bash
# MPI scale-out (issue 16): `mpirun -np K fwvr render VOLUME --views` for K = 1..KMAX on this
# machine (2 cores: K > 2 is oversubscribed, ranks share cores, so wall times there measure
# contention, not scaling). Per rank: peak RSS (/usr/bin/time), preprocessing, per-frame
# compute, time in the job's collectives and the bytes sent. Writes OUT (JSON) and a table.
# Env: FWVR_CLI (build/fwvr), VOLUME (phantom:gaussians:512), VIEWS (8), KMAX (4), OUT.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli=${FWVR_CLI:-$root/build/fwvr}
vol=${VOLUME:-phantom:gaussians:512}
out=${OUT:-$root/bench/results/mpi_scaling.json}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-mpibench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
[ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
n=${VIEWS:-8}
for i in $(seq 1 "$n"); do echo "$((i * 170 / n)) $((i * 37))"; done > "$tmp/views.txt"
for k in $(seq 1 "${KMAX:-4}"); do
  # shellcheck disable=SC2016
  /usr/bin/time -f %e -o "$tmp/wall_$k" mpirun --oversubscribe -np "$k" bash -c 'exec /usr/bin/time -f %M -o '"$tmp"'/rss_'"$k"'_$OMPI_COMM_WORLD_RANK '"$cli"' render '"$vol"' --views '"$tmp"'/views.txt -o '"$tmp/k$k" > /dev/null
  mv "$tmp/k$k/timings.json" "$tmp/t_$k.json"
  rm -rf "$tmp/k$k"
done
python3 - "$tmp" "${KMAX:-4}" "$out" "$vol" <<'PY'
import json, sys
tmp, kmax, out, vol = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
rows = []
for k in range(1, kmax + 1):
    t = json.load(open(f"{tmp}/t_{k}.json"))
    ranks = t.get("ranks") or [{"rank": 0, "preprocess": t["preprocess"], "batch": t["batch"], "mpi": {}}]
    m = t["image"]["fft_size"]
    per = []
    for r in ranks:
        lo, hi = r.get("views", [0, len(t["frames"])])
        med = lambda key: sorted(f[key] for f in t["frames"][lo:hi])[(hi - lo) // 2]
        per.append({"rank": r["rank"], "peak_rss_mib": int(open(f"{tmp}/rss_{k}_{r['rank']}").read()) / 1024,
                    "preprocess_ms": r["preprocess"]["total_ms"], "views": hi - lo,
                    "batch_wall_ms": r["batch"]["wall_ms"], "ms_per_view": r["batch"]["ms_per_view"],
                    "median_slice_ms": med("slice_ms"), "median_ifft_ms": med("ifft_ms"),
                    "comm_ms": r["mpi"].get("comm_ms", 0.0), "comm_bytes": r["mpi"].get("comm_bytes", 0)})
    rows.append({"ranks": k, "oversubscribed": k > 2, "job_wall_s": float(open(f"{tmp}/wall_{k}").read()),
                 "fft_size": m, "spectrum_bytes": t["spectrum"]["device_bytes"],
                 # per frame: views mode moves nothing; a spectrum split would reduce one
                 # (M/2+1)·M float2 slice from every rank but the root
                 "bytes_per_frame_views": 0, "bytes_per_frame_spectrum_model": (k - 1) * (m // 2 + 1) * m * 8,
                 "per_rank": per})
    print(f"K={k}{' (oversubscribed)' if k > 2 else ''}: job {rows[-1]['job_wall_s']:.1f} s")
    for p in per:
        print(f"  rank {p['rank']}: RSS {p['peak_rss_mib']:.0f} MiB, preprocess {p['preprocess_ms']:.0f} ms, "
              f"{p['views']} views at {p['ms_per_view']:.1f} ms, collectives {p['comm_ms']:.1f} ms / {p['comm_bytes']} B")
json.dump({"volume": vol, "runs": rows}, open(out, "w"), indent=1)
PY
