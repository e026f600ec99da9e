#!/usr/bin/env python3
"""Draws the compact-spectrum chart of compact-bench (issue 6).

usage: plot_compact.py compact.json OUT.png

Left: the error int16 storage adds to CThead images (worst relative L2 over the views,
against the float32 spectrum) per scale-block scheme, next to the error the default slice
kernel already carries (es4 against es8, both float32): quantisation only matters where its
bar reaches the interpolation line. Right: worst grey-value RMS (DESIGN.md grey values).
Exits 3 without matplotlib.
"""
import json
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("plot_compact.py: matplotlib is not installed; chart skipped\n")
    sys.exit(3)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        r = json.load(f)
    ct = r["cthead"]
    schemes = ct["int16"]
    names = [s["scheme"] for s in schemes]
    interp = ct["interp_es4_vs_es8_max_rel_l2"]
    m = r.get("machine", {})
    device = r.get("device", "OpenCL CPU device (PoCL)")
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5), dpi=110)
    a.bar(names, [s["max_rel_l2"] for s in schemes], color="tab:blue", label="int16 vs float32 (worst view)")
    a.axhline(interp, color="tab:red", ls="--", label=f"es4 vs es8 slice kernel ({interp:.2g})")
    a.axhline(1e-4, color="gray", ls=":", label="issue 6 target 1e-4")
    a.set_yscale("log")
    a.set_ylabel("relative L2 error of the image")
    a.set_xlabel("int16 scale shared by")
    a.legend(fontsize=8)
    a.tick_params(axis="x", rotation=20)
    b.bar(names, [s["max_grey_rms"] for s in schemes], color="tab:green", label="grey RMS (worst view)")
    b.bar(names, [s["max_grey_linf"] for s in schemes], color="none", edgecolor="black", label="grey L∞ (worst view)")
    b.set_yscale("log")
    b.set_ylabel("grey values (0–255 over the float32 image's range)")
    b.set_xlabel("int16 scale shared by")
    b.legend(fontsize=8)
    b.tick_params(axis="x", rotation=20)
    dims = "×".join(str(d) for d in ct["dims"])
    fig.suptitle(f"int16 spectrum error on the CThead {dims} ({len(ct['views'])} views, es4, pad 0.2)\n"
                 f"{m.get('cpu_model', '?')}, {m.get('logical_cores', '?')} cores, {device}", fontsize=10)
    fig.tight_layout()
    fig.savefig(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
