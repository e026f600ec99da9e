#!/usr/bin/env python3
"""Draws the scaling chart of fwvr-scaling (issue 5).

usage: plot_scaling.py RESULT.json OUT.png

Three log-log panels over the volume size N: time per frame, preprocessing time, memory.
Each series is drawn as measured points with its least-squares power-law fit (the fit
fwvr-scaling wrote into the JSON), the fitted exponent in the legend next to the
exponent the cost model has over the same sizes. Exits 3 without matplotlib.
"""
import json
import math
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("plot_scaling.py: matplotlib is not installed; chart skipped\n")
    sys.exit(3)

STYLE = {  # key -> (marker, colour)
    "fvr_frame": ("o", "tab:blue"),
    "fwvr_full_l0_frame": ("s", "tab:orange"),
    "fwvr_native_lM_frame": ("D", "tab:green"),
    "interp_native_frame": ("^", "tab:red"),
    "interp_full_frame": ("v", "tab:purple"),
    "raycast_frame": ("X", "black"),
    "fvr_preprocess": ("o", "tab:blue"),
    "stack_build": ("^", "tab:red"),
    "raycast_upload": ("X", "black"),
    "fvr_peak_rss": ("o", "tab:blue"),
    "fvr_resident_rss": ("s", "tab:cyan"),
    "spectral_total_peak_rss": ("^", "tab:red"),
    "plan_host_peak": ("P", "tab:gray"),
    "plan_spectrum": ("*", "tab:olive"),
    "raycast_peak_rss": ("X", "black"),
}
PANELS = [("frame", "time per frame (ms)", "per-frame time"),
          ("preprocess", "preprocessing time (ms)", "preprocessing"),
          ("memory", "memory (MiB)", "memory (RSS deltas, MemoryPlan)")]


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        r = json.load(f)
    series = r["series"]
    fig, axes = plt.subplots(1, 3, figsize=(18, 6.5), dpi=110)
    for ax, (kind, ylabel, title) in zip(axes, PANELS):
        for key, s in series.items():
            if s["kind"] != kind or not s["n"]:
                continue
            marker, colour = STYLE.get(key, ("o", "tab:cyan"))
            scale = 1.0 / 1048576.0 if kind == "memory" else 1.0
            ns, ys = s["n"], [y * scale for y in s["y"]]
            exp = s.get("exponent")
            label = s["label"]
            if exp is not None:
                label += f": N^{exp:.2f} (model {s['model_exponent']:.2f})"
                if s.get("exponent_large") is not None:
                    label += f"; N>=256: {s['exponent_large']:.2f} ({s['model_exponent_large']:.2f})"
            ax.plot(ns, ys, marker=marker, color=colour, ls="none", markersize=7, label=label)
            if exp is not None:
                lo, hi = min(ns), max(ns)
                xs = [lo * (hi / lo) ** (i / 40) for i in range(41)]
                fit = [math.exp(s["log_coefficient"]) * x ** exp * scale for x in xs]
                ax.plot(xs, fit, color=colour, lw=1.1, alpha=0.8)
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        sizes = r["settings"]["sizes"]
        ax.set_xticks(sizes)
        ax.set_xticklabels([f"{n}" for n in sizes])
        ax.set_xlabel("volume size N (N^3 voxels)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    m, d = r["machine"], r["device"]
    load = m.get("loadavg_end", [0])[0]
    fig.suptitle(f"fwvr scaling on the Gaussian-blob phantom N^3 ({r['mode']} run): lines = least-squares power fits over all N; "
                 f"legend: fitted exponent (cost model's exponent over the same N)\n"
                 f"{m.get('cpu_model', '')}, {m.get('logical_cores', '?')} cores; OpenCL device {d.get('name', '')}; load {load:.2f}",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(argv[2])
    print(f"plot_scaling.py: wrote {argv[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
