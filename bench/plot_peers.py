#!/usr/bin/env python3
"""Draws the peers chart of fwvr-peers (issue 5).

usage: plot_peers.py RESULT.json OUT.png

Left: time per slice vs relative error of the slice values (log-log) for FINUFFT at each
tolerance (single / double precision, one slice per call and batched) and for our slice
kernels, on the same points of the same volume. Right: median ms per CThead view of the
FVR frame, the ray caster at equal phantom accuracy and plastimatch's exact DRR (log
scale). A skipped peer is written on the chart as skipped. Exits 3 without matplotlib.
"""
import json
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("plot_peers.py: matplotlib is not installed; chart skipped\n")
    sys.exit(3)

OURS = {"bspline3": ("o", "tab:blue"), "es4": ("P", "tab:green"), "es6": ("X", "tab:orange"), "es8": ("*", "tab:red")}


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    r = json.load(open(argv[1]))
    dev = r["device"]["name"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(14, 6), dpi=110, gridspec_kw={"width_ratios": [3, 2]})

    fn = r["finufft"]
    if "skipped" in fn:
        ax.text(0.5, 0.5, "FINUFFT skipped:\n" + fn["skipped"], ha="center", va="center", transform=ax.transAxes, wrap=True)
    else:
        for prec, col in (("single", "tab:purple"), ("double", "tab:brown")):
            runs = [x for x in fn["runs"] if x["precision"] == prec]
            if not runs:
                continue
            ax.plot([x["ms_single"] for x in runs], [x["rel_err"] for x in runs], "-s", color=col,
                    label=f"FINUFFT {prec}, one slice per call")
            ax.plot([x["ms_batched"] for x in runs], [x["rel_err"] for x in runs], "--s", color=col, mfc="none",
                    label=f"FINUFFT {prec}, {fn['views']} slices per call (per slice)")
            for x in runs:
                ax.annotate(f"{x['eps']:.0e}", (x["ms_single"], x["rel_err"]), textcoords="offset points",
                            xytext=(5, 3), fontsize=7, color=col)
        for o in fn["ours_errors"]:
            m, col = OURS.get(o["interp"], ("o", "black"))
            face = col if o["pad"] < 0.5 else "none"
            ax.scatter([o["slice_ms"]], [max(o["rel_err"], 1e-12)], marker=m, s=110, facecolors=face, edgecolors=col,
                       label=f"fwvr {o['interp']} pad {o['pad']:.1f} (slice kernel)", zorder=3)
        v = fn["volume"]
        ax.set_title(f"Slice values vs FINUFFT reference: {v['name']}, {fn['points_per_view']} points per slice\n"
                     f"(fwvr on {dev}; FINUFFT {fn['finufft_version']} on the CPU, {fn['nthreads']} threads)", fontsize=9)
        ax.legend(fontsize=7, loc="best")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time per slice [ms]")
    ax.set_ylabel("relative L2 error of the slice values [-]")
    ax.grid(True, which="both", alpha=0.3)

    ct = r["cthead"]
    if "skipped" in ct:
        bx.text(0.5, 0.5, "CThead skipped:\n" + ct["skipped"], ha="center", va="center", transform=bx.transAxes, wrap=True)
        fig.tight_layout()
        fig.savefig(argv[2])
        return 0
    names = ["FVR frame\n(es4, pad 0.2)", f"ray caster\n({ct['raycast']['sampling']}, step {ct['raycast']['step']:g})"]
    vals = [ct["fvr"]["frame_wall_ms"]["median"], ct["raycast"]["frame_wall_ms"]["median"]]
    pl = ct["plastimatch"]
    if "skipped" in pl:
        bx.text(0.5, 0.15, "plastimatch skipped:\n" + pl["skipped"], ha="center", transform=bx.transAxes, fontsize=8, wrap=True)
    else:
        names += ["plastimatch\nexact DRR (net)", "plastimatch\nwhole process"]
        vals += [pl["net_ms_median"], pl["gross_ms"]["median"]]
    bars = bx.bar(range(len(vals)), vals, color=["tab:green", "tab:gray", "tab:red", "salmon"][: len(vals)])
    for b, val in zip(bars, vals):
        bx.annotate(f"{val:.1f} ms\n({val / vals[0]:.0f}x)" if val != vals[0] else f"{val:.1f} ms", (b.get_x() + b.get_width() / 2, val),
                    ha="center", va="bottom", fontsize=8)
    bx.set_xticks(range(len(vals)))
    bx.set_xticklabels(names, fontsize=8)
    bx.set_yscale("log")
    bx.set_ylim(min(vals) / 2, max(vals) * 3)  # room for the labels above the bars
    bx.set_ylabel("median time per view [ms]")
    dims = "x".join(str(d) for d in ct["dims"])
    bx.set_title(f"One X-ray image of the CThead {dims}, {ct['image'][0]}x{ct['image'][1]} px,\n"
                 f"median of {ct['views']} views (fwvr on {dev})", fontsize=9)
    bx.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
