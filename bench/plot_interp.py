#!/usr/bin/python3
"""Figures 3-4 of the paper from fwvr-interp-bench's JSON (view interpolation vs direct
FWVR, DESIGN.md grey values): L-infinity and RMS over phi at theta = 90 deg (Fig. 3), the
same over theta through the pole, and cumulative histograms of |difference| at the worst
view (Fig. 4). Usage: plot_interp.py [JSON] [OUT_PREFIX]"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

src = sys.argv[1] if len(sys.argv) > 1 else "bench/results/interp_cthead_M3.json"
out = sys.argv[2] if len(sys.argv) > 2 else "bench/results/interp"
data = json.load(open(src))
step = data.get("step_deg", 1.0)
runs = [r for r in data["runs"] if r.get("pole_refine", 1) == 1]
style = {("bilinear", 5.0): ("tab:blue", "-"), ("bilinear", 10.0): ("tab:blue", "--"),
         ("cubic", 5.0): ("tab:orange", "-"), ("cubic", 10.0): ("tab:orange", "--")}


def sweep_plot(key, xlabel, fname, x_of):
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    for r in runs:
        s = r[key]
        x = [x_of(i) for i in range(len(s["grey_linf"]))]
        c, ls = style.get((r["scheme"], r["delta_deg"]), ("k", ":"))
        label = f'{r["scheme"]}, {r["delta_deg"]:.0f}°'
        a.plot(x, s["grey_linf"], color=c, ls=ls, lw=0.9, label=label)
        b.plot(x, s["grey_rms"], color=c, ls=ls, lw=0.9, label=label)
    a.set_title("L∞ (grey values)")
    b.set_title("L2 = RMS (grey values)")
    for ax in (a, b):
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f'{data.get("dims")} CT head, level {data["levels"]}: interpolated vs direct FWVR', fontsize=10)
    fig.tight_layout()
    fig.savefig(fname, dpi=90)
    print("wrote", fname)


sweep_plot("phi_sweep_theta90", "φ (degrees), θ = 90°", out + "_fig3_phi.png", lambda i: i * step)
sweep_plot("theta_sweep_phi45", "θ (degrees), φ = 45° (through the pole)", out + "_fig3_theta.png", lambda i: i * step)

fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
for ax, delta in zip(axes, (5.0, 10.0)):
    for r in runs:
        if r["delta_deg"] != delta:
            continue
        s = r["phi_sweep_theta90"]
        cum = [100 * v for v in s["worst_cumulative"][:41]]
        ax.plot(range(len(cum)), cum, label=f'{r["scheme"]} (worst view θ, φ = {s["worst_view_deg"][0]:.0f}°, {s["worst_view_deg"][1]:.0f}°)')
    ax.axvline(5, color="grey", lw=0.8, ls=":")
    ax.axhline(98 if delta == 10.0 else 99, color="grey", lw=0.8, ls=":")
    ax.set_title(f"Δ = {delta:.0f}°: worst view, cumulative histogram", fontsize=10)
    ax.set_xlabel("|difference| (grey values)")
    ax.set_ylabel("% of pixels")
    ax.set_ylim(80, 100.5)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out + "_fig4_histograms.png", dpi=90)
print("wrote", out + "_fig4_histograms.png")
