#!/usr/bin/env bash
# MPI scale-out: `mpirun -np K fwvr render VOLUME --views --split S` for K = 1..KMAX
# and S in SPLITS, on this machine (2 cores: K > 2 is oversubscribed, ranks share cores, so
# wall times there measure contention, not scaling). Per rank: peak RSS (/usr/bin/time), the
# resident set after preprocessing (the volume freed in the spectrum split), preprocessing,
# per-frame compute and communication, time in the job's collectives and the bytes sent.
# Writes OUT (JSON) and a table.
# Env: FWVR_CLI (build/fwvr), VOLUME (phantom:gaussians:512), VIEWS (8), KMAX (4),
#      SPLITS ("views spectrum"), ARGS (extra render flags), OUT.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli=${FWVR_CLI:-$root/build/fwvr}
vol=${VOLUME:-phantom:gaussians:512}
out=${OUT:-$root/bench/results/mpi_scaling.json}
splits=${SPLITS:-views spectrum}
args=${ARGS:-}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/fwvr-mpibench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
[ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
n=${VIEWS:-8}
for i in $(seq 1 "$n"); do echo "$((i * 170 / n)) $((i * 37))"; done > "$tmp/views.txt"
for split in $splits; do
  for k in $(seq 1 "${KMAX:-4}"); do
    # shellcheck disable=SC2016
    /usr/bin/time -f %e -o "$tmp/wall_${split}_$k" mpirun --oversubscribe -np "$k" bash -c 'exec /usr/bin/time -f %M -o '"$tmp"'/rss_'"${split}_$k"'_$OMPI_COMM_WORLD_RANK '"$cli"' render '"$vol"' --views '"$tmp"'/views.txt --split '"$split $args"' -o '"$tmp/k$k" < /dev/null > /dev/null
    mv "$tmp/k$k/timings.json" "$tmp/t_${split}_$k.json"
    rm -rf "$tmp/k$k"
  done
done
python3 - "$tmp" "${KMAX:-4}" "$out" "$vol" "$splits" "$args" "$root" <<'PY'
import json, os, platform, subprocess, sys
tmp, kmax, out, vol, splits, args = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5].split(), sys.argv[6]
sys.path.insert(0, os.path.join(sys.argv[7], "bench"))
from provenance import stamp
def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else 0.0
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.machine())
result = {**stamp(sys.argv[7]), "volume": vol, "flags": args, "cpu": cpu}
for split in splits:
    rows = []
    for k in range(1, kmax + 1):
        t = json.load(open(f"{tmp}/t_{split}_{k}.json"))
        ranks = t.get("ranks") or [dict(rank=0, preprocess=t["preprocess"], batch=t.get("batch"), mpi={},
                                        memory=t["memory"], frames=t["frames"], spectrum_split={}, views=[0, len(t["frames"])])]
        m = t["image"]["fft_size"]
        per = []
        for r in ranks:
            frames = r.get("frames") if split == "spectrum" else t["frames"][r["views"][0]:r["views"][1]]
            s = r.get("spectrum_split") or {}
            row = {"rank": r["rank"], "peak_rss_mib": int(open(f"{tmp}/rss_{split}_{k}_{r['rank']}").read()) / 1024,
                   "rss_after_preprocess_mib": r["memory"]["rss_after_preprocess_bytes"] / 2**20,
                   "preprocess_ms": r["preprocess"]["total_ms"], "views": len(frames),
                   "median_slice_ms": median(f["slice_ms"] for f in frames),
                   "median_ifft_ms": median(f.get("ifft_ms", 0) for f in frames),
                   "comm_ms": r["mpi"].get("comm_ms", 0.0), "comm_bytes": r["mpi"].get("comm_bytes", 0)}
            if split == "views" and r.get("batch"):
                row["ms_per_view"] = r["batch"]["ms_per_view"]
            if split == "spectrum":
                row.update({"median_frame_ms": median(f["total_ms"] for f in frames),
                            "median_reduce_ms": median(f.get("reduce_ms", 0) for f in frames),
                            "exchange_ms": s.get("exchange_ms", 0), "exchange_bytes": s.get("exchange_bytes", 0),
                            "reduce_bytes": s.get("reduce_bytes", 0)})
            per.append(row)
        frames = max(1, len(t["frames"]))
        rows.append({"ranks": k, "oversubscribed": k > 2, "job_wall_s": float(open(f"{tmp}/wall_{split}_{k}").read()),
                     "fft_size": m, "spectrum_bytes": t["spectrum"]["device_bytes"],
                     "slice_bytes": (m // 2 + 1) * m * 8,
                     "bytes_per_frame": sum(p.get("reduce_bytes", 0) for p in per) / frames,
                     "per_rank": per})
        print(f"--split {split}, K={k}{' (oversubscribed)' if k > 2 else ''}: job {rows[-1]['job_wall_s']:.1f} s, "
              f"{rows[-1]['bytes_per_frame'] / 2**20:.1f} MiB per frame")
        for p in per:
            extra = (f", frame {p['median_frame_ms']:.0f} ms (reduce {p['median_reduce_ms']:.0f}), exchange "
                     f"{p['exchange_ms']:.0f} ms / {p['exchange_bytes'] / 2**20:.0f} MiB") if split == "spectrum" else ""
            print(f"  rank {p['rank']}: peak RSS {p['peak_rss_mib']:.0f} MiB, after preprocessing "
                  f"{p['rss_after_preprocess_mib']:.0f} MiB, preprocess {p['preprocess_ms']:.0f} ms, slice "
                  f"{p['median_slice_ms']:.0f} ms{extra}")
    result[split] = rows
json.dump(result, open(out, "w"), indent=1)
PY
