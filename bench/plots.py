#!/usr/bin/env python3
"""Draws every chart of bench/results from the JSON the studies of fwvr-bench leave there.

usage: plots.py [RESULTS_DIR] [--quick]

A chart is drawn when its JSON exists (with --quick: the *_quick.json, charts *_quick.png):
  pareto.png            log-log median ms per frame vs worst rel L2, the Pareto front marked
  peers.png             FINUFFT vs our slice kernels (time vs error); one CThead image per method
  scaling.png           frame time, preprocessing and memory vs N with the fitted power laws
  stability_*.png       ghosts, dishing, depth, grid, pole
  compact_int16.png     int16 error per scale-block scheme next to the interpolation error
  interp_*_fig3_{phi,theta}.png, *_fig4_{phi,theta}.png, *_fig5.png, *_budget.png, interp_memory.png
                        the paper's Figs. 3-5 for view interpolation, its error budget and memory
Exits 3 without matplotlib.
"""
import glob
import math
import os
import sys
import textwrap

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    from matplotlib.lines import Line2D
    import numpy as np
except ImportError:
    sys.stderr.write("plots.py: matplotlib or numpy is not installed; charts skipped\n")
    sys.exit(3)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summarize import interp_files, load, pareto_front, parse_args, scaling_series  # noqa: E402

KERNELS = {"nearest": ("s", "tab:gray"), "trilinear": ("^", "tab:olive"), "keys": ("D", "tab:purple"),
           "bspline3": ("o", "tab:blue"), "es4": ("P", "tab:green"), "es6": ("X", "tab:orange"),
           "es8": ("*", "tab:red")}


def subtitle(r):
    m, d = r.get("machine", {}), r.get("device", {})
    name = d.get("name", "") if isinstance(d, dict) else d  # older programs wrote the device's name alone
    return f"{m.get('cpu_model', '')}, {m.get('logical_cores', '?')} cores; OpenCL device {name}"


def save(fig, path, title, size=10, top=0.92, legends=(), **legend):
    """The chart boilerplate: legends (of **legend) on the given axes, the title, tight layout, the file."""
    for ax in legends:
        ax.legend(**legend)
    if title:
        fig.suptitle(title, fontsize=size)
    fig.tight_layout(rect=(0, 0, 1, top))
    fig.savefig(path)
    plt.close(fig)
    print(f"plots.py: wrote {path}")


def skipped(ax, what, reason, y=0.5, width=40, **kw):
    ax.text(0.5, y, f"{what} skipped:\n" + textwrap.fill(reason, width), ha="center", transform=ax.transAxes, **kw)


def pareto(r, path):
    cfgs = [c for c in r["configs"] if "error" not in c]
    fig, ax = plt.subplots(figsize=(10, 7), dpi=120)
    pads = sorted({c["pad"] for c in cfgs if c["method"] == "fvr"})
    for c in cfgs:
        x, y = c["ms_median"], max(c["rel_l2_worst"], 1e-12)
        if c["method"] == "fvr":  # bigger = more padding, filled = deapodised
            m, col = KERNELS.get(c["interp"], ("o", "tab:cyan"))
            ax.scatter([x], [y], marker=m, s=40 + 25 * pads.index(c["pad"]),
                       facecolors=col if c["deapodize"] else "none",
                       edgecolors=col, linewidths=1.3, zorder=3)
        else:
            ax.scatter([x], [y], marker="v" if c["interp"] == "trilinear" else "h", s=160 * c["step"] ** -0.5 / 2,
                       facecolors="none", edgecolors="black", linewidths=1.6, zorder=3)
    front = pareto_front(cfgs)
    ax.step([c["ms_median"] for c in front], [c["rel_l2_worst"] for c in front], where="post", color="crimson",
            ls="--", zorder=2)
    last = None  # label only front points that are apart on the log-log plot
    for c in front:
        pt = (math.log10(c["ms_median"]), math.log10(max(c["rel_l2_worst"], 1e-12)))
        if last is None or abs(pt[0] - last[0]) >= 0.08 or abs(pt[1] - last[1]) >= 0.25:
            ax.annotate(c["label"], (c["ms_median"], c["rel_l2_worst"]), xytext=(6, -10), textcoords="offset points",
                        fontsize=6.5, color="crimson")
            last = pt
    for c in cfgs:
        for key, text, dy in (("paper", "paper", 18), ("default", "library default", -22)):
            if c.get(key):
                ax.annotate(f"{text}\n{c['label']}", (c["ms_median"], c["rel_l2_worst"]), xytext=(25, dy), fontsize=8,
                            textcoords="offset points", fontweight="bold", arrowprops=dict(arrowstyle="->", color="k"))
    ax.set(xscale="log", yscale="log", xlabel="median time per frame (ms)",
           ylabel="worst relative L2 error over the views")
    ax.grid(True, which="both", alpha=0.3)
    handles = [Line2D([], [], marker=mk, color=col, ls="none", label=k) for k, (mk, col) in KERNELS.items()
               if any(c["interp"] == k for c in cfgs)]
    handles += [Line2D([], [], marker="v", color="k", mfc="none", ls="none", label="ray caster trilinear"),
                Line2D([], [], marker="h", color="k", mfc="none", ls="none", label="ray caster cubic"),
                Line2D([], [], color="crimson", ls="--", label="Pareto front"),
                Line2D([], [], ls="none", label="filled: deapodised; larger: more pad / finer step")]
    ax.legend(handles=handles, fontsize=7.5, ncol=2)
    save(fig, path, f"FVR accuracy vs speed, Gaussian blobs 64^3, {r['settings']['views']} views\n{subtitle(r)}", 9)


def peers(r, path):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(14, 6), dpi=110, gridspec_kw={"width_ratios": [3, 2]})
    fn, ct = r["finufft"], r["cthead"]
    if "skipped" in fn:
        skipped(ax, "FINUFFT", fn["skipped"], width=50)
    else:
        for prec, col in (("single", "tab:purple"), ("double", "tab:brown")):
            runs = [x for x in fn["runs"] if x["precision"] == prec]
            for key, ls, what in (("ms_single", "-s", "one slice per call"),
                                  ("ms_batched", "--s", "batched, per slice")):
                ax.plot([x[key] for x in runs], [x["rel_err"] for x in runs], ls, color=col,
                        label=f"FINUFFT {prec}, {what}")
            for x in runs:
                ax.annotate(f"{x['eps']:.0e}", (x["ms_single"], x["rel_err"]), xytext=(5, 3),
                            textcoords="offset points", fontsize=7, color=col)
        for o in fn["ours_errors"]:
            m, col = KERNELS.get(o["interp"], ("o", "black"))
            ax.scatter([o["slice_ms"]], [max(o["rel_err"], 1e-12)], marker=m, s=110, facecolors=col if o["pad"] < 0.5
                       else "none", edgecolors=col, label=f"fwvr {o['interp']} pad {o['pad']:.1f}", zorder=3)
        ax.set_title(f"Slice values vs FINUFFT reference: {fn['volume']['name']}, {fn['points_per_view']} points "
                     "per slice", fontsize=9)
        ax.legend(fontsize=7)
    ax.set(xscale="log", yscale="log", xlabel="time per slice [ms]", ylabel="relative L2 error of the slice values")
    ax.grid(True, which="both", alpha=0.3)
    if "skipped" in ct:
        skipped(bx, "CThead", ct["skipped"])
    else:
        names = ["FVR frame\n(es4, pad 0.2)",
                 f"ray caster\n({ct['raycast']['sampling']}, step {ct['raycast']['step']:g})"]
        vals = [ct["fvr"]["frame_wall_ms"]["median"], ct["raycast"]["frame_wall_ms"]["median"]]
        pl = ct["plastimatch"]
        if "skipped" in pl:
            skipped(bx, "plastimatch", pl["skipped"], 0.15, fontsize=8)
        else:
            names += ["plastimatch\nexact DRR (net)", "plastimatch\nwhole process"]
            vals += [pl["net_ms_median"], pl["gross_ms"]["median"]]
        bars = bx.bar(range(len(vals)), vals, color=["tab:green", "tab:gray", "tab:red", "salmon"][:len(vals)])
        for b, v in zip(bars, vals):
            bx.annotate(f"{v:.1f} ms" + (f"\n({v / vals[0]:.0f}x)" if v != vals[0] else ""),
                        (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
        bx.set_xticks(range(len(vals)), names, fontsize=8)
        bx.set(yscale="log", ylim=(min(vals) / 2, max(vals) * 3), ylabel="median time per view [ms]",
               title=f"One X-ray image of the CThead {'x'.join(map(str, ct['dims']))}, median of {ct['views']} views")
        bx.grid(True, axis="y", which="both", alpha=0.3)
    save(fig, path, subtitle(r), 9)


def scaling(r, path):
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(1, 3, figsize=(18, 6.5), dpi=110)
    series = scaling_series(r["runs"])
    for ax, (kind, ylabel) in zip(axes, (("frame", "time per frame (ms)"), ("preprocess", "preprocessing time (ms)"),
                                         ("memory", "memory (MiB)"))):
        for i, s in enumerate(v for v in series.values() if v["kind"] == kind and v["n"]):
            col, scale = colours[i % len(colours)], 1 / 2 ** 20 if kind == "memory" else 1.0
            label = s["label"]
            if s["exponent"] is not None:
                label += f": N^{s['exponent']:.2f} (model {s['model_exponent']:.2f})"
                xs = np.geomspace(min(s["n"]), max(s["n"]), 41)
                ax.plot(xs, np.exp(s["log_coefficient"]) * xs ** s["exponent"] * scale, color=col, lw=1.1)
            ax.plot(s["n"], [y * scale for y in s["y"]], "o", color=col, label=label)
        ax.set_xscale("log", base=2)
        ax.set(yscale="log", xlabel="volume size N (N^3 voxels)", ylabel=ylabel)
        ax.set_xticks(r["settings"]["sizes"], [str(n) for n in r["settings"]["sizes"]])
        ax.grid(True, which="both", alpha=0.3)
    save(fig, path, f"Scaling on the Gaussian-blob phantom N^3 ({r['mode']} run): lines = least-squares power fits; "
         f"legend: fitted exponent (cost model's over the same N)\n{subtitle(r)}", top=0.93, legends=axes, fontsize=7,
         loc="upper left")


def stability(r, out, sfx):
    path = lambda part: os.path.join(out, f"stability_{part}{sfx}.png")
    g = r["ghosts"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), dpi=110)
    run = lambda k, c, p: next((x for x in g[k]["runs"] if (x["config"], x["pad"]) == (c, p) and "error" not in x),
                               None)
    series = [(f"{name}: {c}", [run(k, c, p) for p in g["pads"]])
              for k, name in (("phantom", "Gaussians 64^3"), ("cthead", "CThead")) if "runs" in g.get(k, {})
              for c in dict.fromkeys(x["config"] for x in g[k]["runs"])]
    w = 0.8 / max(1, len(series))
    for i, (label, runs) in enumerate(series):
        xs = [j + (i - (len(series) - 1) / 2) * w for j in range(len(g["pads"]))]
        for ax, key, scale in ((axes[0], "ghost_fraction_max", 100), (axes[1], "ghost_peak_max", 255)):
            ax.bar(xs, [scale * x[key] if x else math.nan for x in runs], w, label=label)
    for ax, ylabel in zip(axes, ("energy outside the shadow, worst view (%)",
                                 "brightest ghost, worst view (grey values)")):
        ax.set_xticks(range(len(g["pads"])), [f"pad {p:g}" for p in g["pads"]])
        ax.set(yscale="log", ylabel=ylabel, xlabel="zero-padding fraction per axis")
    save(fig, path("ghosts"), f"Aliasing ghosts without zero padding ({len(g['views'])} views)\n{subtitle(r)}",
         legends=axes, fontsize=7.5)

    d = r["dishing"]
    fig, ax = plt.subplots(figsize=(10, 6), dpi=110)
    for x in d["runs"]:
        deap = "deapodised" if x["deapodize"] else "not deapodised"
        ax.plot([p / d["radius"] for p in d["position"]], [math.nan if y is None else y for y in x["ratio"]],
                color=KERNELS.get(x["interp"], ("", "tab:gray"))[1], ls="-" if x["deapodize"] else "--",
                label=f"{x['interp']} {deap} (dishing {100 * x['dishing']:.2g} %)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvspan(0.6, 0.75, color="0.9", zorder=0)
    ax.axvspan(-0.75, -0.6, color="0.9", zorder=0, label="edge window (0.6-0.75 R)")
    ax.set(xlim=(-1, 1), xlabel="position across the shadow, s / R", ylabel="FVR projection / exact projection")
    save(fig, path("dishing"), f"Dishing: uniform ball {d['n']}^3, view {d['view']}, pad {d['pad']:g}\n{subtitle(r)}",
         legends=[ax], fontsize=8, loc="lower center")

    d = r["depth"]
    ok, bad = [x for x in d["runs"] if x["allowed"]], [x for x in d["runs"] if not x["allowed"]]
    fig, ax = plt.subplots(figsize=(9, 5.5), dpi=110)
    ax.plot([x["levels"] for x in ok], [x["rel_l2_level_M_max"] for x in ok], "o-",
            label="level-M image vs exact, worst view")
    ax.plot([x["levels"] for x in ok], [max(x["rel_l2_level_0_max"], 1e-12) for x in ok], "s--",
            label="level-0 image vs exact")
    if ok and bad:
        ax.plot([x["levels"] for x in bad], [2 * max(x["rel_l2_level_M_max"] for x in ok)] * len(bad), "x",
                color="crimson", ms=12, mew=2.5, label=f"refused by the library (exit {bad[0]['refusal_kind']})")
        ax.text(0.02, 0.97, "first refusal: " + textwrap.fill(bad[0]["refusal"], 60), transform=ax.transAxes,
                fontsize=7.5, color="crimson", va="top")
    ax.set(yscale="log", xlabel="decomposition depth M", ylabel="relative L2 error against the analytic projection")
    save(fig, path("depth"), f"M too deep: {d['volume']}, {d['wavelet']}, {len(d['views'])} views\n{subtitle(r)}",
         legends=[ax], fontsize=8, loc="center right")

    g = r["interp"]["grid"]
    runs = [x for x in g["runs"] if "error" not in x]
    deltas = [x["delta_deg"] for x in runs]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), dpi=110)
    axes[0].plot(deltas, [100 * x["within5_worst"] for x in runs], "o-", label="this library, worst view")
    axes[0].plot([5, 10], [98, 93], "*", color="crimson", ms=14, label="paper Fig. 4 (worst view)")
    axes[0].set_ylabel("pixels within 5 grey values of direct FWVR (%)")
    axes[1].plot(deltas, [x["grey_rms_max"] for x in runs], "o-", label="worst view")
    axes[1].plot(deltas, [x["grey_rms_median"] for x in runs], "s--", label="median view")
    axes[1].set(xscale="log", yscale="log", ylabel="grey RMS difference from direct FWVR")
    for ax in axes:
        ax.set_xticks(deltas, [f"{v:g}" for v in deltas])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("stack increment, delta theta = delta phi (deg)")
    save(fig, path("grid"), f"Coarse angle grids, level M = {g['levels']}, {g['views']}\n{g['volume']}; {subtitle(r)}",
         legends=axes, fontsize=8)

    p = r["interp"]["pole"]
    fig, ax = plt.subplots(figsize=(10, 5.5), dpi=110)
    for x, (m, col) in zip(p["runs"], (("o", "tab:red"), ("s", "tab:blue"))):
        per = x["pole"]["per_view"]
        ax.plot([v["view"][0] for v in per], [v["grey_rms"] for v in per], m, color=col, alpha=0.7,
                label=f"pole refinement {x['pole_refine']} ({x['nodes']} nodes): views with theta < 10 deg")
        ax.axhline(x["equator"]["grey_rms_max"], color=col, ls=":",
                   label=f"refinement {x['pole_refine']}: worst equator view")
    ax.set(yscale="log", xlabel="view polar angle theta (deg)", ylabel="grey RMS difference from direct FWVR")
    save(fig, path("pole"), f"Near the pole: {p['dtheta_deg']:g} deg grid, level M = {p['levels']}\n{p['volume']}; "
         f"{subtitle(r)}", legends=[ax], fontsize=8)


def compact(r, path):
    ct = r.get("cthead", {})
    if "int16" not in ct:
        return
    names = [s["scheme"] for s in ct["int16"]]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5), dpi=110)
    a.bar(names, [s["max_rel_l2"] for s in ct["int16"]], label="int16 vs float32 (worst view)")
    a.axhline(ct["interp_es4_vs_es8_max_rel_l2"], color="tab:red", ls="--", label="es4 vs es8 slice kernel")
    a.axhline(1e-4, color="gray", ls=":", label="issue 6 target 1e-4")
    a.set(yscale="log", ylabel="relative L2 error of the image")
    b.bar(names, [s["max_grey_rms"] for s in ct["int16"]], color="tab:green", label="grey RMS (worst view)")
    b.bar(names, [s["max_grey_linf"] for s in ct["int16"]], color="none", edgecolor="black",
          label="grey L∞ (worst view)")
    b.set(yscale="log", ylabel="grey values (0–255 over the float32 image's range)")
    for ax in (a, b):
        ax.set_xlabel("int16 scale shared by")
        ax.tick_params(axis="x", rotation=20)
    save(fig, path, f"int16 spectrum error on the CThead {'×'.join(map(str, ct['dims']))} ({len(ct['views'])} views)\n"
         f"{subtitle(r)}", legends=(a, b), fontsize=8)


INTERP_NAMES = {"d10": "Δ = 10°", "d5": "Δ = 5°", "d10x5": "Δθ = 10°, Δφ = 5°",
                "d10-hemisphere": "Δ = 10°, hemisphere", "d10-K1": "Δ = 10°, regular grid (K = 1)"}
INTERP_COLOURS = {"d10": "tab:blue", "d5": "tab:orange", "d10x5": "tab:green", "d10-hemisphere": "tab:red",
                  "d10-K1": "tab:purple"}


def interp(d, prefix, sfx):
    label = lambda x: f"{INTERP_NAMES.get(x['stack'], x['stack'])}, {x['scheme']}"
    style = lambda x: dict(color=INTERP_COLOURS.get(x["stack"], "k"), ls="-" if x["scheme"] == "bilinear" else "--",
                           lw=0.9)
    title = lambda what: (f"{what}\nCThead {'×'.join(map(str, d['dims']))}, M = {d['levels']}, image "
                          f"{d['image']['width']}², C^M {d['coef_size']}²; {d['device']['name']}")
    runs = d["runs"]
    for key, sel, xl, name in (("phi_sweep_theta90", [x for x in runs if x["stack"] in ("d10", "d5", "d10x5")],
                                "φ, θ = 90°", "phi"),
                               ("theta_sweep_phi45",
                                [x for x in runs if x["scheme"] == "bilinear" or x["stack"] in ("d10", "d5")],
                                "θ, φ = 45° (through both poles)", "theta")):
        fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))  # Fig. 3: the errors over the sweep
        for x in sel:
            xs = np.arange(len(x[key]["grey_linf"])) * d["step_deg"]
            a.plot(xs, x[key]["grey_linf"], label=label(x), **style(x))
            b.plot(xs, x[key]["grey_rms"], label=label(x), **style(x))
        b.axhline(1.0, color="grey", ls=":", label="paper: L2 < 1 grey value")
        a.set_ylabel("L∞ (grey values)"), b.set_ylabel("L2 = RMS (grey values)")
        for ax in (a, b):
            ax.set_xlabel(f"{xl} (degrees)"), ax.grid(alpha=0.3)
        save(fig, f"{prefix}_fig3_{name}{sfx}.png", title("interpolated vs direct FWVR"), 9, 0.9, (a, b), fontsize=7)
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))  # Fig. 4: cumulative histograms at the worst view
        for ax, stack in zip(axes, ("d10", "d5")):
            for x in [x for x in runs if x["stack"].startswith(stack) and (stack != "d5" or x["stack"] == "d5")]:
                s = x[key]
                ax.plot(100 * np.array(s["worst_cumulative"][:31]), label=f"{label(x)}: {100 * s['worst_within5']:.2f} "
                        f"% at {s['worst_view_deg'][0]:.0f}°, {s['worst_view_deg'][1]:.0f}°", **style(x))
            if name == "phi":
                ax.plot([5], [{"d10": 93, "d5": 98}[stack]], "kv", label="paper (bilinear)")
            ax.axvline(5, color="grey", ls=":")
            ax.set(xlim=(0, 30), ylim=(85, 100.3), xlabel="|interpolated − direct| (grey values)",
                   ylabel="% of pixels within", title=f"{INTERP_NAMES[stack]}: cumulative histogram at the worst view")
        save(fig, f"{prefix}_fig4_{name}{sfx}.png", title(f"Fig. 4, {xl}"), 9, 0.9, axes, fontsize=7, loc="lower right")
    panels = sorted([x for x in runs if x["stack"] in ("d10", "d5")
                     and os.path.exists(x["phi_sweep_theta90"]["worst_difference_npy"])],
                    key=lambda x: (x["stack"] != "d10", x["scheme"]))
    if panels:  # Fig. 5: difference images at the worst view of the φ sweep
        fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels) + 0.8, 3.9), squeeze=False)
        for ax, x in zip(axes[0], panels):
            s = x["phi_sweep_theta90"]
            im = ax.imshow(np.load(s["worst_difference_npy"]), cmap="RdBu_r", vmin=-20, vmax=20)
            ax.set_title(f"{label(x)}\n{100 * s['worst_within5']:.2f} % within 5, L∞ {s['worst_grey_linf']:.1f}",
                         fontsize=7)
        bar = fig.colorbar(im, ax=list(axes[0]), shrink=0.85)
        bar.set_label("interpolated − direct (grey values, ±20)", fontsize=7)
        fig.suptitle(title("Fig. 5, worst view of the φ sweep"), fontsize=8)
        fig.savefig(f"{prefix}_fig5{sfx}.png", dpi=90)  # no tight layout: the colour bar spans the panels
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))  # where the error lives: radial spectrum of the worst-view difference
    for x in [x for x in runs if x["scheme"] == "bilinear" and x["stack"] in ("d10", "d5", "d10x5")]:
        f = x["phi_sweep_theta90"]["worst_difference_npy"]
        if os.path.exists(f):
            diff = np.load(f)
            p = np.abs(np.fft.fft2(diff)) ** 2
            freq = np.meshgrid(np.fft.fftfreq(diff.shape[1]), np.fft.fftfreq(diff.shape[0]))
            rad = np.hypot(*freq).ravel() * d["slice_size"]
            order = np.argsort(rad)
            keep = rad[order] <= 1.5 * d["coef_size"]
            ax.plot(rad[order][keep][::50], 100 * (np.cumsum(p.ravel()[order]) / p.sum())[keep][::50], label=label(x),
                    **style(x))
            ax.axvline(180 / (math.pi * x["dphi_deg"]), color=style(x)["color"], ls=":")
    ax.axvline(d["coef_size"] / 2, color="k", ls="--", label="band edge of C^M")
    ax.set(xlabel="radius of the difference's spectrum (slice bins)", ylabel="% of the difference's energy within")
    ax.set_title(title("error budget at the worst view of the φ sweep (dotted: radius · Δφ = 1 bin)"), fontsize=8)
    save(fig, f"{prefix}_budget{sfx}.png", "", top=1, legends=[ax], fontsize=7, loc="lower right")


def interp_memory(data, path):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for d in data:
        for x in d["runs"]:
            mib = x["stack_bytes"] / 2 ** 20
            for ax, key in zip(axes, ("phi_sweep_theta90", "theta_sweep_phi45")):
                ax.plot(mib, 100 * x[key]["worst_within5"], "o" if d["levels"] == 3 else "s", ls="none",
                        color=INTERP_COLOURS.get(x["stack"], "k"), mfc="none" if x["scheme"] == "cubic" else None)
                ax.annotate(f"{x['stack']} {x['scheme'][:2]} M{d['levels']}", (mib, 100 * x[key]["worst_within5"]),
                            fontsize=6)
    for ax, what in zip(axes, ("θ = 90°, φ sweep", "φ = 45°, θ sweep")):
        ax.axhline(98, color="grey", ls=":"), ax.axhline(99.5, color="grey", ls=":")
        ax.set(xscale="log", xlabel="stack memory (MiB)", ylabel="worst-view % within 5 grey values",
               title=f"{what}: open = Catmull–Rom; o M = 3, □ M = 2")
    save(fig, path, f"View interpolation: accuracy against stack memory ({data[0]['device']['name']})", 9, 0.93)


def main(argv):
    res, _, sfx = parse_args(argv)
    out = lambda stem: os.path.join(res, f"{stem}{sfx}.png")
    for stem, draw in (("pareto", pareto), ("peers", peers), ("scaling", scaling), ("compact", compact)):
        r = load(os.path.join(res, f"{stem}{sfx}.json"))
        if r:
            draw(r, out("compact_int16" if stem == "compact" else stem))
    r = load(os.path.join(res, f"stability{sfx}.json"))
    if r:
        stability(r, res, sfx)
    data = {stem: d for stem, d in interp_files(res, sfx).items() if "runs" in d}
    for stem, d in data.items():
        interp(d, os.path.join(res, stem), sfx)
    if data:
        interp_memory(list(data.values()), out("interp_memory"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
