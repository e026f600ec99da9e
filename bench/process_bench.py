#!/usr/bin/env python3
"""Whole-process cost as users pay it, in a few minutes instead of the peers study's
quarter hour: one view, and the cost per extra view, of `fwvr render` against plastimatch's
exact DRR, every command a fresh process, the tools interleaved round by round so that the
host's drift hits all alike. Any number of fwvr builds can be measured side by side (a
baseline against the working tree); ratios are taken between medians of the same run.

  one view:       fwvr render VOL --view LL --size 512x512 -o one.png
                  plastimatch drr ... -a 1
  per extra view: (median T(N) - median T(1)) / (N - 1), fwvr with --views (theta 90,
                  phi 360 k / N: plastimatch's gantry orbit), plastimatch with -a N

fwvr plans its spectrum for the views of the run (the default), so T(N) - T(1) also holds
the larger spectrum's extra preprocessing; the in-process frame (--json batch.ms_per_view of
an N-view run) is reported beside it.

Usage: bench/process_bench.py VOLUME.mha [--fwvr NAME=PATH ...] [--rounds R] [--views N]
                              [--out FILE.json]
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from provenance import stamp  # noqa: E402

# plastimatch's near-parallel geometry, as bench/study_peers.cpp runs it.
PLASTIMATCH = ["plastimatch", "drr", "-A", "cpu", "-i", "exact", "-P", "none", "--sad", "100000", "--sid", "100200",
               "-z", "513.024 513.024", "-r", "512 512", "-t", "pfm", "-y", "0"]


def run(cmd):
    start = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ms = (time.perf_counter() - start) * 1000
    if done.returncode != 0:
        sys.exit(f"process_bench: exit {done.returncode} of {' '.join(cmd)}: {done.stderr.strip()}")
    return ms


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("volume")
    ap.add_argument("--fwvr", action="append", default=[], help="NAME=PATH of an fwvr CLI (default: this build)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--views", type=int, default=100)
    ap.add_argument("--out", default=os.path.join(root, "bench", "results", "process_bench.json"))
    a = ap.parse_args()
    builds = dict(s.split("=", 1) for s in a.fwvr) or {"fwvr": os.path.join(root, "build", "fwvr")}
    have_plastimatch = shutil.which("plastimatch") is not None
    work = tempfile.mkdtemp(prefix="fwvr-procbench.")
    try:
        orbit = {}
        for n in (1, a.views):
            orbit[n] = os.path.join(work, f"orbit_{n}.txt")
            with open(orbit[n], "w") as f:
                f.writelines(f"90 {360.0 * k / n:.6g}\n" for k in range(n))

        def commands(tool, path, n, kind):
            out = os.path.join(work, "out")
            shutil.rmtree(out, ignore_errors=True)
            if tool == "plastimatch":
                os.makedirs(out)
                return PLASTIMATCH + ["-N", f"{360.0 / n:.6g}", "-a", str(n), "-O", out + "/drr", "-I", a.volume]
            if kind == "one":
                return [path, "render", a.volume, "--view", "LL", "--size", "512x512", "-o", out + ".png"]
            return [path, "render", a.volume, "--views", orbit[n], "--size", "512x512", "-o", out + "/"]

        tools = list(builds) + (["plastimatch"] if have_plastimatch else [])
        times = {t: {"one": [], 1: [], a.views: []} for t in tools}
        for r in range(a.rounds):
            for kind in ("one", 1, a.views):
                for i in range(len(tools)):
                    tool = tools[(i + r) % len(tools)]  # a rotating order
                    n = 1 if kind == "one" else kind
                    times[tool][kind].append(run(commands(tool, builds.get(tool), n, kind)))
            print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
        frames = {}
        for name, path in builds.items():
            out = os.path.join(work, "json")
            shutil.rmtree(out, ignore_errors=True)
            j = json.loads(subprocess.run([path, "render", a.volume, "--views", orbit[a.views], "--size", "512x512",
                                           "-o", out + "/", "--json"], capture_output=True, text=True,
                                          check=True).stdout)
            frames[name] = {"ms_per_view": j["batch"]["ms_per_view"],
                            "median_frame_ms": statistics.median(f["total_ms"] for f in j["frames"]),
                            "preprocess_ms": j["process"]["phases_ms"]["preprocess"],
                            "process_phases_ms": j["process"]["phases_ms"]}
    finally:
        shutil.rmtree(work, ignore_errors=True)

    med = {t: {str(k): statistics.median(v) for k, v in d.items()} for t, d in times.items()}
    per_view = {t: (m[str(a.views)] - m["1"]) / (a.views - 1) for t, m in med.items()}
    device = subprocess.run([next(iter(builds.values())), "devices"], capture_output=True, text=True).stdout.strip()
    result = {"volume": a.volume, **stamp(root), "device": device.splitlines()[0] if device else "",
              "builds": builds, "rounds": a.rounds, "views": a.views, "ms": times, "median_ms": med,
              "per_extra_view_ms": per_view, "in_process": frames}
    if have_plastimatch:
        pl = med["plastimatch"]
        result["ratios"] = {name: {"one_view_vs_plastimatch": med[name]["one"] / pl["one"],
                                   "plastimatch_per_view_over_fwvr": per_view["plastimatch"] / per_view[name],
                                   "per_extra_view_over_frame": per_view[name] / frames[name]["ms_per_view"]}
                            for name in builds}
    else:
        result["skipped"] = "plastimatch not found on PATH (scripts/install-peers.sh installs Debian's)"
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"{result['cpu']}, {result['cores']} cores; {result['device']}")
    for t in tools:
        extra = f", in-process {frames[t]['ms_per_view']:.1f} ms/view" if t in frames else ""
        print(f"{t:12s} one view {med[t]['one']:7.0f} ms   T(1) {med[t]['1']:7.0f}   T({a.views}) "
              f"{med[t][str(a.views)]:8.0f}   per extra view {per_view[t]:6.1f} ms{extra}")
    for name, r in result.get("ratios", {}).items():
        print(f"{name}: one view {r['one_view_vs_plastimatch']:.2f}x plastimatch's time (target <= 0.5); per extra view "
              f"{r['plastimatch_per_view_over_fwvr']:.1f}x faster (target >= 10); whole-process per view "
              f"{r['per_extra_view_over_frame']:.2f}x its in-process frame (target <= 1.1)")


if __name__ == "__main__":
    main()
