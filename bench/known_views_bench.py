#!/usr/bin/env python3
"""One view of a few named and oblique views, whole processes, as `fwvr render` runs it by
default (only the spectrum bins the view reads: SpectrumOptions::known_views) and with
--whole-spectrum (every bin), interleaved round by round with plastimatch's exact DRR of one
view, so that each ratio is between medians of the same run. The images of the two fwvr runs
are compared (rel L2, docs/contract.md) as the run goes. bench/run_bench.sh runs it on the CThead.

Usage: bench/known_views_bench.py VOLUME.mha [--fwvr PATH] [--rounds R] [--views LL,AP,SI,60:30]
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

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from process_bench import PLASTIMATCH, run  # noqa: E402
from provenance import stamp  # noqa: E402


def view_args(v):
    if ":" in v:
        theta, phi = v.split(":")
        return ["--theta", theta, "--phi", phi]
    return ["--view", v]


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("volume")
    ap.add_argument("--fwvr", default=os.path.join(root, "build", "fwvr"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--views", default="LL,AP,SI,60:30")
    ap.add_argument("--out", default=os.path.join(root, "bench", "results", "known_views.json"))
    a = ap.parse_args()
    views = a.views.split(",")
    work = tempfile.mkdtemp(prefix="fwvr-known.")
    have_plastimatch = shutil.which("plastimatch") is not None
    ms = {v: {"known": [], "whole": []} for v in views}
    ms["plastimatch"] = []
    agreement = {}
    try:
        for r in range(a.rounds):
            for v in views:
                for kind in ("known", "whole"):
                    out = os.path.join(work, f"{kind}.npy")
                    cmd = [a.fwvr, "render", a.volume, *view_args(v), "--size", "512x512", "-o", out]
                    ms[v][kind].append(run(cmd + (["--whole-spectrum"] if kind == "whole" else [])))
                k = np.load(os.path.join(work, "known.npy")).astype(float)
                w = np.load(os.path.join(work, "whole.npy")).astype(float)
                agreement[v] = {"rel_l2": float(np.linalg.norm(k - w) / np.linalg.norm(w)),
                                "max_over_peak": float(np.abs(k - w).max() / np.abs(w).max())}
            if have_plastimatch:
                os.makedirs(os.path.join(work, "pl"), exist_ok=True)
                ms["plastimatch"].append(run(PLASTIMATCH + ["-N", "360", "-a", "1", "-O", os.path.join(work, "pl", "drr"),
                                                            "-I", a.volume]))
            print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    device = subprocess.run([a.fwvr, "devices"], capture_output=True, text=True).stdout.strip().splitlines()
    med = {v: {k: statistics.median(t) for k, t in ms[v].items()} for v in views}
    pl = statistics.median(ms["plastimatch"]) if ms["plastimatch"] else None
    result = {**stamp(), "device": device[0] if device else "?",
              "volume": a.volume, "rounds": a.rounds, "ms": ms, "median_ms": med, "plastimatch_median_ms": pl,
              "agreement": agreement}
    with open(a.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"{result['cpu']}, {result['cores']} cores; {result['device']}")
    for v in views:
        m = med[v]
        ratio = f"   known / plastimatch {m['known'] / pl:.2f}x" if pl else ""
        print(f"{v:6s} known {m['known']:6.0f} ms   whole {m['whole']:6.0f} ms   known/whole {m['known'] / m['whole']:.2f}"
              f"{ratio}   rel L2 {agreement[v]['rel_l2']:.1e}")
    if pl:
        print(f"plastimatch one view {pl:.0f} ms")


if __name__ == "__main__":
    main()
