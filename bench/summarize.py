#!/usr/bin/env python3
"""Writes the headline numbers of the latest full benchmark run (issue 5).

usage: summarize.py [RESULTS_DIR] [README]

Reads bench/results/*.json (fvr_stages, fwvr_table1, pareto, peers, interp_*, compact,
suite_timing) and rewrites
  - the preamble of RESULTS_DIR/REPORT.md (everything before the first section marker):
    machine, device, how to regenerate, and "Where we stand" against the paper and peers;
  - the block between <!-- bench-headline:begin --> and <!-- bench-headline:end --> in
    README (appended to its "## Results" section if the markers are missing).
Every number comes from a JSON file; a missing file or field leaves its line out.
"""
import glob
import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def get(d, *keys):
    for k in keys:
        if d is None:
            return None
        if isinstance(k, int):
            d = d[k] if isinstance(d, list) and len(d) > k else None
        else:
            d = d.get(k) if isinstance(d, dict) else None
    return d


def ms(v):
    return f"{v:.1f} ms" if v >= 10 else f"{v:.2f} ms"


def sci(v):
    return f"{v:.1e}" if v < 0.01 else f"{v:.3f}"


def fvr_config(stages, volume, interp, fft="fftw"):
    for v in get(stages, "volumes") or []:
        if v.get("name") == volume:
            for c in v.get("configs", []):
                if c.get("interp") == interp and c.get("fft") == fft:
                    return c
    return None


def facts(res):
    """Collects the headline numbers: list of (key, text) with the JSON they came from."""
    f = {}
    stages = load(os.path.join(res, "fvr_stages.json"))
    c = fvr_config(stages, "cthead-256x256x113", "bspline3")
    if c:
        f["fvr_bspline3"] = get(c, "frame", "total_ms", "median")
        f["prep"] = get(c, "preprocess", "total_ms", "median")
    for k in ("es4", "es8"):
        c = fvr_config(stages, "cthead-256x256x113", k)
        if c:
            f["fvr_" + k] = get(c, "frame", "total_ms", "median")
    for v in get(stages, "volumes") or []:
        for c in v.get("slice_compare", []) if v.get("name") == "cthead-256x256x113" else []:
            if c.get("interp") == "bspline3":
                f["slice_ratio"] = c.get("ratio_opencl_over_cpp")
    f["stages_device"] = get(stages, "device", "name")
    f["stages_devices_found"] = len(get(stages, "all_devices") or []) or None

    t1 = load(os.path.join(res, "fwvr_table1.json"))
    for v in get(t1, "volumes") or []:
        if v.get("name") == "cthead-256x256x113":
            m = get(v, "schemes", "non_pyramidal", "medians") or {}
            f["fwvr_l3"] = get(m, "cum_wall_L3", "median")
            f["fwvr_all"] = get(m, "cum_wall_L0", "median")
            steps = [get(m, f"L{i}_wall", "median") for i in range(3)]
            if all(s is not None for s in steps):
                f["fwvr_step"] = max(steps)

    par = load(os.path.join(res, "pareto.json"))
    for c in get(par, "configs") or []:
        if c.get("paper"):
            f["pareto_paper"] = c.get("rel_l2_worst")
        if c.get("default"):
            f["pareto_default"] = c.get("rel_l2_worst")

    peers = load(os.path.join(res, "peers.json"))
    ct = get(peers, "cthead")
    if ct:
        f["peer_fvr_ms"] = get(ct, "fvr", "frame_wall_ms", "median")
        f["peer_raycast_ms"] = get(ct, "raycast", "frame_wall_ms", "median")
        f["peer_raycast_ratio"] = ct.get("ratio_raycast_over_fvr")
        f["peer_raycast_setting"] = f"{get(ct, 'raycast', 'sampling')}, step {get(ct, 'raycast', 'step'):g}"
        pl = ct.get("plastimatch", {})
        if "skipped" in pl:
            f["peer_plastimatch_skipped"] = pl["skipped"]
        else:
            f["peer_pl_ms"] = pl.get("net_ms_median")
            f["peer_pl_ratio"] = pl.get("ratio_net_over_fvr")
            f["peer_pl_gross_ratio"] = pl.get("ratio_gross_over_fvr")
            f["peer_pl_rel"] = get(pl, "es8_vs_plastimatch", "rel_l2")
            f["peer_pl_within5"] = get(pl, "fvr_vs_plastimatch", "within5")
        f["peer_default_vs_es8"] = get(ct, "fvr_vs_es8", "rel_l2")
        f["peer_loadavg"] = get(peers, "machine", "loadavg_start", 0)
    fn = get(peers, "finufft")
    if fn and "skipped" not in fn:
        runs = [r for r in fn.get("runs", []) if r["precision"] == "double" and r["eps"] == 1e-6]
        ours = [o for o in fn.get("ours_errors", []) if o["interp"] == "es8" and o["pad"] == 1.0]
        if runs and ours:
            f["fn_ms"], f["fn_batched"], f["fn_err"] = runs[0]["ms_single"], runs[0]["ms_batched"], runs[0]["rel_err"]
            f["our_es8_ms"], f["our_es8_err"] = ours[0]["slice_ms"], ours[0]["rel_err"]
    elif fn:
        f["fn_skipped"] = fn["skipped"]

    paths = sorted(glob.glob(os.path.join(res, "interp*.json")), key=lambda p: "cthead_M3" not in p)
    for path in [p for p in paths if "quick" not in p]:
        j = load(path)
        j = j.get("result", j) if isinstance(j, dict) else j  # the result may be wrapped
        direct = get(j, "direct_full_ms_median")
        frame = get(j, "runs", 0, "frame_full_ms_median")
        if direct and frame:
            f["interp_direct"], f["interp_frame"] = direct, frame
            f["interp_native"] = get(j, "runs", 0, "frame_native_ms_median")
            f["interp_direct_native"] = get(j, "direct_native_ms_median")
            break

    sc = get(load(os.path.join(res, "scaling.json")), "series")
    if sc:
        f["scale_fvr"] = get(sc, "fvr_frame", "exponent")
        f["scale_ray"] = get(sc, "raycast_frame", "exponent")
    timing = load(os.path.join(res, "suite_timing.json"))
    if timing:
        f["suite_s"] = timing.get("total_seconds")
    f["machine"] = get(stages, "machine") or get(peers, "machine")
    f["device"] = get(stages, "device") or get(peers, "device")
    return {k: v for k, v in f.items() if v is not None}


def where_we_stand(f):
    s = []
    if "fvr_bspline3" in f:
        s.append(f"An FVR frame of the CThead (256×256×113, 427² image) takes {ms(f['fvr_bspline3'])} with the paper's "
                 f"cubic B-spline and {ms(f.get('fvr_es4', float('nan')))} with the default es4 kernel, after "
                 f"{f['prep'] / 1000:.2f} s of preprocessing; the paper gives no FVR frame time, but its FWVR slice "
                 "extraction alone took 1.05 s on a Pentium III 500 MHz.")
    if "fwvr_l3" in f:
        s.append(f"FWVR (Algorithm 2) shows its level-3 image after {ms(f['fwvr_l3'])} and all levels after "
                 f"{ms(f['fwvr_all'])} (paper: 1.45 s and 2.14 s).")
    if "interp_frame" in f:
        s.append(f"View interpolation (Algorithm 3) renders a full-size frame in {ms(f['interp_frame'])} against "
                 f"{ms(f['interp_direct'])} for direct FWVR ({f['interp_direct'] / f['interp_frame']:.1f}×)"
                 + (f", and a native-size level-3 frame in {ms(f['interp_native'])} against {ms(f['interp_direct_native'])} "
                    f"({f['interp_direct_native'] / f['interp_native']:.0f}×; paper: 0.18 s)" if f.get("interp_native") else "")
                 + ".")
    if "scale_fvr" in f and "scale_ray" in f:
        s.append(f"Per frame, FVR grows like N^{f['scale_fvr']:.2f} over phantoms 64³…512³ (model N² log N) and the ray caster "
                 f"like N^{f['scale_ray']:.2f} (model N³).")
    if "pareto_paper" in f:
        s.append(f"On the Gaussian-blob phantom the paper's setting (cubic B-spline, 20 % padding, no correction) has a "
                 f"worst relative L2 error of {sci(f['pareto_paper'])}; the default (es4, deapodised) "
                 f"{sci(f['pareto_default'])} at about the same cost (see the Pareto chart).")
    if "peer_raycast_ratio" in f:
        load_note = ("so absolute times are inflated, ratios less so" if f.get("peer_loadavg", 0) > 1.5
                     else "a quiet machine")
        t = (f"Against the peers, measured in one run (load average {f.get('peer_loadavg', 0):.1f}; {load_note}): the FVR frame "
             f"({ms(f['peer_fvr_ms'])}) is {f['peer_raycast_ratio']:.0f}× faster "
             f"than the library's ray caster at equal phantom accuracy ({f['peer_raycast_setting']}, {ms(f['peer_raycast_ms'])})")
        if "peer_pl_ratio" in f:
            t += (f" and {f['peer_pl_ratio']:.0f}× faster than plastimatch's exact DRR ({ms(f['peer_pl_ms'])} net of process "
                  f"start-up, {f['peer_pl_gross_ratio']:.0f}× counting it), whose images agree with converged FVR to "
                  f"{sci(f['peer_pl_rel'])} relative L2 (box vs band-limited voxel model, near-parallel cone beam)")
        elif "peer_plastimatch_skipped" in f:
            t += f"; plastimatch was skipped ({f['peer_plastimatch_skipped']})"
        s.append(t + ".")
        if "peer_default_vs_es8" in f:
            s.append(f"On the real CT the default setting is {sci(f['peer_default_vs_es8'])} (relative L2) from converged "
                     "FVR (es8, pad 1.0) — far more than on the smooth phantom, because CT data carry energy up to the "
                     "Nyquist band, where 20 % padding aliases most; use `--interp es8 --pad 1.0` when accuracy matters.")
    if "fn_ms" in f:
        s.append(f"FINUFFT at tolerance 1e-6 evaluates the same slice points in {ms(f['fn_ms'])} per slice "
                 f"({ms(f['fn_batched'])} batched), error {sci(f['fn_err'])}; our es8 kernel at pad 1.0 reaches "
                 f"{sci(f['our_es8_err'])} in {ms(f['our_es8_ms'])}, because FVR pays the 3-D FFT once while a type-2 "
                 "NUFFT pays it on every call.")
    elif "fn_skipped" in f:
        s.append(f"FINUFFT was skipped ({f['fn_skipped']}).")
    return " ".join(s)


def preamble(f):
    m, d = f.get("machine", {}), f.get("device", {})
    lines = ["# fwvr benchmark report", "",
             "Each section below is written by one generator between `<!-- name:begin -->` and",
             "`<!-- name:end -->` markers; rerunning a generator replaces only its own section. This",
             "preamble is written by `bench/summarize.py` from the JSON files of the same directory.", ""]
    if m:
        lines.append(f"**Machine**: {m.get('cpu_model', '?')}, {m.get('logical_cores', '?')} logical cores (shared with "
                     f"other jobs), {m.get('ram_gib', '?')} GiB RAM, {m.get('kernel', '?')}. **OpenCL device**: "
                     f"{d.get('name', '?')} ({d.get('platform', '?')}, {d.get('version', '?')})"
                     + (f"; {f['stages_devices_found']} OpenCL device(s) found (`fwvr-bench --all-devices`)" if f.get("stages_devices_found") else "")
                     + ". Timings on these shared machines jitter 1.5–2× between runs; compare numbers within one section.")
        lines.append("")
    lines.append("**Regenerate**: `bench/run_bench.sh` (full suite"
                 + (f", {f['suite_s'] / 60:.0f} min in the last run" if f.get("suite_s") else "")
                 + "; `--quick` is the ≤ 3 min CI smoke test). Peers: `scripts/install-peers.sh` (plastimatch, FINUFFT).")
    lines.append("")
    wws = where_we_stand(f)
    if wws:
        lines += ["## Where we stand", "", wws, ""]
    lines.append("")
    return "\n".join(lines)


def readme_block(f):
    rows = []
    if "fvr_bspline3" in f:
        rows.append(f"| FVR frame, CThead 256×256×113 → 427²: cubic B-spline / default es4 / es8 | "
                    f"{ms(f['fvr_bspline3'])} / {ms(f.get('fvr_es4', 0))} / {ms(f.get('fvr_es8', 0))} | `fvr_stages.json` |")
        rows.append(f"| preprocessing (pad, deapodise, 3-D FFT, upload) | {f['prep'] / 1000:.2f} s | `fvr_stages.json` |")
    if "slice_ratio" in f:
        rows.append(f"| OpenCL slice kernel / the same loop in C++ (2 threads), bspline3 | {f['slice_ratio']:.2f}× | `fvr_stages.json` |")
    if "fwvr_l3" in f:
        rows.append(f"| FWVR: level-3 image / all levels (paper, Pentium III: 1.45 s / 2.14 s) | {ms(f['fwvr_l3'])} / "
                    f"{ms(f['fwvr_all'])} | `fwvr_table1.json` |")
        if "fwvr_step" in f:
            rows.append(f"| FWVR refinement step (slowest level; paper ≈ 0.2–0.5 s) | {ms(f['fwvr_step'])} | `fwvr_table1.json` |")
    if "interp_frame" in f:
        rows.append(f"| view interpolation frame, full size / native level 3 (direct FWVR: {ms(f['interp_direct'])} / "
                    f"{ms(f.get('interp_direct_native', 0))}) | {ms(f['interp_frame'])} / {ms(f.get('interp_native', 0))} | `interp_*.json` |")
    if "scale_fvr" in f and "scale_ray" in f:
        rows.append(f"| growth of the frame time with N (64³…512³): FVR / ray caster | N^{f['scale_fvr']:.2f} / N^{f['scale_ray']:.2f} | `scaling.json` |")
    if "pareto_paper" in f:
        rows.append(f"| worst rel. L2 on the Gaussian phantom: paper setting / default | {sci(f['pareto_paper'])} / "
                    f"{sci(f['pareto_default'])} | `pareto.json` |")
    if "peer_raycast_ratio" in f:
        rows.append(f"| FVR frame vs the ray caster at equal phantom accuracy ({f['peer_raycast_setting']}) | "
                    f"{f['peer_raycast_ratio']:.0f}× faster | `peers.json` |")
    if "peer_pl_ratio" in f:
        rows.append(f"| FVR frame vs plastimatch exact DRR (net of start-up / whole process); image agreement (rel. L2) | "
                    f"{f['peer_pl_ratio']:.0f}× / {f['peer_pl_gross_ratio']:.0f}× faster; {sci(f['peer_pl_rel'])} | `peers.json` |")
    if "fn_ms" in f:
        rows.append(f"| slice values: FINUFFT eps 1e-6 vs our es8 pad 1.0 (ms per slice, error) | {ms(f['fn_ms'])}, "
                    f"{sci(f['fn_err'])} vs {ms(f['our_es8_ms'])}, {sci(f['our_es8_err'])} | `peers.json` |")
    if not rows:
        return ""
    head = ("Headline numbers of the last full `bench/run_bench.sh` run (written by `bench/summarize.py` from the JSON in "
            "`bench/results/`; the whole story, charts and the peers in [`bench/results/REPORT.md`](bench/results/REPORT.md)):\n\n"
            "| measured | result | from |\n|---|---|---|\n")
    return head + "\n".join(rows) + "\n"


def main(argv):
    res = argv[1] if len(argv) > 1 else os.path.join(HERE, "results")
    readme = argv[2] if len(argv) > 2 else os.path.join(HERE, "..", "README.md")
    f = facts(res)
    report = os.path.join(res, "REPORT.md")
    text = open(report).read() if os.path.exists(report) else ""
    first = re.search(r"^<!-- [\w-]+:begin -->$", text, flags=re.M)  # the first section marker line
    body = text[first.start():] if first else ""
    with open(report + ".tmp", "w") as out:
        out.write(preamble(f) + body)
    os.replace(report + ".tmp", report)

    block = readme_block(f)
    if block and os.path.exists(readme):
        r = open(readme).read()
        new = "<!-- bench-headline:begin -->\n" + block + "<!-- bench-headline:end -->"
        if "<!-- bench-headline:begin -->" in r:
            r = re.sub(r"<!-- bench-headline:begin -->.*?<!-- bench-headline:end -->", lambda _: new, r, flags=re.S)
        elif "## Results" in r:
            r = r.replace("## Results\n", "## Results\n\n" + new + "\n", 1)
        else:
            r += "\n## Results\n\n" + new + "\n"
        with open(readme + ".tmp", "w") as out:
            out.write(r)
        os.replace(readme + ".tmp", readme)
    print("summarize.py: REPORT.md preamble" + (" and README headline block" if block else "") + " written")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
