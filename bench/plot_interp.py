#!/usr/bin/python3
"""Figures 3-5 of the paper (view interpolation, Algorithm 3) from fwvr-interp-bench's JSON,
errors in DESIGN.md grey values against direct FWVR at level M:
  *_fig3_phi.png    L-infinity and L2 (RMS) over phi at theta = 90 deg (Fig. 3)
  *_fig3_theta.png  the same over theta at phi = 45 deg (through both poles)
  *_fig4_phi.png / *_fig4_theta.png  cumulative histograms at the worst view (Fig. 4)
  *_fig5.png        difference images at the worst view of the phi sweep (Fig. 5)
  *_budget.png      where the error lives: radial spectrum of the worst-view difference
  interp_memory.png worst-view within-5 and frame time against stack memory
Usage: plot_interp.py [RESULTS_DIR]   (reads interp_cthead_M3.json, interp_cthead128_M2.json)"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

root = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
DATASETS = [("interp_cthead_M3.json", "interp_cthead_M3"), ("interp_cthead128_M2.json", "interp_cthead128_M2")]
COLOURS = {"d10": "tab:blue", "d5": "tab:orange", "d10x5": "tab:green", "d10-hemisphere": "tab:red", "d10-K1": "tab:purple"}
NAMES = {"d10": "Δ = 10°", "d5": "Δ = 5°", "d10x5": "Δθ = 10°, Δφ = 5°", "d10-hemisphere": "Δ = 10°, hemisphere (mirrored)",
         "d10-K1": "Δ = 10°, regular grid (K = 1)"}
PAPER_WITHIN5 = {"d10": 93.0, "d5": 98.0}  # paper, worst view, bilinear


def label(r):
    return f'{NAMES.get(r["stack"], r["stack"])}, {r["scheme"]}'


def style(r):
    return dict(color=COLOURS.get(r["stack"], "k"), ls="-" if r["scheme"] == "bilinear" else "--", lw=0.9)


def title(d, what):
    res = d["result"]
    dims = "×".join(str(x) for x in res["dims"])
    kind = "CThead, 2×2×2 block means" if d["downsampling"] != "none" else "CThead"
    return (f'{what}\n{kind} {dims}, M = {res["levels"]}, image {res["image"]["width"]}², C^M {res["coef_size"]}²; '
            f'{res["device"]}')


def sweep_plot(d, key, runs, xlabel, fname):
    res = d["result"]
    step = res["step_deg"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    for r in runs:
        s = r[key]
        x = np.arange(len(s["grey_linf"])) * step
        a.plot(x, s["grey_linf"], label=label(r), **style(r))
        b.plot(x, s["grey_rms"], label=label(r), **style(r))
    b.axhline(1.0, color="grey", lw=0.8, ls=":", label="paper: L2 < 1 grey value")
    a.set_ylabel("L∞ (grey values)")
    b.set_ylabel("L2 = RMS (grey values)")
    for ax in (a, b):
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title(d, "interpolated vs direct FWVR"), fontsize=9)
    fig.tight_layout()
    fig.savefig(fname, dpi=90)
    plt.close(fig)
    print("wrote", fname)


def histogram_plot(d, key, runs, fname):
    deltas = [("d10", "Δ = 10°"), ("d5", "Δ = 5°")]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, (stack, name) in zip(axes, deltas):
        for r in runs:
            if r["stack"] not in (stack, stack + "-hemisphere", stack + "-K1", stack + "x5"):
                continue
            s = r[key]
            cum = 100 * np.array(s["worst_cumulative"][:31])
            wv = s["worst_view_deg"]
            ax.plot(range(len(cum)), cum, label=f'{label(r)}: {100 * s["worst_within5"]:.2f} % at θ, φ = {wv[0]:.0f}°, {wv[1]:.0f}°',
                    **style(r))
        if stack in PAPER_WITHIN5 and key.startswith("phi"):
            ax.plot([5], [PAPER_WITHIN5[stack]], "kv", ms=7, label=f"paper (bilinear): {PAPER_WITHIN5[stack]:.0f} %")
        target = {"d10": (98.0, 99.5)}.get(stack)
        if target:
            for t, txt in zip(target, ("target bilinear", "target better scheme")):
                ax.axhline(t, color="grey", lw=0.7, ls=":")
                ax.text(30, t, txt, fontsize=7, ha="right", va="bottom", color="grey")
        ax.axvline(5, color="grey", lw=0.7, ls=":")
        ax.set_title(f"{name}: cumulative histogram at the worst view", fontsize=9)
        ax.set_xlabel("|interpolated − direct| (grey values)")
        ax.set_ylabel("% of pixels within")
        ax.set_ylim(85, 100.3)
        ax.set_xlim(0, 30)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(title(d, "Fig. 4, " + ("θ = 90°, φ sweep" if key.startswith("phi") else "φ = 45°, θ sweep (poles)")), fontsize=9)
    fig.tight_layout()
    fig.savefig(fname, dpi=90)
    plt.close(fig)
    print("wrote", fname)


def difference_plot(d, runs, fname, clip=20.0):
    panels = [r for r in runs if r["stack"] in ("d10", "d5") and os.path.exists(r["phi_sweep_theta90"]["worst_difference_npy"])]
    if not panels:
        print("no difference images for", fname)
        return
    panels.sort(key=lambda r: (r["stack"] != "d10", r["scheme"]))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels) + 0.8, 3.9))
    axes = np.atleast_1d(axes)
    im = None
    for ax, r in zip(axes, panels):
        s = r["phi_sweep_theta90"]
        diff = np.load(s["worst_difference_npy"])
        im = ax.imshow(diff, cmap="RdBu_r", vmin=-clip, vmax=clip, interpolation="nearest")
        wv = s["worst_view_deg"]
        ax.set_title(f'{label(r)}\nθ, φ = {wv[0]:.0f}°, {wv[1]:.0f}°: {100 * s["worst_within5"]:.2f} % within 5,\n'
                     f'L∞ {s["worst_grey_linf"]:.1f}, RMS {s["worst_grey_rms"]:.2f}', fontsize=7)
        ax.set_xlabel("column (pixels)", fontsize=7)
        ax.set_ylabel("row (pixels)", fontsize=7)
        ax.tick_params(labelsize=6)
    cb = fig.colorbar(im, ax=list(axes), shrink=0.85, pad=0.02)
    cb.set_label(f"interpolated − direct (grey values, clipped to ±{clip:.0f})", fontsize=7)
    fig.suptitle(title(d, "Fig. 5, worst view of the φ sweep"), fontsize=8)
    fig.savefig(fname, dpi=90)
    plt.close(fig)
    print("wrote", fname)


def radial_energy(diff, slice_size):
    """Cumulative fraction of the difference's energy within radius a, a in C^M bins (the
    level-0 slice bins that C^M keeps: the image's frequency f cycles per W pixels is slice
    bin f·M0/W)."""
    h, w = diff.shape
    p = np.abs(np.fft.fft2(diff)) ** 2
    fy = np.fft.fftfreq(h) * slice_size
    fx = np.fft.fftfreq(w) * slice_size
    r = np.hypot(*np.meshgrid(fx, fy))
    order = np.argsort(r.ravel())
    return r.ravel()[order], np.cumsum(p.ravel()[order]) / p.sum()


def budget_plot(d, runs, fname):
    res = d["result"]
    m0, n = res["slice_size"], res["coef_size"]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for r in runs:
        if r["scheme"] != "bilinear" or r["stack"] not in ("d10", "d5", "d10x5"):
            continue
        f = r["phi_sweep_theta90"]["worst_difference_npy"]
        if not os.path.exists(f):
            continue
        rad, cum = radial_energy(np.load(f), m0)
        keep = rad <= 1.5 * n
        ax.plot(rad[keep][::50], 100 * cum[keep][::50], label=label(r), **style(r))
        dphi = r["dphi_deg"] * np.pi / 180
        ax.axvline(1 / dphi, color=style(r)["color"], lw=0.7, ls=":")
        ax.text(1 / dphi, 8 if r["dphi_deg"] > 7 else 20, f" a·Δφ = 1 bin\n (Δφ = {r['dphi_deg']:.0f}°)", fontsize=6, color=style(r)["color"])
    ax.axvline(n / 2, color="k", lw=0.8, ls="--")
    ax.text(n / 2, 50, f" band edge of C^M\n (a = {n // 2}: a·Δφ = {n / 2 * np.pi / 18:.1f} bins at 10°)", fontsize=7)
    ax.set_xlabel("radius a of the difference's spectrum (C^M / slice bins)")
    ax.set_ylabel("% of the difference's energy within a")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title(d, "error budget at the worst view of the φ sweep (Δθ = 10°, Δφ = 5° coincides with Δ = 5°)"), fontsize=8)
    fig.tight_layout()
    fig.savefig(fname, dpi=90)
    plt.close(fig)
    print("wrote", fname)


def memory_plot(data, fname):
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    for d in data:
        res = d["result"]
        marker = "o" if res["levels"] == 3 else "s"
        for r in res["runs"]:
            if r["stack"] not in ("d10", "d5", "d10x5", "d10-K1", "d10-hemisphere"):
                continue
            mib = r["stack_bytes"] / 2**20
            w5 = 100 * r["phi_sweep_theta90"]["worst_within5"]
            w5t = 100 * r["theta_sweep_phi45"]["worst_within5"]
            kw = dict(color=COLOURS.get(r["stack"], "k"), marker=marker, mfc="none" if r["scheme"] == "cubic" else None, ls="none")
            a.plot(mib, w5, **kw)
            a.annotate(f'{r["stack"]} {r["scheme"][:2]} M{res["levels"]}', (mib, w5), fontsize=6, xytext=(3, 2), textcoords="offset points")
            b.plot(mib, w5t, **kw)
            b.annotate(f'{r["stack"]} {r["scheme"][:2]} M{res["levels"]}', (mib, w5t), fontsize=6, xytext=(3, 2), textcoords="offset points")
    for ax, what in ((a, "θ = 90°, φ sweep"), (b, "φ = 45°, θ sweep")):
        ax.axhline(98, color="grey", lw=0.7, ls=":")
        ax.axhline(99.5, color="grey", lw=0.7, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel("stack memory (MiB, log scale)")
        ax.set_ylabel("worst-view % within 5 grey values")
        ax.set_title(f"{what}: filled = bilinear, open = Catmull–Rom; o M = 3, □ M = 2", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f'View interpolation: accuracy against stack memory (CThead, {data[0]["result"]["device"]})', fontsize=9)
    fig.tight_layout()
    fig.savefig(fname, dpi=90)
    plt.close(fig)
    print("wrote", fname)


loaded = []
for src, prefix in DATASETS:
    path = os.path.join(root, src)
    if not os.path.exists(path):
        print("missing", path)
        continue
    d = json.load(open(path))
    loaded.append(d)
    out = os.path.join(root, prefix)
    runs = d["result"]["runs"]
    main = [r for r in runs if r["stack"] in ("d10", "d5")]
    sweep_plot(d, "phi_sweep_theta90", main + [r for r in runs if r["stack"] == "d10x5"], "φ (degrees), θ = 90°", out + "_fig3_phi.png")
    sweep_plot(d, "theta_sweep_phi45", [r for r in runs if r["scheme"] == "bilinear" or r["stack"] in ("d10", "d5")],
               "θ (degrees), φ = 45° (through both poles)", out + "_fig3_theta.png")
    histogram_plot(d, "phi_sweep_theta90", runs, out + "_fig4_phi.png")
    histogram_plot(d, "theta_sweep_phi45", runs, out + "_fig4_theta.png")
    difference_plot(d, runs, out + "_fig5.png")
    budget_plot(d, runs, out + "_budget.png")
if loaded:
    memory_plot(loaded, os.path.join(root, "interp_memory.png"))
