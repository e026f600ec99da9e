#!/usr/bin/env python3
"""Draws the accuracy-speed Pareto chart of fwvr-pareto (issue 5).

usage: plot_pareto.py RESULT.json OUT.png

log-log: x = median ms per frame, y = worst relative L2 error over the views. One marker
and colour per slice kernel, filled = deapodised, hollow = not; the ray caster is a
separate series; the Pareto front (as marked by fwvr-pareto) is drawn as a step line;
the paper's setting and the library default are annotated. Exits 3 without matplotlib.
"""
import json
import math
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
except ImportError:
    sys.stderr.write("plot_pareto.py: matplotlib is not installed; chart skipped\n")
    sys.exit(3)

KERNELS = {  # name -> (marker, colour)
    "nearest": ("s", "tab:gray"),
    "trilinear": ("^", "tab:olive"),
    "keys": ("D", "tab:purple"),
    "bspline3": ("o", "tab:blue"),
    "es4": ("P", "tab:green"),
    "es6": ("X", "tab:orange"),
    "es8": ("*", "tab:red"),
}
RAY = {"trilinear": ("v", "black"), "cubic": ("h", "black")}


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        r = json.load(f)
    cfgs = [c for c in r["configs"] if "error" not in c]
    fig, ax = plt.subplots(figsize=(10, 7), dpi=120)
    pads = sorted({c["pad"] for c in cfgs if c["method"] == "fvr"})
    for c in cfgs:
        x, y = c["ms_median"], max(c["rel_l2_worst"], 1e-12)
        if c["method"] == "fvr":
            m, col = KERNELS.get(c["interp"], ("o", "tab:cyan"))
            size = 40 + 25 * pads.index(c["pad"])  # bigger = more padding
            face = col if c["deapodize"] else "none"
            ax.scatter([x], [y], marker=m, s=size, facecolors=face, edgecolors=col, linewidths=1.3, zorder=3)
        else:
            m, col = RAY[c["interp"]]
            size = {1.0: 40, 0.5: 70, 0.25: 100}.get(c["step"], 60)
            ax.scatter([x], [y], marker=m, s=size, facecolors="none", edgecolors=col, linewidths=1.6, zorder=3)
    front = sorted([c for c in cfgs if c.get("on_front")], key=lambda c: c["ms_median"])
    if front:
        xs, ys = [], []
        for c in front:
            xs.append(c["ms_median"])
            ys.append(c["rel_l2_worst"])
        ax.step(xs, ys, where="post", color="crimson", lw=1.2, ls="--", alpha=0.8, zorder=2, label="Pareto front")
        last = None  # label only front points that are apart on the log-log plot (crowding at sub-ms)
        for c in front:
            pt = (math.log10(c["ms_median"]), math.log10(max(c["rel_l2_worst"], 1e-12)))
            if last is not None and abs(pt[0] - last[0]) < 0.08 and abs(pt[1] - last[1]) < 0.25:
                continue
            last = pt
            ax.annotate(c["label"], (c["ms_median"], c["rel_l2_worst"]), textcoords="offset points", xytext=(6, -10),
                        fontsize=6.5, color="crimson")
    for c in cfgs:
        for key, text, dy in (("paper", "paper", 18), ("default", "library default", -22)):
            if c.get(key):
                ax.annotate(f"{text}\n{c['label']}", (c["ms_median"], c["rel_l2_worst"]), textcoords="offset points",
                            xytext=(25, dy), fontsize=8, fontweight="bold",
                            arrowprops=dict(arrowstyle="->", lw=1.0, color="k"))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median time per frame (ms)")
    ax.set_ylabel("worst relative L2 error over the views")
    m, d = r["machine"], r["device"]
    load = m.get("loadavg_end", [0])[0]
    ax.set_title(f"FVR accuracy vs speed, Gaussian blobs 64^3, {r['settings']['views']} views\n"
                 f"{m.get('cpu_model', '')}, {d.get('name', '')}; load {load:.2f}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    handles = [Line2D([], [], marker=mk, color=col, ls="none", markersize=8, label=k) for k, (mk, col) in KERNELS.items()
               if any(c["method"] == "fvr" and c["interp"] == k for c in cfgs)]
    handles += [Line2D([], [], marker=mk, color=col, mfc="none", ls="none", markersize=8, label=f"ray caster {k}")
                for k, (mk, col) in RAY.items() if any(c["method"] == "raycast" and c["interp"] == k for c in cfgs)]
    handles += [Line2D([], [], marker="o", color="k", ls="none", label="filled: deapodised"),
                Line2D([], [], marker="o", color="k", mfc="none", ls="none", label="hollow: not deapodised"),
                Line2D([], [], color="crimson", ls="--", label="Pareto front"),
                Line2D([], [], ls="none", label="larger marker: more pad (FVR), finer step (ray caster)")]
    ax.legend(handles=handles, fontsize=7.5, loc="best", ncol=2)
    fig.tight_layout()
    fig.savefig(argv[2])
    print(f"plot_pareto.py: wrote {argv[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
