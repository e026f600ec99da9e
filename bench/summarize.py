#!/usr/bin/env python3
"""Writes bench/results/REPORT.md from the JSON the studies of fwvr-bench leave there.

usage: summarize.py [RESULTS_DIR] [README] [--quick]

Every section (between <!-- NAME:begin --> and <!-- NAME:end -->) and the preamble come from the
JSON of the same directory; a study whose JSON is missing keeps its old section. README's block
between <!-- bench-headline:begin --> and <!-- bench-headline:end --> gets the headline numbers.
--quick reads the *_quick.json of a smoke run and writes REPORT_quick.md (REPORT.md untouched).
The derived numbers (roofline, Pareto front, growth exponents) are computed here, from the raw
measurements, and are shared with bench/plots.py.
"""
import glob
import json
import math
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# Limits of the project's 2-core machine (shared/notes/measured-facts.md): roofline references.
LIMITS = {"triad_gbs": 35.0, "fp32_gflops": 229.0, "fftw_c2c_640sq_ms": 0.67, "fftw_r2c_320cube_ms": 75.0}
PAPER_TABLE1 = [  # the paper's Table I (s, Pentium III 500 MHz): label, key, 128^3, 256^3
    ("Slice extraction", "slice", 0.25, 1.05), ("Fourier-wavelet decomposition", "fwd", 0.32, 1.35),
    ("Level 3 approximation", "L3", None, 1.45), ("Level 2 approximation", "L2", 0.34, 1.63),
    ("Level 1 approximation", "L1", 0.37, 1.44), ("Full reconstruction", "L0", 0.42, 2.14)]


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def get(d, *keys):
    for k in keys:
        if isinstance(k, int):
            d = d[k] if isinstance(d, list) and len(d) > k else None
        else:
            d = d.get(k) if isinstance(d, dict) else None
    return d


def fmt(v, p=2, g=False):
    """The one number format: '—' for none, %.{p}g with g, else %.{p}f (%.1e below 1e-3)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if g:
        return f"{v:.{p}g}"
    return f"{v:.1e}" if 0 < abs(v) < 1e-3 else f"{v:.{p}f}"


def g3(v):
    return fmt(v, 3, True)


def pct(v, p=3):
    return fmt(100 * v, p, g=True) + " %"


def mib(v):
    return f"{g3(v / 2 ** 20)} MiB"


def med(stats):
    return get(stats, "median")


def verdict(ok):
    return f"**{'met' if ok else 'not met'}**"


def row(*cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table(head, rows):
    """One Markdown table; a row is a list of cells or a ready row() string."""
    return [row(*head), "|" + "---|" * len(head)] + [r if isinstance(r, str) else row(*r) for r in rows] + [""]


def header(r, what):
    b, m = r.get("build", {}), r.get("machine", {})
    return [f"Generated {r.get('generated')} by `{r.get('command')}` (revision {b.get('revision')}, {b.get('type')}, "
            f"{r.get('mode')} mode, {fmt(r.get('wall_s', 0), 1)} s) on {m.get('cpu_model')} "
            f"({m.get('logical_cores')} logical cores, load average {fmt(get(m, 'loadavg_start', 0))} "
            f"at start, {fmt(get(m, 'loadavg_end', 0))} at end), OpenCL device {get(r, 'device', 'name')}; "
            f"raw numbers in `{os.path.basename(r.get('json_out', ''))}`{what}.", ""]


def section(title, r, what=""):
    return [f"## {title}", ""] + header(r, what)


SFX = ""  # "_quick" for a smoke run's files


def image(res, stem, alt):
    name = f"{stem}{SFX}.png"
    return [f"![{alt}]({name})" if os.path.exists(os.path.join(res, name)) else "(No chart: run bench/plots.py.)", ""]


# ---------------------------------------------------------------- derived numbers

def fft_flops(n):
    return 5 * n * math.log2(n) if n > 1 else 0.0


def rate(amount, ms, limit):
    r = amount / (ms * 1e-3) * 1e-9 if ms else 0.0
    return r, (r / limit if limit else 0.0)


def roofline(c, dims):
    """Per-stage models of one FVR configuration: what build_device_spectrum and a frame do."""
    f, p, L = c["frame"], c["preprocess"], LIMITS
    M, W, H = c["image"]["fft_size"], c["image"]["width"], c["image"]["height"]
    P, S, box = c["spectrum"]["padded"], c["spectrum"]["stored"], c["spectrum"].get("box", dims)
    hx, points = P[0] // 2 + 1, (M // 2 + 1) * M
    ref2 = L["fftw_c2c_640sq_ms"] * fft_flops(M * M) / fft_flops(640 ** 2)
    fft3 = fft_flops(P[0] * P[1] * P[2]) / 2
    ref3 = L["fftw_r2c_320cube_ms"] * fft3 / (fft_flops(320 ** 3) / 2)
    # Plane stage: per z-plane of the box, a (Px+2) x Py real plane zeroed, the box's weighted
    # voxels written, its 2-D r2c FFT, (Px/2+1) x Py complex kept. Column stage: per stored
    # column, a Pz-point z-FFT of the box's nz planes, phases, halo, stored bins written.
    plane_bytes = box[2] * (4 * (P[0] + 2) * P[1] + 8 * box[0] * box[1] + 8 * hx * P[1])
    plane_flops = box[2] * fft_flops(P[0] * P[1]) / 2
    col_bytes = 8 * hx * P[1] * box[2] + 8 * S[0] * S[1] * S[2]
    col_flops = hx * P[1] * fft_flops(P[2])
    sl, ifft, wp, f3 = med(f["slice_ms"]), med(f["ifft_ms"]), med(p["weight_pad_ms"]), med(p["fft3d_ms"])

    def cells(nbytes, t, flops=None):
        bw, fl = rate(nbytes, t, L["triad_gbs"]), flops is not None and rate(flops, t, L["fp32_gflops"])
        return [f"{fmt(bw[0], 1)} GB/s", pct(bw[1])] + ([f"{fmt(fl[0], 1)} GFLOP/s", pct(fl[1])] if fl else ["", ""])
    return [
        ["slice", "taps x 8 B gathered, 4 flops per tap"] + cells(c["taps"] * 8 * points, sl, 4 * c["taps"] * points),
        ["ifft", "5 N log2 N, N = M^2", "", "", f"{fmt(rate(fft_flops(M * M), ifft, 1)[0], 1)} GFLOP/s",
         f"{pct(ref2 / ifft)} of FFTW 640^2 C2C scaled ({fmt(ref2, 3)} ms; a C2R needs about half)"],
        ["crop", "2 x W x H x 4 B"] + cells(8 * W * H, med(f["crop_ms"])),
        ["weight_pad (planes)", "per z-plane of the box: (Px+2) x Py zeroed, weighted voxels written, 2-D r2c FFT, "
         "(Px/2+1) x Py kept"] + cells(plane_bytes, wp, plane_flops),
        ["fft3d (columns)", "per stored column: Pz-point z-FFT of the kept planes, phases, halo, stored bins written"]
        + cells(col_bytes, f3, col_flops),
        ["both stages", "FFTW 320^3 R2C scaled by N log N", "", "", "",
         f"{pct(ref3 / med(p['total_ms']))} of the FFTW reference ({fmt(ref3, 1)} ms)"],
    ]


def pareto_front(cfgs):
    """The configurations no other one beats in both median time and worst error, fastest first."""
    ok = [c for c in cfgs if "error" not in c]
    key = lambda c: (c["ms_median"], c["rel_l2_worst"])
    front = [a for a in ok if not any(b is not a and all(x <= y for x, y in zip(key(b), key(a))) and key(b) != key(a)
                                      for b in ok)]
    return sorted(front, key=lambda c: c["ms_median"])


def fit_power(ns, ys):
    """Least-squares slope, intercept and residual RMS of log y against log N."""
    if len(ns) < 2:
        return None, None, None
    lx, ly = [math.log(n) for n in ns], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    slope = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)
    icept = my - slope * mx
    return slope, icept, math.sqrt(sum((b - icept - slope * a) ** 2 for a, b in zip(lx, ly)) / len(lx))


SCALING_SERIES = [  # key, label, group, path in the child's result, kind, model N^a (log N)^b, model text
    ("fvr_frame", "FVR frame", "spectral", "fvr/ms_median", "frame", 2, 1, "N^2 log N (slice N^2 + 2-D FFT N^2 log N)"),
    ("fwvr_full_l0_frame", "FWVR level 0, full size", "spectral", "fwvr_full_l0/ms_median", "frame", 2, 1, "N^2 log N"),
    ("fwvr_native_lM_frame", "FWVR level M, native", "spectral", "fwvr_native_lM/ms_median", "frame", 2, 1,
     "N^2 log N (slice and FWD stay full size)"),
    ("interp_native_frame", "view interp., native level M", "spectral", "interp_native/ms_median", "frame", 0, 0,
     "N^0 (coefficient grid (N/2^M)^2, M = log2 N - 5)"),
    ("interp_full_frame", "view interp., full size", "spectral", "interp_full/ms_median", "frame", 2, 1, "N^2 log N"),
    ("raycast_frame", "ray caster (step 0.5)", "raycast", "raycast/ms_median", "frame", 3, 0,
     "N^3 (N^2 rays x 2N steps)"),
    ("fvr_preprocess", "FVR/FWVR spectrum (3-D FFT)", "spectral", "preprocess_ms", "preprocess", 3, 1, "N^3 log N"),
    ("stack_build", "view stack build, 30 deg grid", "spectral", "stack/build_ms", "preprocess", 2, 1,
     "nodes x N^2 log N"),
    ("raycast_upload", "ray caster volume upload", "raycast", "upload_ms", "preprocess", 3, 0, "N^3"),
    ("fvr_peak_rss", "FVR/FWVR preprocessing peak RSS", "spectral", "peak_preprocess_bytes", "memory", 3, 0, "N^3"),
    ("fvr_resident_rss", "FVR/FWVR resident after preprocessing", "spectral", "resident_after_preprocess_bytes",
     "memory", 3, 0, "N^3"),
    ("spectral_total_peak_rss", "FVR+FWVR+stack peak RSS", "spectral", "peak_total_bytes", "memory", 3, 0, "N^3"),
    ("plan_host_peak", "MemoryPlan host_peak", "spectral", "plan/host_peak", "memory", 3, 0, "N^3"),
    ("plan_spectrum", "MemoryPlan spectrum_device", "spectral", "plan/spectrum_device", "memory", 3, 0, "N^3"),
    ("raycast_peak_rss", "ray caster peak RSS", "raycast", "peak_total_bytes", "memory", 3, 0, "N^3"),
]
LARGE_N = 256  # the "large-N" fit: fixed per-call costs no longer flatten the curves


def scaling_series(runs):
    """Each series' points and fitted exponents (all N and N >= 256), beside its cost model's over the same N."""
    out = {}
    for key, label, group, path, kind, a, b, model in SCALING_SERIES:
        pts = [(r["n"], get(r, *path.split("/"))) for r in runs if r.get("group") == group and "error" not in r]
        pts = [(n, y) for n, y in pts if isinstance(y, (int, float)) and y > 0]
        ns, ys = [p[0] for p in pts], [p[1] for p in pts]
        s = {"label": label, "kind": kind, "n": ns, "y": ys, "model": model}
        for suffix, sel in (("", ns), ("_large", [n for n in ns if n >= LARGE_N])):
            e, c, res = fit_power(sel, [y for n, y in pts if n in sel])
            m = fit_power(sel, [n ** a * math.log(n) ** b for n in sel])[0] if len(sel) > 1 else None
            s.update({"exponent" + suffix: e, "model_exponent" + suffix: m})
            if not suffix:
                s.update({"log_coefficient": c, "log_residual_rms": res})
        out[key] = s
    return out


# ---------------------------------------------------------------- sections

def sec_fvr(r, res):
    L = section("FVR stage timings (issue 2)", r)
    L += [f"Settings: pad {get(r, 'settings', 'pad')}, deapodised (library default), one untimed warm-up frame per "
          "configuration; figures are medians of steady_clock or profiling-event times. Targets (full CThead, "
          "bspline3, "
          "FFTW): frame <= 20 ms, preprocessing <= 1500 ms, OpenCL slice / C++ loop <= 1.5x.", ""]
    L += [f"- Skipped {s['volume']}: {s['reason']}." for s in r.get("skipped", [])]
    for v in r.get("volumes", []):
        c0, main = v["configs"][0], [c for c in v["configs"] if c["interp"] == "bspline3" and c["fft"] == "fftw"]
        L += [f"### {v['name']}", "", f"Volume {v['dims']}, spacing {v['spacing']}; load (read + decode) "
              f"{fmt(med(v['load_ms']))} ms. Image {c0['image']['width']}x{c0['image']['height']}, slice grid M = "
              f"{c0['image']['fft_size']} ((M/2+1) x M points), {v['views']} views on a sphere spiral.", ""]
        for c in main:
            fr, pr = med(c["frame"]["total_ms"]), med(c["preprocess"]["total_ms"])
            L += [f"- Frame (bspline3, FFTW): {fmt(fr)} ms, target <= 20 ms: {verdict(fr <= 20)}; "
                  f"preprocessing {fmt(pr)} ms, target <= 1500 ms: {verdict(pr <= 1500)}."]
        for c in v["slice_compare"]:
            if c["interp"] == "bspline3":
                q = c["ratio_opencl_over_cpp"]
                L += [f"- OpenCL slice kernel / C++ loop: {fmt(q)}x (ratio of medians; best of all views "
                      f"{fmt(c['ratio_of_min'])}x), target <= 1.5x: {verdict(q <= 1.5)}.", ""]
        L += table(["kernel", "taps", "FFT", "tables", "slice", "ifft", "crop", "**frame**", "frame p90",
                    "planes (weight_pad)", "columns (fft3d)", "upload", "**prep**"],
                   [[c["interp"], c["taps"], c["fft"], *[fmt(med(c["frame"][s + "_ms"])) for s in
                                                         ("tables", "slice", "ifft", "crop")],
                     f"**{fmt(med(c['frame']['total_ms']))}**", fmt(c["frame"]["total_ms"]["p90"]),
                     *[fmt(med(c["preprocess"][s + "_ms"])) for s in ("weight_pad", "fft3d", "upload")],
                     f"**{fmt(med(c['preprocess']['total_ms']))}**"] for c in v["configs"]])
        L += ["Slice extraction side by side, same spectrum, same views (OpenCL: profiling-event time; C++: the "
              "library's reference loop via `fwvr/experimental/slice_stage.hpp`; per view one untimed run and the best "
              "of 3, the order alternating; max rel diff = max|a-b| / max|b|):", ""]
        keys, rows = ("opencl_kernel_ms", "cpp_ms"), []
        for c in v["slice_compare"]:
            rates = [fmt(rate(per * c["taps"] * c["points"], med(c[k]), 1)[0], 1) for per in (8, 4) for k in keys]
            rows.append([c["interp"], c["taps"], fmt(med(c["opencl_kernel_ms"])), fmt(med(c["cpp_ms"])),
                         f"**{fmt(c['ratio_opencl_over_cpp'])}**",
                         f"{fmt(med(c['ratio_per_view']))}, {fmt(c['ratio_per_view']['p90'])}",
                         f"{fmt(c['ratio_of_min'])} ({fmt(c['opencl_kernel_ms']['min'])} / {fmt(c['cpp_ms']['min'])})",
                         fmt(c["max_rel_diff"], 3), *rates])
        L += table(["kernel", "taps", "OpenCL ms", "C++ ms", "**OpenCL / C++**", "per-view ratio (median, p90)",
                    "min OpenCL / min C++ (ms)", "max rel diff", "OpenCL GB/s", "C++ GB/s", "OpenCL GFLOP/s",
                    "C++ GFLOP/s"], rows)
        for c in main:
            L += [f"Roofline distance per stage (bspline3, FFTW; limits of the reference machine: triad "
                  f"{LIMITS['triad_gbs']:g} GB/s, {LIMITS['fp32_gflops']:g} GFLOP/s fp32 on 2 cores):", ""]
            L += table(["stage", "model", "bandwidth", "of triad", "compute", "of fp32 / reference"],
                       roofline(c, v["dims"]))
    devs = r.get("all_devices")
    if devs:
        L += ["### Every OpenCL device (`--all-devices`)", "",
              f"{len(devs)} device(s); per-frame medians over the same views, FFT backend chosen per device:", ""]
        ident = lambda d: [d["index"], d["name"], d["platform"], d["type"]]
        L += table(["#", "device", "platform", "type", "volume", "kernel", "FFT", "frame ms (median)", "frame p90",
                    "preprocessing ms"],
                   [ident(d) + [f"failed: {d['error']}", "", "", "", "", ""] for d in devs if "error" in d] +
                   [ident(d) + [f["volume"], f["interp"], f["fft"], fmt(med(f["frame"])), fmt(f["frame"]["p90"]),
                                fmt(f["preprocess_ms"])] for d in devs for f in d.get("frames", [])])
    return L


def sec_table1(r, res):
    L = section("FWVR Table I (issue 3)", r)
    s = r.get("settings", {})
    L += [f"Settings: wavelet {s.get('wavelet')}, M = 3 for the CThead and 2 for its 2x2x2 reduction; spectrum "
          f"defaults "
          f"(pad {s.get('pad')}, {s.get('interp')}); full-size images; per view start(), image(M) ... image(0), then "
          "image(M, native), the least-wall of 3 sequences kept; the two schemes alternate. Targets (full CThead, "
          "non-pyramidal): full FWVR <= 30 ms, each refinement step <= 5 ms.", ""]
    vols = {v["paper_column"]: v for v in r.get("volumes", [])}
    big, sm = vols.get("large"), vols.get("small")
    for name in ("non_pyramidal", "pyramidal") if big else ():
        m, M = big["schemes"][name]["medians"], big["levels"]
        full = med(m["cum_wall_L0"])
        steps = [med(m[f"L{k}_wall"]) for k in range(M - 1, -1, -1)]
        L += [f"- {name.replace('_', '-')}: full FWVR {fmt(full)} ms (target 30: {verdict(full <= 30)}); "
              f"refinement steps {', '.join(fmt(x) for x in steps)} ms (target 5 each: "
              f"{verdict(max(steps) <= 5)}); device + FFT work alone {fmt(med(m['cum_sum_L0']))} ms; "
              f"quietest view {fmt(m['cum_wall_L0']['min'])} ms; median over all runs "
              f"{fmt(med(big['schemes'][name]['medians_all_runs']['cum_wall_L0']))} ms."]

    def cells(v, key):
        for scheme in ("non_pyramidal", "pyramidal"):
            m = get(v, "schemes", scheme, "medians") or {}
            yield "—" if "cum_sum_" + key not in m else (
                fmt(med(m["cum_sum_" + key])) + (f" / {fmt(med(m['cum_wall_' + key]))}" if key != "slice" else ""))
    L += ["", "### Table I next to the paper", "",
          "Cumulative time until each stage's result is available; paper: seconds "
          "on a Pentium III 500 MHz; ours: ms, `stage sum / wall` (stage sum: profiling times + host inverse FFT), "
          "medians "
          "over views. The paper's 1.44 s for level 1 is below its level 2 although cumulative (quoted as "
          "printed).", ""]
    rows = [["FWVR with view interpolation (Alg. 3)", 0.04, "see the interp section", "", 0.18,
             "see the interp section", ""]]
    for label, key, a, b in PAPER_TABLE1 + [("Native level-M preview (slice + FWD + image(M, native))", "native",
                                             None, None)]:
        rows.append([label, fmt(a), *cells(sm, key), fmt(b), *cells(big, key)])
    L += table(["Table I row", "paper 128^3 (s)", f"ours {get(sm, 'name')} non-pyr (ms)", "pyr (ms)", "paper 256^3 (s)",
                f"ours {get(big, 'name')} non-pyr (ms)", "pyr (ms)"], rows)
    for v in r.get("volumes", []):
        M, a, b = v["levels"], v["schemes"]["non_pyramidal"]["medians"], v["schemes"]["pyramidal"]["medians"]
        mm = lambda m, k: med(m.get(k)) if k in m else None
        wall = lambda m, k: f"**{fmt(mm(m, k))}** ({fmt(m[k]['p90'])})"
        both = lambda f: [x for m in (a, b) for x in f(m)]  # the same four cells for each scheme
        L += [f"### {v['name']} (M = {M})", "",
              f"Volume {v['dims']}, image {v['image']['width']}x{v['image']['height']}, "
              f"slice grid {v['slice_grid']}, {v['views']} views x {v['repeats']} sequences; preprocessing "
              f"{fmt(v['preprocess']['total_ms'])} ms once. kernel: OpenCL profiling time; FFT: host inverse FFT + "
              f"crop; "
              "rest: wall - kernel - FFT (latency, uploads and scheduler slices lost to other jobs); wall p90 in "
              "brackets:", ""]
        rows = [[n, *both(lambda m: (fmt(mm(m, k)), "", "", ""))] for n, k in
                (("slice extraction", "slice"), ("expand half → full plane", "expand"), (f"FWD ({M} levels)", "fwd"))]
        k3 = lambda m: mm(m, "slice") + mm(m, "expand") + mm(m, "fwd")
        rows.append(["start() = slice + expand + FWD",
                     *both(lambda m: (fmt(k3(m)), "", fmt(mm(m, "start_wall") - k3(m)), wall(m, "start_wall")))])
        for k in range(M, -1, -1):
            rows.append([f"image({k}): {'first picture' if k == M else 'refinement'}",
                         *both(lambda m: (fmt(mm(m, f"L{k}_fwr")), fmt(mm(m, f"L{k}_ifft")), fmt(mm(m, f"L{k}_over")),
                                          wall(m, f"L{k}_wall")))])
        f = v["fvr_reference"]["medians"]
        rows.append(["reference: FVR frame (tables + slice kernel, half-plane C2R)",
                     f"{fmt(med(f['tables']))} + {fmt(med(f['slice']))}", fmt(med(f["ifft"])), "",
                     f"**{fmt(med(f['wall']))}**", "", "", "", ""])
        rows.append([f"image({M}, native): preview at 2^-{M}",
                     *both(lambda m: ("0", fmt(mm(m, "native_ifft")), fmt(mm(m, "native_over")),
                                      wall(m, "native_wall")))])
        L += table(["step", "non-pyr kernel", "FFT", "rest", "**wall**", "pyr kernel", "FFT", "rest", "**wall**"], rows)
    e = r.get("errors")
    if e:
        L += [f"### Error of each level against level 0 ({e['volume']}, theta {e['theta_deg']}, phi {e['phi_deg']}, "
              f"{e['wavelet']}, full-size images)", "", "Grey values as DESIGN.md (level 0's range → 0..255); level "
                                                        "0 against "
              "the FVR image of the same spectrum should be ~1e-7 (perfect reconstruction).", ""]
        rows = []
        for x in e["rows"]:
            for i, l in enumerate(x["per_level"]):
                lead = [x["levels"], x["slice_grid"], x["coarsest_bins"]] if i == 0 else ["", "", ""]
                rows.append(lead + [l["level"], fmt(l["rel_l2"], 4), fmt(l["grey_rms"]), fmt(l["grey_linf"], 1),
                                    pct(l["within5"]), fmt(x["level0_vs_fvr_rel_l2"]) if i == 0 else ""])
        L += table(["M", "slice grid", "coarsest bins", "level K", "rel L2", "grey RMS", "grey L∞", "within 5 grey",
                    "level 0 vs FVR"], rows)
        L += [f"M = {s['levels']} skipped: {s['reason']}" for s in e.get("skipped", [])]
    if big:
        m = big["schemes"]["non_pyramidal"]["medians"]
        fwr = lambda m: fmt(sum(med(m[f"L{k}_fwr"]) for k in range(4)))
        L += [f"Reading: the {big['name']} shows its level-3 picture after {fmt(med(m['cum_wall_L3']))} ms and the "
              f"exact "
              f"image after {fmt(med(m['cum_wall_L0']))} ms (wall, medians), against 1.45 s and 2.14 s on the paper's "
              f"Pentium III: {fmt(2140 / med(m['cum_wall_L0']), 0)}x faster end to end. The pyramidal scheme spends "
              f"{fwr(big['schemes']['pyramidal']['medians'])} ms of FWR kernel time over the sequence against "
              f"{fwr(m)} ms: its coarse levels run on small grids, whereas every non-pyramidal step is a pass over the "
              "full-resolution plane."]
    return L


def sec_compact(r, res):
    ct, big = r.get("cthead", {}), r.get("big", [])
    L = section("Compact spectrum: int16 storage, memory per voxel, 512³ (issue 6)", r)
    if "int16" in ct:
        L += [f"**int16 spectrum on the CThead** ({'×'.join(map(str, ct['dims']))}, es4, pad 0.2; "
              f"{len(ct['views'])} views; "
              f"error of int16 against float32 images; the interpolation error es4 vs es8 is "
              f"{g3(ct['interp_es4_vs_es8_max_rel_l2'])} for scale):", ""]
        L += table(["scale per", "max rel L2", "mean rel L2", "max grey L∞", "max grey RMS", "spectrum"],
                   [[s["scheme"], *[g3(s[k]) for k in ("max_rel_l2", "mean_rel_l2", "max_grey_linf", "max_grey_rms")],
                     f"{fmt(s['spectrum_bytes'] / 2 ** 20, 4, True)} MiB"] for s in ct["int16"]])
        L += [f"float32 spectrum {fmt(ct['float32_spectrum_bytes'] / 2 ** 20, 4, True)} MiB; per-axis padding "
              f"{ct['padded_per_axis']} vs cubic padding "
              f"{fmt(ct['spectrum_bytes_cubic_padding'] / 2 ** 20, 4, True)} MiB; "
              f"`--crop auto` box {ct['crop_box']}.", ""] + image(res, "compact_int16", "int16 error next to the "
                                                                                        "kernel's")
    elif ct:
        L += [f"CThead part skipped: {ct.get('skipped')}.", ""]
    ok = [b for b in big if "error" not in b]
    if ok:
        L += [f"**{ok[0]['n']}³ Gaussian phantom** (each precision in a fresh child process; peak RSS from "
              f"`/usr/bin/time`; "
              "resident = VmRSS after preprocessing with the caller's volume released; runtime = the same pipeline "
              "on a "
              f"32³ volume first; frame = median over spiral views, {ok[0]['image'][0]}² image, M = "
              f"{ok[0]['slice_size']}):", ""]
        L += table(["precision", "preprocess", "peak RSS", "resident after preprocessing", "of which runtime",
                    "resident above runtime", "plan: spectrum", "FVR frame median (min–p90)", "slice kernel median"],
                   [[b["precision"], f"{g3(b['preprocess_ms'] / 1000)} s", f"{g3(b['time_v_max_rss_bytes'] / 1e9)} GB",
                     f"{g3(b['rss_after_preprocess_bytes'] / 1e9)} GB = {g3(b['resident_bytes_per_voxel'])} B/voxel",
                     f"{g3(b['rss_runtime_baseline_bytes'] / 1e6)} MB",
                     f"{g3(b['resident_above_runtime_bytes_per_voxel'])} B/voxel",
                     f"{g3(b['plan']['spectrum_bytes_per_voxel'])} B/voxel",
                     f"{g3(med(b['frame_ms']))} ms ({g3(b['frame_ms']['min'])}–{g3(b['frame_ms']['p90'])})",
                     f"{g3(med(b['slice_ms']))} ms"] for b in ok])
    return L


INTERP_STACKS = {"d10": "10°", "d5": "5°", "d10x5": "Δθ 10°, Δφ 5°", "d10-hemisphere": "10°, hemisphere",
                 "d10-K1": "10°, K = 1"}


def sec_interp(runs_by_file, res):
    L = ["## View interpolation (Algorithm 3): Figs. 3–5, the poles, memory and speed (issue 4)", ""]
    L += header(next(iter(runs_by_file.values())), " (and the other interp_*.json)")
    L += ["Errors are DESIGN.md grey values of the full-size level-M image against direct FWVR at level M; stacks hold "
          "the whole sphere with K = 2 pole rings unless marked (hemisphere: the paper's mirrored layout; K = 1: its "
          "regular grid). Paper: 93 % (10°) and 98 % (5°) within 5 grey values at the worst view, L2 < 1 grey "
          "value.", ""]
    rows, speed = [], []
    for d in runs_by_file.values():
        if "runs" not in d:
            continue
        data = f"CThead M{d['levels']}" if d["dataset"] == "cthead" else f"128³ M{d['levels']}"
        for x in d["runs"]:
            p, t = x["phi_sweep_theta90"], x["theta_sweep_phi45"]
            what = [f"{data}, {INTERP_STACKS.get(x['stack'], x['stack'])}", x["scheme"]]
            rows.append(what + [f"{fmt(x['stack_bytes'] / 2 ** 20, 1)} MiB", f"{fmt(x['build_ms'] / 1000, 1)} s",
                                f"{pct(p['worst_within5'], 4)} / {fmt(p['max_grey_linf'], 1)} / "
                                f"{fmt(p['max_grey_rms'])}",
                                f"{pct(t['worst_within5'], 4)} ({fmt(t['worst_view_deg'][0], 0)}°) / "
                                f"{fmt(t['max_grey_rms'])}"])
            if "frame_native_ms_median" in x:
                speed.append(what + [f"{fmt(d['direct_native_ms_median'])} / {fmt(d['direct_full_ms_median'])}",
                                     f"{fmt(x['frame_native_ms_median'])} / {fmt(x['frame_full_ms_median'])}",
                                     f"{fmt(x['speedup_native'], 1)}x / {fmt(x['speedup_full'], 1)}x"])
    L += table(["data, Δ", "scheme", "memory", "build",
                "φ sweep (θ = 90°): worst-view within 5 / max L∞ / max RMS",
                "θ sweep (φ = 45°): worst-view within 5 (at θ) / max RMS"], rows)
    L += ["**Speed** (medians; direct = `start` + `image(M)`):", ""]
    L += table(["data, Δ", "scheme", "direct FWVR frame, native / full (ms)", "interpolated: native / full (ms)",
                "speed-up native / full"], speed)
    for stem in runs_by_file:
        L += image(res, f"{stem}_fig3_phi", "Fig. 3, φ sweep") + image(res, f"{stem}_fig4_phi", "Fig. 4, worst view")
    return L + image(res, "interp_memory", "accuracy against stack memory")


def sec_pareto(r, res):
    cfgs, front = r.get("configs", []), pareto_front(r.get("configs", []))
    L = section("Accuracy-speed Pareto chart (issue 5)", r, ", chart `pareto.png` by `bench/plots.py`")
    L += image(res, "pareto", "Pareto chart: median ms per frame vs worst rel L2")
    L += [f"Reading the chart: x is the median wall time per frame over {get(r, 'settings', 'views')} spiral views, "
          f"y the "
          "worst relative L2 error against the analytic projection (lower left is better). The Pareto front, fastest "
          "first: " + "; ".join(f"{c['label']} ({fmt(c['ms_median'])} ms, "
                                f"{fmt(c['rel_l2_worst'], 4)})" for c in front) + "."]
    for key in ("paper", "default"):
        c = next((c for c in cfgs if c.get(key) and "error" not in c), None)
        if c:
            better = [f for f in front if f["ms_median"] <= c["ms_median"] and f["rel_l2_worst"] < c["rel_l2_worst"]]
            tail = "; it is on the front." if c in front else (
                f"; in no more time {better[0]['label']} reaches "
                f"{fmt(better[0]['rel_l2_worst'], 4)}." if better else ".")
            L += [f"The {key} setting ({c['label']}) takes {fmt(c['ms_median'])} ms with worst error "
                  f"{fmt(c['rel_l2_worst'], 4)}" + tail]
    L += ["Timings on a shared CPU jitter 1.5-2x; errors are exact.", ""]
    marks = lambda c: "".join(f" **({k})**" for k in ("paper", "default") if c.get(k))
    L += table(["configuration", "median ms", "p90 ms", "worst rel L2", "median rel L2", "front"],
               [[c["label"] + marks(c), *((f"failed: {c['error']}", "", "", "", "") if "error" in c else
                                          (fmt(c["ms_median"]), fmt(c["frame_ms"]["p90"]), fmt(c["rel_l2_worst"], 4),
                                           fmt(c["rel_l2_median"], 4), "**yes**" if c in front else ""))]
                for c in cfgs])
    return L


def sec_scaling(r, res):
    ser, runs = scaling_series(r.get("runs", [])), r.get("runs", [])
    L = section("Scaling with the volume size N (issue 5)", r, ", chart `scaling.png` by `bench/plots.py`")
    L += image(res, "scaling", "Scaling: time per frame, preprocessing and memory vs N")
    ex = lambda k, s="": g3(ser[k]["exponent" + s])
    L += [f"Reading: per frame, FVR grows like N^{ex('fvr_frame')} (N >= {LARGE_N}: N^{ex('fvr_frame', '_large')}) "
          f"where "
          f"N^2 log N has {ex('fvr_frame') and g3(ser['fvr_frame']['model_exponent'])}, the ray caster like "
          f"N^{ex('raycast_frame')} (model 3); only view interpolation at native level M escapes the growth "
          f"(N^{ex('interp_native_frame')}). Preprocessing grows like N^{ex('fvr_preprocess')} (N^3 log N). A 2x "
          f"jitter of "
          "one point moves a fitted exponent by up to log 2 / log(N_max / N_min).", ""]
    value = lambda s, y: mib(y) if s["kind"] == "memory" else f"{g3(y)} ms"
    L += table(["series", "fitted exponent, all N", "cost model", "model's exponent over these N",
                f"exponent N >= {LARGE_N}", f"model's exponent N >= {LARGE_N}", "log residual RMS (all N)",
                "values (N: value)"],
               [[s["label"], g3(s["exponent"]), s["model"], g3(s["model_exponent"]), g3(s["exponent_large"]),
                 g3(s["model_exponent_large"]), fmt(s["log_residual_rms"], 2, True),
                 ", ".join(f"{n}: {value(s, y)}" for n, y in zip(s["n"], s["y"]))] for s in ser.values()])
    find = lambda g, n: next((x for x in runs if x.get("group") == g and x["n"] == n and "error" not in x), None)
    ms = lambda x, k: f"{g3(get(x, k, 'ms_median'))} ms"
    rows, mem = [], []
    for n in get(r, "settings", "sizes") or []:
        a, b = find("spectral", n), find("raycast", n)
        cast = f"{ms(b, 'raycast')} ({b['raycast']['views']} views)" if b else "failed"
        spectral = ["failed"] + [""] * 10 if not a else [
            f"{a['image'][0] if 'image' in a else ''}", a["levels"], a["slice_size"], mib(a["plan"]["spectrum_device"]),
            f"{g3(a['preprocess_ms'])} ms", ms(a, "fvr"), ms(a, "fwvr_full_l0"), ms(a, "fwvr_native_lM"),
            f"{a['stack']['nodes']} / {g3(a['stack']['build_ms'] / 1000)} s", ms(a, "interp_native"),
            ms(a, "interp_full")]
        rows.append([f"{n}^3", *spectral, cast, g3(get(a, "fvr", "rel_l2_first_view")),
                     g3(get(b, "raycast", "rel_l2_first_view"))])
        rss = ("peak_preprocess_bytes", "resident_after_preprocess_bytes", "resident_render_bytes", "peak_total_bytes")
        memory = [mib(a[k]) for k in rss] + [mib(a["plan"][k]) for k in ("host_peak", "host_render")] if a else [""] * 6
        mem.append([f"{n}^3", *memory, mib(b["peak_total_bytes"]) if b else ""])
    L += table(["N", "image", "M", "slice", "spectrum (plan)", "preprocess", "FVR frame", "FWVR L0 full",
                "FWVR LM native", "stack nodes / build", "interp native", "interp full", "ray caster", "FVR rel L2",
                "ray rel L2"], rows)
    L += table(["N", "preprocessing peak RSS", "resident after preprocessing", "after FWVR frames", "peak with stack",
                "MemoryPlan host_peak", "MemoryPlan host_render", "ray caster peak"], mem)
    return L


def sec_stability(r, res):
    L = section("Stability: where the methods fail (issue 5)", r, ", charts `stability_*.png` by `bench/plots.py`")
    gh, di, de = r.get("ghosts", {}), r.get("dishing", {}), r.get("depth", {})
    gr, po = get(r, "interp", "grid") or {}, get(r, "interp", "pole") or {}
    L += ["### No zero padding: aliasing ghosts", ""] + image(res, "stability_ghosts", "energy outside the shadow "
                                                                                       "vs padding")
    L += table(["volume", "configuration", "pad", "padded size", "ghost energy, worst view", "median view",
                "brightest ghost / image peak", "worst rel L2 (vs reference)"],
               [[name, x["config"], x["pad"], *([f"failed: {x['error']}", "", "", "", ""] if "error" in x else
                                                ["x".join(map(str, x["padded"])), pct(x["ghost_fraction_max"]),
                                                 pct(x["ghost_fraction_median"]), pct(x["ghost_peak_max"]),
                                                 g3(x["rel_l2_max"])])]
                for part, name in (("phantom", "Gaussians 64^3"), ("cthead", "CThead"))
                for x in get(gh, part, "runs") or []])
    if "skipped" in gh.get("cthead", {}):
        L += [f"CThead part skipped: {gh['cthead']['skipped']}.", ""]
    L += ["### No deapodisation: dishing", ""] + image(res, "stability_dishing", "ball profile over exact")
    L += table(["kernel", "deapodised", "centre / exact", "edge / exact (0.6–0.75 R)", "dishing 1 - edge/centre",
                "max deviation, |s| <= 0.75 R", "axis-aligned view: centre / exact", "axis-aligned: max deviation"],
               [[x["interp"], "yes" if x["deapodize"] else "no", fmt(x["centre_ratio"], 5, True),
                 fmt(x["edge_ratio"], 5, True), pct(x["dishing"]), pct(x["max_deviation"]),
                 fmt(x["aligned"]["centre_ratio"], 5, True), pct(x["aligned"]["max_deviation"])]
                for x in di.get("runs", [])])
    L += ["### M too deep", ""] + image(res, "stability_depth", "error of the level-M image vs M")
    L += table(["M", "allowed", "slice grid", "C^M bins per side", "level-M rel L2 (worst view)",
                "level-M within-5 (worst)", "level-0 rel L2", "refusal"],
               [[x["levels"], "yes", x["slice_size"], x["coef_bins"], g3(x["rel_l2_level_M_max"]),
                 pct(x["within5_level_M_worst"]), g3(x["rel_l2_level_0_max"]), ""] if x["allowed"] else
                [x["levels"], "**no**", "", "", "", "", "", f"exit {x['refusal_kind']}: {x['refusal']}"]
                for x in de.get("runs", [])])
    L += ["### Coarse angle grids (view interpolation, "
          "bilinear)", ""] + image(res, "stability_grid", "error vs increment")
    L += [f"On {gr.get('volume')} (M = {gr.get('levels')}, {gr.get('views')}, reference {gr.get('reference')}); paper, "
          "Fig. 4: 98 % at 5°, 93 % at 10°.", ""]
    L += table(["increment", "nodes", "build", "worst-view within-5", "worst view (theta, phi)", "max grey RMS",
                "median grey RMS", "max rel L2"],
               [[f"{x['delta_deg']:g} deg", f"failed: {x['error']}", "", "", "", "", "", ""] if "error" in x else
                [f"{x['delta_deg']:g} deg", x["nodes"], f"{g3(x['build_s'])} s", pct(x["within5_worst"]),
                 f"({g3(x['worst_view'][0])}, {g3(x['worst_view'][1])})", g3(x["grey_rms_max"]),
                 g3(x["grey_rms_median"]), g3(x["rel_l2_max"])] for x in gr.get("runs", [])])
    L += ["### Near the pole (theta < delta theta)", ""] + image(res, "stability_pole", "pole refinement 1 vs 2")
    L += table(["pole refinement", "nodes", "pole views: worst within-5", "pole: max grey RMS",
                "equator (45, 85 deg): worst within-5", "equator: max grey RMS"],
               [[f"{x['pole_refine']} ({'paper' if x['pole_refine'] == 1 else 'library default'})", x["nodes"],
                 pct(x["pole"]["within5_worst"]), g3(x["pole"]["grey_rms_max"]), pct(x["equator"]["within5_worst"]),
                 g3(x["equator"]["grey_rms_max"])] for x in po.get("runs", [])])
    return L


def sec_peers(r, res):
    ph, ct, fn = r.get("phantom", {}), r.get("cthead", {}), r.get("finufft", {})
    pl = ct.get("plastimatch", {})
    L = section("Peers: plastimatch DRR, the library's ray caster, FINUFFT (issue 5)", r, ", chart `peers.png`")
    L += image(res, "peers", "FINUFFT and our slice kernels; one CThead image per method")
    if "skipped" in ct:
        return L + [f"CThead parts skipped: {ct['skipped']}."]
    f_ms, rc = med(ct["fvr"]["frame_wall_ms"]), ct["ratio_raycast_over_fvr"]
    L += [f"**Acceptance, measured in this run** (CThead {ct['dims']}, {ct['views']} spiral views, image "
          f"{ct['image'][0]}x{ct['image'][1]}; frame = wall time of one `render` call, median over the views):", ""]
    rows = [[f"FVR, {ct['fvr']['setting']}", fmt(f_ms), 1, "", ""],
            [f"ray caster, {ct['raycast']['sampling']}, step {fmt(ct['raycast']['step'])} world units"
             + ("" if ct["raycast"]["as_accurate_on_phantom"] else " (less accurate than FVR even so)"),
             fmt(med(ct["raycast"]["frame_wall_ms"])), f"{fmt(rc, 1)}x", ">= 5x", verdict(rc >= 5)]]
    if "skipped" in pl:
        rows.append(["plastimatch exact DRR", f"skipped: {pl['skipped']}", "", ">= 10x", "not measured"])
    else:
        q = pl["ratio_net_over_fvr"]
        rows += [[f"plastimatch exact DRR, minus start-up ({fmt(med(pl['startup_ms']))} ms on a 4^3 volume)",
                  fmt(pl["net_ms_median"]), f"{fmt(q, 1)}x", ">= 10x", verdict(q >= 10)],
                 ["plastimatch, whole process", fmt(med(pl["gross_ms"])), f"{fmt(pl['ratio_gross_over_fvr'], 1)}x",
                  "", ""]]
    L += table(["", "median ms per view", "/ FVR frame", "target", "verdict"], rows)
    L += [f"Accuracy that chose the ray caster (Gaussian-blob phantom 64^3, {ph.get('views')} views, worst rel L2 "
          f"against "
          "the analytic projection):", ""]
    match = lambda m: (f"{m['sampling']} step {fmt(m['step_voxels'])} voxel ({fmt(m['rel_l2_worst'])}"
                       f"{'' if m['as_accurate'] else '; none as accurate'})")
    L += table(["method", "worst rel L2", "median rel L2", "median ms", "cheapest ray caster at <= that error"],
               [[f"FVR {f['label']}", fmt(f["rel_l2_worst"]), fmt(f["rel_l2_median"]), fmt(med(f["ms"])),
                 match(f["raycast_match"])] for f in ph.get("fvr", [])] +
               [[f"ray caster {c['sampling']} step {fmt(c['step_voxels'])} voxel", fmt(c["rel_l2_worst"]),
                 fmt(c["rel_l2_median"]), fmt(med(c["ms"])), ""] for c in ph.get("raycast", [])])
    if "skipped" not in pl:
        agree = lambda a: [fmt(a["rel_l2"]), fmt(a["rel_l2_center"]), fmt(a["grey_linf"]), fmt(a["grey_rms"]),
                           pct(a["within5"]), fmt(a["scale_fit_median"], 4)]
        L += ["plastimatch against FVR on the CThead (worst over the views; plastimatch's output x 10 for cm → mm; "
              "centre = "
              "the middle half; scale = least-squares factor image / plastimatch):", ""]
        L += table(["image vs plastimatch", "rel L2", "rel L2 centre", "grey Linf", "grey RMS", "within 5", "scale"],
                   [[n, *agree(pl[k])] for n, k in (("FVR default (es4, pad 0.2)", "fvr_vs_plastimatch"),
                                                    ("FVR es8, pad 1.0", "es8_vs_plastimatch"),
                                                    ("ray caster (setting above)", "raycast_vs_plastimatch"))])
        L += [f"Geometry: a cone beam with SAD 100 m (near-parallel), the same pixel grid; plastimatch integrates "
              f"voxels as "
              f"boxes (Siddon), FVR the band-limited interpolant. Command per view: `{pl['command_template']}`.", ""]
    L += ["**FINUFFT** (type-2 3-D NUFFT of the same volume at the same slice points):", ""]
    if "skipped" in fn:
        L += [f"Skipped: {fn['skipped']}."]
    else:
        L += [f"Volume {fn['volume']['name']}, {fn['views']} view(s), {fn['points_per_view']} points per slice; "
              f"error = "
              f"||G - G_ref|| / ||G_ref||, G_ref from FINUFFT double at eps 1e-12 (checked against a direct sum at "
              f"{fn['reference_check']['points']} points: {fmt(fn['reference_check']['rel_diff'])}); FINUFFT "
              f"{fn['finufft_version']}, {fn['nthreads']} threads; our time is the slice kernel's profiling time.", ""]
        L += table(["method", "tolerance / setting", "precision", "ms per slice", "ms per slice batched", "rel error"],
                   [["FINUFFT", f"eps {fmt(e['eps'])}", e["precision"], fmt(e["ms_single"]), fmt(e["ms_batched"]),
                     fmt(e["rel_err"])] for e in fn["runs"]] +
                   [["fwvr slice kernel", f"{e['interp']}, pad {fmt(e['pad'], 1)} (preprocessing "
                     f"{fmt(e['preprocess_ms'])} ms once)", "float32", fmt(e["slice_ms"]), "", fmt(e["rel_err"])]
                    for e in fn["ours_errors"]])
    return L + [f"- Skipped: {s}" for s in r.get("skipped", [])]


def sec_stream(r, res):
    L = section("Client–server progressive streaming (issue 7)", r)
    L += [f"Server (`StreamServer`) and client (`StreamClient`, its own OpenCL context) over loopback TCP throttled to "
          f"{get(r, 'link', 'bandwidth_mbit')} Mbit/s and {get(r, 'link', 'latency_ms')} ms one-way latency; times "
          f"from the "
          f"request to the image on the client, medians of {r.get('repeats')} runs.", ""]
    L += [f"Skipped {s['volume']}: {s['reason']}." for s in r.get("skipped", [])]
    encodings = ("float32", "int16")
    for v in r.get("volumes", []):
        u = v["uncompressed_image"]
        L += [f"### {v['name']} (M = {v['levels']}, {v['wavelet']}, image {v['width']}x{v['height']}, slice grid "
              f"{v['slice_size']}, view θ {fmt(v['view_deg'][0], 0)}° φ {fmt(v['view_deg'][1], 0)}°)", ""]
        L += table(["payload", "level", "chunk bytes", "bytes so far", "arrived ms", "image ready ms"],
                   [[e, l["level"], l["chunk_bytes"], l["bytes_so_far"], fmt(l["arrived_ms"], 1), fmt(l["shown_ms"], 1)]
                    for e in encodings for l in v[e]["levels"]])
        L += table(["what", "bytes", "first image ms", "full resolution ms"],
                   [[f"coefficient stream, {e}", v[e]["total_bytes"], fmt(v[e]["first_image_ms"], 1),
                     fmt(v[e]["full_resolution_ms"], 1)] for e in encodings] +
                   [["final image, W×H float32", u["bytes"], fmt(u["ms"], 1), fmt(u["ms"], 1)]])
        L += [f"Link time alone for the uncompressed image: {fmt(u['link_only_ms'], 1)} ms; server work per at-rest "
              f"answer: "
              f"{fmt(v['server_answer_ms'], 1)} ms; local full render {fmt(v['local_render_ms'], 1)} ms; final "
              f"streamed image "
              f"vs local: float32 rel L2 {fmt(v['float32']['rel_l2_final_vs_local'])}, int16 "
              f"{fmt(v['int16']['rel_l2_final_vs_local'])}. The first image is ready "
              f"{fmt(u['ms'] / v['float32']['first_image_ms'], 1)}× sooner than the uncompressed final image.", ""]
        L += table(["scales", "bytes", "rel L2", "grey L∞", "‖Δ‖₂", "a-priori bound ‖Δ‖₂"],
                   [[b["scheme"], b["total_bytes"], g3(b["rel_l2_vs_float32"]), fmt(b["grey_linf"], 3),
                     g3(b["l2_error"]),
                     g3(b["bound_l2"])] for b in v["int16_blocking"]])
    return L


SECTIONS = [("fvr-stages", "fvr_stages", sec_fvr), ("fwvr-table1", "fwvr_table1", sec_table1),
            ("compact", "compact", sec_compact), ("interp", "interp_*", sec_interp), ("pareto", "pareto", sec_pareto),
            ("scaling", "scaling", sec_scaling), ("stability", "stability", sec_stability),
            ("peers", "peers", sec_peers), ("stream", "stream", sec_stream)]


# ---------------------------------------------------------------- the headline numbers

def ms(v):
    return f"{v:.1f} ms" if v >= 10 else f"{v:.2f} ms"


def headline(res, sfx):
    """The headline rows (measured, result, from), each from a JSON file of the run; a missing file drops its rows."""
    J = lambda stem: load(os.path.join(res, stem + sfx + ".json")) or {}
    rows, e = [], lambda v: fmt(v, 2, True)
    for v in J("fvr_stages").get("volumes", [])[:1]:
        frame = {c["interp"]: med(c["frame"]["total_ms"]) for c in v["configs"] if c["fft"] == "fftw"}
        prep = next(med(c["preprocess"]["total_ms"]) for c in v["configs"])
        ratio = next((c["ratio_opencl_over_cpp"] for c in v["slice_compare"] if c["interp"] == "bspline3"), math.nan)
        rows += [(f"FVR frame, {v['name']}: " + " / ".join(frame), " / ".join(ms(x) for x in frame.values())),
                 (f"preprocessing (pad, deapodise, 3-D FFT, upload), {v['name']}", f"{prep / 1000:.2f} s"),
                 ("OpenCL slice kernel / the same loop in C++, bspline3", f"{ratio:.2f}×")][:3 if frame else 0]
        rows = [x + ("fvr_stages.json",) for x in rows]
    for v in J("fwvr_table1").get("volumes", [])[-1:]:
        m = v["schemes"]["non_pyramidal"]["medians"]
        rows += [(f"FWVR {v['name']}: level-M image / all levels (paper, Pentium III, 256³: 1.45 s / 2.14 s)",
                  f"{ms(med(m['cum_wall_L' + str(v['levels'])]))} / {ms(med(m['cum_wall_L0']))}", "fwvr_table1.json"),
                 ("FWVR refinement step (slowest level; paper ≈ 0.2–0.5 s)",
                  ms(max(med(m[f"L{i}_wall"]) for i in range(v["levels"]))), "fwvr_table1.json")]
    it = J("interp_cthead_M3") or J("interp_cthead128_M2")
    if it.get("runs") and "frame_native_ms_median" in it["runs"][0]:
        x = it["runs"][0]
        rows.append((f"view interpolation frame, native level M / full size (direct FWVR: "
                     f"{ms(it['direct_native_ms_median'])} / {ms(it['direct_full_ms_median'])}; paper: 0.18 s)",
                     f"{ms(x['frame_native_ms_median'])} / {ms(x['frame_full_ms_median'])}", "interp_*.json"))
    ser = scaling_series(J("scaling").get("runs", []))
    if ser["fvr_frame"]["exponent"] and ser["raycast_frame"]["exponent"]:
        rows.append(("growth of the frame time with N: FVR / ray caster (models N² log N / N³)",
                     f"N^{ser['fvr_frame']['exponent']:.2f} / "
                     f"N^{ser['raycast_frame']['exponent']:.2f}", "scaling.json"))
    worst = {k: c["rel_l2_worst"] for c in J("pareto").get("configs", []) for k in ("paper", "default") if c.get(k)}
    if len(worst) == 2:
        rows.append(("worst rel. L2 on the Gaussian phantom: paper setting / default (es4, deapodised)",
                     f"{e(worst['paper'])} / {e(worst['default'])}", "pareto.json"))
    peers = J("peers")
    ct, fn = peers.get("cthead", {}), peers.get("finufft", {})
    pl, prow = ct.get("plastimatch", {}), []
    if "fvr" in ct:
        prow.append((f"FVR frame ({ms(med(ct['fvr']['frame_wall_ms']))}) vs the ray caster at equal phantom accuracy "
                     f"({ct['raycast']['sampling']}, step {ct['raycast']['step']:g})",
                     f"{ct['ratio_raycast_over_fvr']:.0f}× faster"))
        prow.append(("FVR frame vs plastimatch exact DRR (net of start-up / whole process); image agreement (rel. L2)",
                     f"skipped: {pl['skipped']}" if "skipped" in pl else f"{pl['ratio_net_over_fvr']:.0f}× / "
                     f"{pl['ratio_gross_over_fvr']:.0f}× faster; {e(pl['es8_vs_plastimatch']['rel_l2'])}"))
    runs = [x for x in fn.get("runs", []) if x["precision"] == "double" and x["eps"] == 1e-6]
    ours = [x for x in fn.get("ours_errors", []) if x["interp"] == "es8" and x["pad"] == 1.0]
    if runs and ours:
        prow.append(("slice values: FINUFFT eps 1e-6 vs our es8 pad 1.0 (ms per slice, error; FVR pays its 3-D FFT "
                     "once)",
                     f"{ms(runs[0]['ms_single'])}, {e(runs[0]['rel_err'])} vs {ms(ours[0]['slice_ms'])}, "
                     f"{e(ours[0]['rel_err'])}"))
    elif "skipped" in fn:
        prow.append(("slice values: FINUFFT", f"skipped: {fn['skipped']}"))
    return [row(a, b, f"`{c}`") for a, b, c in rows + [x + ("peers.json",) for x in prow]]


def preamble(res, sfx, rows):
    # The first study's JSON that records a device (files of older programs held only its name).
    first = next((r for r in (load(p) for p in sorted(glob.glob(os.path.join(res, f"*{sfx}.json"))))
                  if r and "machine" in r and isinstance(r.get("device"), dict)), {})
    m, d = first.get("machine", {}), first.get("device", {})
    suite = get(load(os.path.join(res, f"suite_timing{sfx}.json")), "total_seconds")
    L = ["# fwvr benchmark report", "",
         "Each section below is written by `bench/summarize.py` from the JSON of one study "
         "of `fwvr-bench` in this directory (between `<!-- name:begin -->` and `<!-- name:end -->` markers).", ""]
    if m:
        L += [f"**Machine**: {m.get('cpu_model', '?')}, {m.get('logical_cores', '?')} logical cores (shared with "
              f"other jobs), "
              f"{m.get('ram_gib', '?')} GiB RAM, {m.get('kernel', '?')}. **OpenCL device**: {d.get('name', '?')} "
              f"({d.get('platform', '?')}, {d.get('version', '?')}). Timings on these shared machines jitter 1.5–2× "
              f"between "
              "runs; compare numbers within one section.", ""]
    L += ["**Regenerate**: `bench/run_bench.sh` (full suite" + (f", {suite / 60:.0f} min in the last "
                                                                f"run" if suite else "")
          + "; `--quick` is the ≤ 3 min CI smoke test). Peers: `scripts/install-peers.sh`.", ""]
    stand = ["## Where we stand", ""] + table(["measured", "result", "from"], rows) if rows else []
    return "\n".join(L + stand + [""])


def splice(text, name, body):
    """Replaces the block between name's markers in text (or appends it)."""
    block = f"<!-- {name}:begin -->\n{body.rstrip()}\n<!-- {name}:end -->"
    pat = re.compile(rf"<!-- {re.escape(name)}:begin -->.*?<!-- {re.escape(name)}:end -->", re.S)
    return pat.sub(lambda _: block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"


def write(path, text):
    with open(path + ".tmp", "w") as out:
        out.write(text)
    os.replace(path + ".tmp", path)


def parse_args(argv):
    """RESULTS_DIR, the remaining positional arguments and the file suffix of a run ('_quick' with --quick)."""
    args = [a for a in argv[1:] if a != "--quick"]
    return (args[0] if args else os.path.join(HERE, "results")), args[1:], "_quick" if "--quick" in argv else ""


def interp_files(res, sfx):
    """The interp_<dataset>_M<levels> results of the run, by stem (without the suffix)."""
    files = sorted(p for p in glob.glob(os.path.join(res, "interp_*.json")) if p.endswith("_quick.json") == bool(sfx))
    data = {os.path.basename(p)[:-len(sfx + ".json")]: load(p) for p in files}
    return {k: v for k, v in data.items() if v}


def main(argv):
    global SFX
    res, rest, sfx = parse_args(argv)
    SFX, readme = sfx, rest[0] if rest else None
    report = os.path.join(res, f"REPORT{sfx}.md")
    text = open(report).read() if os.path.exists(report) else ""
    rows = headline(res, sfx)
    first = re.search(r"^<!-- [\w-]+:begin -->$", text, flags=re.M)
    body = text[first.start():] if first else ""
    for name, stem, make in SECTIONS:
        data = interp_files(res, sfx) if stem == "interp_*" else load(os.path.join(res, stem + sfx + ".json"))
        if data:
            body = splice(body, name, "\n".join(make(data, res)) + "\n")
    write(report, preamble(res, sfx, rows) + body.lstrip())
    print(f"summarize.py: wrote {report}")
    if readme and rows and os.path.exists(readme):
        new = ("<!-- bench-headline:begin -->\nHeadline numbers of the last full `bench/run_bench.sh` run (written by "
               "`bench/summarize.py` from the JSON in `bench/results/`; the whole story, charts and the peers in "
               "[`bench/results/REPORT.md`](bench/results/REPORT.md)):\n\n" +
               "\n".join(table(["measured", "result", "from"], rows)) + "<!-- bench-headline:end -->")
        r = open(readme).read()
        if "<!-- bench-headline:begin -->" in r:
            r = re.sub(r"<!-- bench-headline:begin -->.*?<!-- bench-headline:end -->", lambda _: new, r, flags=re.S)
        else:
            r = r.replace("## Results\n", "## Results\n\n" + new + "\n", 1)
        write(readme, r)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
