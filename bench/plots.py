#!/usr/bin/env python3
"""Draws the charts of bench/results from the JSON that fwvr-bench's studies leave there (one per JSON found).

usage: plots.py [RESULTS_DIR] [--quick]   (--quick: the *_quick.json, charts *_quick.png)
Most charts are specs for chart(): per panel, axis settings and Axes method calls. Exits 3 without matplotlib.
"""
import math
import os
import sys
import textwrap
from statistics import median

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    import numpy as np
except ImportError:
    sys.stderr.write("plots.py: matplotlib or numpy is not installed; charts skipped\n")
    sys.exit(3)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summarize import (STACK_NAMES, SWEEPS, grid_runs, interp_files, load, pareto_front, pareto_of, parse_args,  # noqa: E402
                       pole_runs, scaling_series)

KERNELS = {"nearest": ("s", "tab:gray"), "trilinear": ("^", "tab:olive"), "keys": ("D", "tab:purple"),
           "bspline3": ("o", "tab:blue"), "es4": ("P", "tab:green"), "es6": ("X", "tab:orange"),
           "es8": ("*", "tab:red")}
GRID = ("grid", (True,), {"which": "both", "alpha": 0.3})
COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
OUT = None  # a chart's stem -> its path (RESULTS_DIR, the run's suffix); set by main


def subtitle(r):
    m, d = r.get("machine", {}), r.get("device", {})
    return f"{m.get('cpu_model', '')}, {m.get('logical_cores', '?')} cores; OpenCL device {d.get('name', '')}"


def call(method, *args, **kw):
    """One Axes method call of a chart spec; transform="axes" stands for the axes' own coordinates."""
    return method, args, kw


def chart(name, title, panels, size=(13, 5.5), legend=None, tsize=10, top=0.92, dpi=110, **sub):
    """Draws the chart `name` (its stem): panels side by side, each (ax.set keywords, [call(...)]): the settings
    first, then the calls, then a legend of `legend`'s keywords (None: none) on each."""
    fig, axes = plt.subplots(1, len(panels), figsize=size, dpi=dpi, squeeze=False, **sub)
    for ax, (settings, calls) in zip(axes[0], panels):
        ax.set(**settings)
        for method, args, kw in calls:
            getattr(ax, method)(*args, **dict(kw, transform=ax.transAxes) if kw.get("transform") == "axes" else kw)
        if legend is not None:
            ax.legend(**legend)
    if title:
        fig.suptitle(title, fontsize=tsize)
    fig.tight_layout(rect=(0, 0, 1, top))
    fig.savefig(OUT(name))
    plt.close(fig)
    print(f"plots.py: wrote {OUT(name)}")


def skipped(what, reason, y=0.5, width=40, **kw):
    return call("text", 0.5, y, f"{what} skipped:\n" + textwrap.fill(reason, width), ha="center", transform="axes",
                **kw)


def pareto(r):
    cfgs = [c for c in pareto_of(r) if "ms_median" in c]
    pads, front, calls = sorted({c["pad"] for c in cfgs if c["method"] == "fvr"}), pareto_front(cfgs), [GRID]
    for c in cfgs:
        m, col = KERNELS.get(c["interp"], ("o", "tab:cyan"))
        xy = ([c["ms_median"]], [max(c["rel_l2_worst"], 1e-12)])
        calls.append(call("scatter", *xy, marker=m, s=40 + 25 * pads.index(c["pad"]), edgecolors=col, linewidths=1.3,
                          facecolors=col if c["deapodize"] else "none", zorder=3) if c["method"] == "fvr" else
                     call("scatter", *xy, marker="v" if c["interp"] == "trilinear" else "h", s=80 * c["step"] ** -0.5,
                          facecolors="none", edgecolors="black", linewidths=1.6, zorder=3))
    calls.append(call("step", [c["ms_median"] for c in front], [c["rel_l2_worst"] for c in front], where="post",
                      color="crimson", ls="--", zorder=2))
    last = None  # label only front points that are apart on the log-log plot (bigger = more pad, filled = deap)
    for c in front:
        pt = (math.log10(c["ms_median"]), math.log10(max(c["rel_l2_worst"], 1e-12)))
        if last is None or abs(pt[0] - last[0]) >= 0.08 or abs(pt[1] - last[1]) >= 0.25:
            calls.append(call("annotate", c["label"], (c["ms_median"], c["rel_l2_worst"]), xytext=(6, -10),
                              textcoords="offset points", fontsize=6.5, color="crimson"))
            last = pt
    calls += [call("annotate", f"{text}\n{c['label']}", (c["ms_median"], c["rel_l2_worst"]), xytext=(25, dy),
                   fontsize=8, textcoords="offset points", fontweight="bold",
                   arrowprops=dict(arrowstyle="->", color="k"))
              for c in cfgs for key, text, dy in (("paper", "paper", 18), ("default", "library default", -22))
              if c.get(key)]
    handles = [Line2D([], [], marker=mk, color=col, ls="none", label=k) for k, (mk, col) in KERNELS.items()
               if any(c["interp"] == k for c in cfgs)]
    handles += [Line2D([], [], marker=mk, color="k", mfc="none", ls="none", label=f"ray caster {k}")
                for mk, k in (("v", "trilinear"), ("h", "cubic"))]
    handles += [Line2D([], [], color="crimson", ls="--", label="Pareto front"),
                Line2D([], [], ls="none", label="filled: deapodised; larger: more pad / finer step")]
    axes = dict(xscale="log", yscale="log", xlabel="median time per frame (ms)",
                ylabel="worst relative L2 error over the views")
    chart("pareto", f"FVR accuracy vs speed, Gaussian blobs 64^3, {r['settings']['views']} views\n{subtitle(r)}",
          [(axes, calls)], (10, 7), dict(handles=handles, fontsize=7.5, ncol=2), 9, dpi=120)


def peers(r):
    fn = r["finufft"]
    a, b, bset = [GRID], [], {}
    if "skipped" in fn:
        a.append(skipped("FINUFFT", fn["skipped"], width=50))
    else:
        for prec, col in (("single", "tab:purple"), ("double", "tab:brown")):
            runs = [x for x in fn["runs"] if x["precision"] == prec]
            a += [call("plot", [x[key] for x in runs], [x["rel_err"] for x in runs], ls, color=col,
                       label=f"FINUFFT {prec}, {what}")
                  for key, ls, what in (("ms_single", "-s", "one slice per call"),
                                        ("ms_batched", "--s", "batched, per slice"))]
            a += [call("annotate", f"{x['eps']:.0e}", (x["ms_single"], x["rel_err"]), xytext=(5, 3),
                       textcoords="offset points", fontsize=7, color=col) for x in runs]
        for o in fn["ours_errors"]:
            m, col = KERNELS.get(o["interp"], ("o", "black"))
            a.append(call("scatter", [o["slice_ms"]], [max(o["rel_err"], 1e-12)], marker=m, s=110, edgecolors=col,
                          facecolors=col if o["pad"] < 0.5 else "none", label=f"fwvr {o['interp']} pad {o['pad']:.1f}",
                          zorder=3))
        a += [call("set_title", f"Slice values vs FINUFFT reference: {fn['volume']['name']}, {fn['points_per_view']} "
                   "points per slice", fontsize=9), call("legend", fontsize=7)]
    p = r.get("processes", {"skipped": "not measured by this run"})
    if "skipped" in p or "skipped" in p["fwvr"]:
        b.append(skipped("Whole processes", p.get("skipped") or p["fwvr"]["skipped"]))
    else:  # measured medians, and the line T(1) + (N - 1) x per extra view through them
        ns_line = np.geomspace(1, max(p["counts"]), 60)
        for key, name, col in (("fwvr", "fwvr (FVR)", "tab:green"), ("raycast", "fwvr ray caster", "tab:gray"),
                               ("plastimatch", "plastimatch exact DRR", "tab:red")):
            t = p[key]
            if "skipped" not in t:
                ns = [int(n) for n in t["total_ms"]]
                b += [call("plot", ns, [t["total_ms"][str(n)]["median"] / 1000 for n in ns], "o", color=col,
                           label=f"{name}: {t['one_view_ms'] / 1000:.2f} s + {t['per_extra_view_ms']:.1f} ms per "
                           "extra view"),
                      call("plot", ns_line, (t["one_view_ms"] + (ns_line - 1) * t["per_extra_view_ms"]) / 1000, "--",
                           color=col, lw=0.9)]
        b += [GRID, call("legend", fontsize=7), call("set_xticks", p["counts"], [str(n) for n in p["counts"]])]
        bset = dict(xscale="log", yscale="log", xlabel="views rendered by one process (N)",
                    ylabel="total wall time of the process [s]", title=f"Whole processes, CThead at "
                    f"{p['image']['width']}², {p['rounds']} rounds, medians\ndashed: T(1) + (N − 1) x per extra view")
    axes = dict(xscale="log", yscale="log", xlabel="time per slice [ms]",
                ylabel="relative L2 error of the slice values")
    chart("peers", subtitle(r), [(axes, a), (bset, b)], (14, 6), None, 9, gridspec_kw={"width_ratios": [3, 2]})


def scaling(r):
    sizes, series, panels = r["settings"]["sizes"], scaling_series(r["runs"]), []
    for kind, ylabel in (("frame", "time per frame (ms)"), ("preprocess", "preprocessing time (ms)"),
                         ("memory", "memory (MiB)")):
        calls, scale = [call("set_xscale", "log", base=2), GRID], 1 / 2 ** 20 if kind == "memory" else 1.0
        for i, s in enumerate(v for v in series.values() if v["kind"] == kind and v["n"]):
            col, label = COLOURS[i % len(COLOURS)], s["label"]
            if s["exponent"] is not None:
                label += f": N^{s['exponent']:.2f} (model {s['model_exponent']:.2f})"
                xs = np.geomspace(min(s["n"]), max(s["n"]), 41)
                fit = np.exp(s["log_coefficient"]) * xs ** s["exponent"] * scale
                calls.append(call("plot", xs, fit, color=col, lw=1.1))
            calls.append(call("plot", s["n"], [y * scale for y in s["y"]], "o", color=col, label=label))
        panels.append((dict(yscale="log", xlabel="volume size N (N^3 voxels)", ylabel=ylabel),
                       calls + [call("set_xticks", sizes, [str(n) for n in sizes])]))
    chart("scaling", f"Scaling on the Gaussian-blob phantom N^3 ({r['mode']} run): lines = least-squares power "
          f"fits; legend: fitted exponent (cost model's over the same N)\n{subtitle(r)}", panels, (18, 6.5),
          dict(fontsize=7, loc="upper left"), top=0.93)


def stability(r):
    g = r["ghosts"]
    run = lambda k, c, p: next((x for x in g[k]["runs"] if (x["config"], x["pad"]) == (c, p) and "error" not in x),
                               None)  # noqa: E731
    series = [(f"{name}: {c}", [run(k, c, p) for p in g["pads"]])
              for k, name in (("phantom", "Gaussians 64^3"), ("cthead", "CThead")) if "runs" in g.get(k, {})
              for c in dict.fromkeys(x["config"] for x in g[k]["runs"])]
    w, pads = 0.8 / max(1, len(series)), range(len(g["pads"]))
    chart("stability_ghosts", f"Aliasing ghosts without zero padding ({len(g['views'])} views)\n{subtitle(r)}", [
        (dict(yscale="log", ylabel=ylabel, xlabel="zero-padding fraction per axis"),
         [call("bar", [j + (i - (len(series) - 1) / 2) * w for j in pads],
               [scale * x[key] if x else math.nan for x in runs], w, label=label) for i, (label, runs) in
          enumerate(series)] + [call("set_xticks", pads, [f"pad {p:g}" for p in g["pads"]])])
        for key, scale, ylabel in (("ghost_fraction_max", 100, "energy outside the shadow, worst view (%)"),
                                   ("ghost_peak_max", 255, "brightest ghost, worst view (grey values)"))],
        legend=dict(fontsize=7.5))

    d = r["dishing"]
    calls = [call("plot", [p / d["radius"] for p in d["position"]], [math.nan if y is None else y for y in x["ratio"]],
                  color=KERNELS.get(x["interp"], ("", "tab:gray"))[1], ls="-" if x["deapodize"] else "--",
                  label=f"{x['interp']} {'' if x['deapodize'] else 'not '}deapodised "
                  f"(dishing {100 * x['dishing']:.2g} %)") for x in d["runs"]]
    calls += [call("axhline", 1.0, color="k", lw=0.8), call("axvspan", 0.6, 0.75, color="0.9", zorder=0),
              call("axvspan", -0.75, -0.6, color="0.9", zorder=0, label="edge window (0.6-0.75 R)")]
    chart("stability_dishing", f"Dishing: uniform ball {d['n']}^3, view {d['view']}, pad {d['pad']:g}\n{subtitle(r)}",
          [(dict(xlim=(-1, 1), xlabel="position across the shadow, s / R", ylabel="FVR projection / exact projection"),
            calls)], (10, 6), dict(fontsize=8, loc="lower center"))

    d = r["depth"]
    ok, bad = [x for x in d["runs"] if x["allowed"]], [x for x in d["runs"] if not x["allowed"]]
    calls = [call("plot", [x["levels"] for x in ok], [x["rel_l2_level_M_max"] for x in ok], "o-",
                  label="level-M image vs exact, worst view"),
             call("plot", [x["levels"] for x in ok], [max(x["rel_l2_level_0_max"], 1e-12) for x in ok], "s--",
                  label="level-0 image vs exact")]
    if ok and bad:
        calls += [call("plot", [x["levels"] for x in bad], [2 * max(x["rel_l2_level_M_max"] for x in ok)] * len(bad),
                       "x", color="crimson", ms=12, mew=2.5,
                       label=f"refused by the library (exit {bad[0]['refusal_kind']})"),
                  call("text", 0.02, 0.97, "first refusal: " + textwrap.fill(bad[0]["refusal"], 60), transform="axes",
                       fontsize=7.5, color="crimson", va="top")]
    chart("stability_depth", f"M too deep: {d['volume']}, {d['wavelet']}, {len(d['views'])} views\n{subtitle(r)}",
          [(dict(yscale="log", xlabel="decomposition depth M",
                 ylabel="relative L2 error against the analytic projection"), calls)], (9, 5.5),
          dict(fontsize=8, loc="center right"))


def taper(r):
    t = r.get("taper", {})
    if "runs" not in t:
        return
    n = [x["taper_planes"] for x in t["runs"]]
    views = [call("plot", n, [max(-x["min_over_peak"][i], 1e-9) for x in t["runs"]], "o-",
                  label=f"theta {v[0]:g}, phi {v[1]:g} (1e-9: none negative)") for i, v in enumerate(t["views"])]
    axis = [call("plot", n, [x[k] for x in t["runs"]], "s-", label=label)
            for k, label in (("rel_l2_axis_exact", "vs the voxel sum"),
                             ("rel_l2_axis_tapered_sum", "vs the voxel sum + the taper's gain N/2 s (V_first + V_last)"))]
    chart("stability_taper", f"Truncation: the CThead cut by its box\n{subtitle(r)}",
          [(dict(yscale="log", xlabel="taper planes N", ylabel="-min / peak inside the shadow"), views),
           (dict(yscale="log", xlabel="taper planes N", ylabel="rel L2 of the theta = 0 image"), axis)],
          legend=dict(fontsize=8))


def grid_pole(interp):
    """stability_grid and stability_pole from the interp study's stacks: error vs Δ, and pole refinement 1 vs 2."""
    grid, first = grid_runs(interp), next(iter(interp.values()))
    a, b = [], []
    for data in dict.fromkeys(x["data"] for x in grid):
        runs = [x for x in grid if x["data"] == data]
        deltas = [x["dtheta_deg"] for x in runs]
        a += [call("plot", deltas, [100 * x[k]["worst_within5"] for x in runs], m, label=f"{data}, {what}, worst view")
              for k, m, what in (("phi_sweep_theta90", "o-", "φ sweep"), ("theta_sweep_phi45", "s--", "θ sweep"))]
        b += [call("plot", deltas, [max(x[k]["max_grey_rms"] for k in SWEEPS) for x in runs], "o-",
                   label=f"{data}: worst view"),
              call("plot", deltas, [median(x[SWEEPS[0]]["grey_rms"] + x[SWEEPS[1]]["grey_rms"]) for x in runs], "s--",
                   label=f"{data}: median view")]
    deltas = sorted({x["dtheta_deg"] for x in grid})
    ticks = [call("set_xticks", deltas, [f"{v:g}" for v in deltas]),
             call("tick_params", axis="x", which="minor", labelbottom=False)]
    xlabel = "stack increment, delta theta = delta phi (deg)"
    chart("stability_grid", f"Coarse angle grids (bilinear, K = 2; the interp study's stacks)\n{subtitle(first)}", [
        (dict(xlabel=xlabel, ylabel="pixels within 5 grey values of direct FWVR (%)"),
         a + [call("plot", [5, 10], [98, 93], "*", color="crimson", ms=14, label="paper Fig. 4 (worst view)")] + ticks),
        (dict(xscale="log", yscale="log", xlabel=xlabel, ylabel="grey RMS difference from direct FWVR"), b + ticks)],
        legend=dict(fontsize=8))

    calls, colours = [], plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, x in enumerate(pole_runs(interp)):
        col, p = colours[i % len(colours)], x["pole"]
        calls += [call("plot", p["from_pole_deg"], p["grey_rms_per_view"], "os"[x["pole_refine"] - 1], color=col,
                       alpha=0.7, label=f"{x['data']}, pole refinement {x['pole_refine']} ({x['nodes']} nodes): "
                       "views within 10 deg of a pole"),
                  call("axhline", x["phi_sweep_theta90"]["max_grey_rms"], color=col, ls=":",
                       label=f"{x['data']}, refinement {x['pole_refine']}: worst equator view")]
    chart("stability_pole", f"Near the pole: 10 deg grid, theta sweep at phi = 45 deg\n{subtitle(first)}",
          [(dict(yscale="log", xlabel="angle from the nearest pole (deg)",
                 ylabel="grey RMS difference from direct FWVR"), calls)], (10, 5.5), dict(fontsize=8))


def compact(r):
    ct = r.get("cthead", {})
    if "int16" not in ct:
        return
    s, ticks, xl = ct["int16"], call("tick_params", axis="x", rotation=20), dict(xlabel="int16 scale shared by")
    bars = lambda k, **kw: call("bar", [x["scheme"] for x in s], [x[k] for x in s], **kw)  # noqa: E731
    chart("compact_int16", f"int16 spectrum error on the CThead {'×'.join(map(str, ct['dims']))} "
          f"({len(ct['views'])} views)\n{subtitle(r)}", [
              (dict(xl, yscale="log", ylabel="relative L2 error of the image"),
               [bars("max_rel_l2", label="int16 vs float32 (worst view)"),
                call("axhline", ct["interp_es4_vs_es8_max_rel_l2"], color="tab:red", ls="--",
                     label="es4 vs es8 slice kernel"),
                call("axhline", 1e-4, color="gray", ls=":", label="target 1e-4"), ticks]),
              (dict(xl, yscale="log", ylabel="grey values (0–255 over the float32 image's range)"),
               [bars("max_grey_rms", color="tab:green", label="grey RMS (worst view)"),
                bars("max_grey_linf", color="none", edgecolor="black", label="grey L∞ (worst view)"), ticks])],
          (12, 5), dict(fontsize=8))


INTERP_COLOURS = {"d10": "tab:blue", "d5": "tab:orange", "d10x5": "tab:green", "d10-hemisphere": "tab:red",
                  "d10-K1": "tab:purple"}


def interp(d, stem):
    label = lambda x: f"{STACK_NAMES.get(x['stack'], x['stack'])}, {x['scheme']}"  # noqa: E731
    style = lambda x: dict(color=INTERP_COLOURS.get(x["stack"], "k"), ls="-" if x["scheme"] == "bilinear" else "--",
                           lw=0.9)  # noqa: E731
    title = lambda what: (f"{what}\nCThead {'×'.join(map(str, d['dims']))}, M = {d['levels']}, image "
                          f"{d['image']['width']}², C^M {d['coef_size']}²; {d['device']['name']}")  # noqa: E731
    runs = d["runs"]
    for key, sel, xl, name in (("phi_sweep_theta90", [x for x in runs if x["stack"] in ("d10", "d5", "d10x5")],
                                "φ, θ = 90°", "phi"),
                               ("theta_sweep_phi45", [x for x in runs if x["stack"] in INTERP_COLOURS and
                                                      (x["scheme"] == "bilinear" or x["stack"] in ("d10", "d5"))],
                                "θ, φ = 45° (through both poles)", "theta")):
        sweep = lambda k: [call("plot", np.arange(len(x[key][k])) * d["step_deg"], x[key][k], label=label(x),
                                **style(x)) for x in sel] + [call("grid", alpha=0.3)]  # noqa: E731
        chart(f"{stem}_fig3_{name}", title("interpolated vs direct FWVR"), [  # Fig. 3: errors over the sweep
            (dict(xlabel=f"{xl} (degrees)", ylabel="L∞ (grey values)"), sweep("grey_linf")),
            (dict(xlabel=f"{xl} (degrees)", ylabel="L2 = RMS (grey values)"), sweep("grey_rms") + [
                call("axhline", 1.0, color="grey", ls=":", label="paper: L2 < 1 grey value")])],
            (12, 4.2), dict(fontsize=7), 9, 0.9, 100)
        panels = []  # Fig. 4: cumulative histograms at the worst view
        for stack in ("d10", "d5"):
            calls = [call("plot", 100 * np.array(s["worst_cumulative"][:31]), label=f"{label(x)}: "
                          f"{100 * s['worst_within5']:.2f} % at {s['worst_view_deg'][0]:.0f}°, "
                          f"{s['worst_view_deg'][1]:.0f}°", **style(x))
                     for x, s in ((x, x[key]) for x in runs if x["stack"].startswith(stack)
                                  and (stack != "d5" or x["stack"] == "d5"))]
            if name == "phi":
                calls.append(call("plot", [5], [{"d10": 93, "d5": 98}[stack]], "kv", label="paper (bilinear)"))
            panels.append((dict(xlim=(0, 30), ylim=(85, 100.3), xlabel="|interpolated − direct| (grey values)",
                                ylabel="% of pixels within",
                                title=f"{STACK_NAMES[stack]}: cumulative histogram at the worst view"),
                           calls + [call("axvline", 5, color="grey", ls=":")]))
        chart(f"{stem}_fig4_{name}", title(f"Fig. 4, {xl}"), panels, (12, 4.2),
              dict(fontsize=7, loc="lower right"), 9, 0.9, 100)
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
        fig.savefig(OUT(f"{stem}_fig5"), dpi=90)  # no tight layout: the colour bar spans the panels
        plt.close(fig)
    calls = []  # where the error lives: radial spectrum of the worst-view difference
    for x in [x for x in runs if x["scheme"] == "bilinear" and x["stack"] in ("d10", "d5", "d10x5")]:
        f = x["phi_sweep_theta90"]["worst_difference_npy"]
        if os.path.exists(f):
            diff = np.load(f)
            p = np.abs(np.fft.fft2(diff)) ** 2
            rad = np.hypot(*np.meshgrid(np.fft.fftfreq(diff.shape[1]), np.fft.fftfreq(diff.shape[0]))).ravel()
            order = np.argsort(rad * d["slice_size"])
            rad = rad[order] * d["slice_size"]
            keep = rad <= 1.5 * d["coef_size"]
            calls += [call("plot", rad[keep][::50], 100 * (np.cumsum(p.ravel()[order]) / p.sum())[keep][::50],
                           label=label(x), **style(x)),
                      call("axvline", 180 / (math.pi * x["dphi_deg"]), color=style(x)["color"], ls=":")]
    calls += [call("axvline", d["coef_size"] / 2, color="k", ls="--", label="band edge of C^M"),
              call("set_title", title("error budget at the worst view of the φ sweep (dotted: radius · Δφ = 1 bin)"),
                   fontsize=8)]
    chart(f"{stem}_budget", "", [(dict(xlabel="radius of the difference's spectrum (slice bins)",
                                       ylabel="% of the difference's energy within"), calls)],
          (7.5, 4.2), dict(fontsize=7, loc="lower right"), top=1, dpi=100)


def interp_memory(data):
    panels = []
    for key, what in (("phi_sweep_theta90", "θ = 90°, φ sweep"), ("theta_sweep_phi45", "φ = 45°, θ sweep")):
        calls = [call("axhline", 98, color="grey", ls=":"), call("axhline", 99.5, color="grey", ls=":")]
        for d, x in ((d, x) for d in data for x in d["runs"]):
            xy = (x["stack_bytes"] / 2 ** 20, 100 * x[key]["worst_within5"])
            calls += [call("plot", *xy, "o" if d["levels"] == 3 else "s", ls="none",
                           color=INTERP_COLOURS.get(x["stack"], "k"), mfc="none" if x["scheme"] == "cubic" else None),
                      call("annotate", f"{x['stack']} {x['scheme'][:2]} M{d['levels']}", xy, fontsize=6)]
        panels.append((dict(xscale="log", xlabel="stack memory (MiB)", ylabel="worst-view % within 5 grey values",
                            title=f"{what}: open = Catmull–Rom; o M = 3, □ M = 2"), calls))
    chart("interp_memory", f"View interpolation: accuracy against stack memory ({data[0]['device']['name']})", panels,
          (12, 4.2), None, 9, 0.93, 100)


def tolerance(r):
    err, cost = [GRID, call("plot", [1e-6, 1e-1], [1e-6, 1e-1], "k--", label="measured = eps")], [GRID]
    for i, v in enumerate(r["volumes"]):
        ps = [p for p in v["plans"] if "plan" in p]
        err.append(call("plot", [p["tolerance"] for p in ps], [p["plan"]["error"] for p in ps], "o-", color=f"C{i}",
                        label=v["volume"]))
        ps = [p for p in ps if "cost_ratio" in p]
        cost.append(call("plot", [p["tolerance"] for p in ps], [p["cost_ratio"] for p in ps], "o-", color=f"C{i}",
                         label=v["volume"]))
    cost.append(call("axhline", 1.3, color="crimson", ls="--", label="target 1.3"))
    log = dict(xscale="log", xlabel="tolerance eps")
    chart("tolerance", f"--tol planner: achieved error and cost vs the sweep's cheapest setting meeting eps\n"
          f"{subtitle(r)}",
          [(dict(log, yscale="log", ylabel="worst measured rel L2 of the plan"), err),
           (dict(log, ylabel="plan cost / sweep optimum"), cost)], legend=dict(fontsize=8))


def main(argv):
    global OUT
    res, _, sfx = parse_args(argv)
    OUT = lambda stem: os.path.join(res, f"{stem}{sfx}.png")  # noqa: E731
    for stem, draw in (("tolerance", pareto), ("peers", peers), ("scaling", scaling), ("compact", compact),
                       ("tolerance", tolerance), ("stability", stability), ("stability", taper)):
        r = load(os.path.join(res, f"{stem}{sfx}.json"))
        if r:
            draw(r)
    data = {stem: d for stem, d in interp_files(res, sfx).items() if "runs" in d}
    for stem, d in data.items():
        interp(d, stem)
    if data:
        interp_memory(list(data.values()))
        grid_pole(data)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
