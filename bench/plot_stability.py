#!/usr/bin/env python3
"""Draws the charts of fwvr-stability (issue 5).

usage: plot_stability.py RESULT.json OUT_DIR [SUFFIX]

Writes OUT_DIR/stability_{ghosts,dishing,depth,grid,pole}SUFFIX.png:
  ghosts   energy outside the volume's shadow and the brightest ghost vs zero padding;
  dishing  projection of a uniform ball over its exact projection across the shadow,
           per kernel, deapodised (solid) vs not (dashed);
  depth    error of the level-M image vs M, with the levels the library refuses;
  grid     view-interpolation error vs the stack's angular increment, paper's Fig. 4 points;
  pole     error of views near the pole with pole refinement 1 vs 2, the equator as control.
Exits 3 without matplotlib.
"""
import json
import math
import os
import sys
import textwrap

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
except ImportError:
    sys.stderr.write("plot_stability.py: matplotlib is not installed; charts skipped\n")
    sys.exit(3)

COLOURS = {"trilinear": "tab:olive", "keys": "tab:purple", "bspline3": "tab:blue", "es4": "tab:green"}


def subtitle(r):
    m, d = r["machine"], r["device"]
    return f"{m.get('cpu_model', '')}, {m.get('logical_cores', '?')} cores; OpenCL device {d.get('name', '')}"


def ghosts(r, path):
    g = r["ghosts"]
    parts = [(k, name) for k, name in (("phantom", "Gaussians 64^3"), ("cthead", "CThead")) if "runs" in g.get(k, {})]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), dpi=110)
    pads = g["pads"]
    series = []
    for key, name in parts:
        configs = []
        for run in g[key]["runs"]:
            if run["config"] not in configs:
                configs.append(run["config"])
        for c in configs:
            series.append((f"{name}: {c}", [next((x for x in g[key]["runs"] if x["config"] == c and x["pad"] == p and "error" not in x), None)
                                            for p in pads]))
    width = 0.8 / max(1, len(series))
    for i, (label, runs) in enumerate(series):
        xs = [j + (i - (len(series) - 1) / 2) * width for j in range(len(pads))]
        frac = [100 * x["ghost_fraction_max"] if x else float("nan") for x in runs]
        peak = [255 * x["ghost_peak_max"] if x else float("nan") for x in runs]
        axes[0].bar(xs, frac, width, label=label)
        axes[1].bar(xs, peak, width, label=label)
    for ax, ylabel in ((axes[0], "energy outside the shadow, worst view (% of image energy)"),
                       (axes[1], "brightest ghost, worst view (grey values, image peak = 255)")):
        ax.set_xticks(range(len(pads)))
        ax.set_xticklabels([f"pad {p:g}" for p in pads])
        ax.set_xlabel("zero-padding fraction per axis")
        ax.set_ylabel(ylabel, fontsize=9)
        ax.set_yscale("log")
        ax.grid(True, axis="y", which="both", alpha=0.3)
        ax.legend(fontsize=7.5)
    fig.suptitle("Aliasing ghosts without zero padding: FVR image outside the volume's bounding-box shadow "
                 f"({len(g['views'])} views)\n{subtitle(r)}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path)


def dishing(r, path):
    d = r["dishing"]
    radius = d["radius"]
    xs = [p / radius for p in d["position"]]
    fig, ax = plt.subplots(figsize=(10, 6), dpi=110)
    for run in d["runs"]:
        col = COLOURS.get(run["interp"], "tab:gray")
        ys = [y if y is not None else float("nan") for y in run["ratio"]]
        ax.plot(xs, ys, color=col, ls="-" if run["deapodize"] else "--", lw=1.5,
                label=f"{run['interp']} {'deapodised' if run['deapodize'] else 'not deapodised'}"
                      f" (dishing {100 * run['dishing']:.2g} %)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvspan(0.6, 0.75, color="0.9", zorder=0)
    ax.axvspan(-0.75, -0.6, color="0.9", zorder=0, label="edge window (0.6-0.75 R)")
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel("position across the shadow, s / R (R = ball radius, %.1f voxels)" % radius)
    ax.set_ylabel("FVR projection / exact projection (1 = no dishing)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower center")
    v = d["view"]
    fig.suptitle(f"Dishing: uniform ball {d['n']}^3, middle row of view (theta, phi) = ({v[0]:g}, {v[1]:g}) deg, pad {d['pad']:g}\n"
                 f"{subtitle(r)}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path)


def depth(r, path):
    d = r["depth"]
    ok = [x for x in d["runs"] if x["allowed"]]
    bad = [x for x in d["runs"] if not x["allowed"]]
    fig, ax = plt.subplots(figsize=(9, 5.5), dpi=110)
    ax.plot([x["levels"] for x in ok], [x["rel_l2_level_M_max"] for x in ok], "o-", color="tab:blue",
            label="level-M image (from C^M alone) vs exact, worst view")
    ax.plot([x["levels"] for x in ok], [max(x["rel_l2_level_0_max"], 1e-12) for x in ok], "s--", color="tab:green",
            label="level-0 image vs exact (refinement complete)")
    if ok and bad:
        top = max(x["rel_l2_level_M_max"] for x in ok) * 2
        ax.plot([x["levels"] for x in bad], [top] * len(bad), "x", color="crimson", markersize=12, mew=2.5,
                label="refused by the library (exit %d)" % bad[0]["refusal_kind"])
        ax.text(0.02, 0.97, "first refusal: " + textwrap.fill(bad[0]["refusal"], 60), transform=ax.transAxes, fontsize=7.5,
                color="crimson", va="top")
    ax.set_yscale("log")
    ax.set_xlabel("decomposition depth M (levels)")
    ax.set_ylabel("relative L2 error against the analytic projection")
    ax.set_xticks([x["levels"] for x in d["runs"]])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    fig.suptitle(f"M too deep: {d['volume']}, {d['wavelet']}, image {d['image'][0]}^2, {len(d['views'])} views\n{subtitle(r)}",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path)


def grid(r, path):
    g = r["interp"]["grid"]
    runs = [x for x in g["runs"] if "error" not in x]
    deltas = [x["delta_deg"] for x in runs]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), dpi=110)
    axes[0].plot(deltas, [100 * x["within5_worst"] for x in runs], "o-", color="tab:blue", label="this library, worst view")
    axes[0].plot([5, 10], [98, 93], "*", color="crimson", markersize=14, label="paper Fig. 4 (CThead, worst view)")
    axes[0].set_ylabel("pixels within 5 grey values of direct FWVR (%)")
    axes[1].plot(deltas, [x["grey_rms_max"] for x in runs], "o-", color="tab:blue", label="worst view")
    axes[1].plot(deltas, [x["grey_rms_median"] for x in runs], "s--", color="tab:cyan", label="median view")
    axes[1].set_ylabel("grey RMS difference from direct FWVR (grey values)")
    axes[1].set_xscale("log")
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("stack increment, delta theta = delta phi (deg)")
        ax.set_xticks(deltas)
        ax.set_xticklabels([f"{d:g}" for d in deltas])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Coarse angle grids: bilinear view interpolation (level M = {g['levels']}, full size) vs direct FWVR, "
                 f"{g['views']}\n{g['volume']}; {subtitle(r)}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.91))
    fig.savefig(path)


def pole(r, path):
    p = r["interp"]["pole"]
    fig, ax = plt.subplots(figsize=(10, 5.5), dpi=110)
    styles = {1: ("o", "tab:red"), 2: ("s", "tab:blue")}
    for run in p["runs"]:
        k = run["pole_refine"]
        m, col = styles.get(k, ("^", "tab:gray"))
        per = run["pole"]["per_view"]
        ax.plot([v["view"][0] for v in per], [v["grey_rms"] for v in per], m, color=col, ls="none", alpha=0.7,
                label=f"pole refinement {k} ({run['nodes']} nodes): views with theta < 10 deg")
        eq = run["equator"]["grey_rms_max"]
        ax.axhline(eq, color=col, ls="--" if k == 1 else ":", lw=1.5 if k == 1 else 2.5, label=f"pole refinement {k}: worst equator view (theta 45, 85 deg)")
    ax.set_xlabel("view polar angle theta (deg); several phi per theta")
    ax.set_ylabel("grey RMS difference from direct FWVR (grey values)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(f"Near the pole: bilinear view interpolation on a {p['dtheta_deg']:g} deg grid, level M = {p['levels']}\n"
                 f"{p['volume']}; {subtitle(r)}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.91))
    fig.savefig(path)


def main(argv):
    if len(argv) not in (3, 4):
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        r = json.load(f)
    out, suffix = argv[2], argv[3] if len(argv) == 4 else ""
    for name, draw in (("ghosts", ghosts), ("dishing", dishing), ("depth", depth), ("grid", grid), ("pole", pole)):
        path = os.path.join(out, f"stability_{name}{suffix}.png")
        draw(r, path)
        plt.close("all")
        print(f"plot_stability.py: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
