#!/usr/bin/env python3
"""FINUFFT as a peer of FVR's slice extraction, called by `fwvr-bench peers`.

Usage: finufft_peer.py MANIFEST.json OUT.json [--quick]

The manifest (written by bench/study_peers.cpp) names the volume V[z][y][x] (raw float32), its
spacing, the slice points of each view as frequencies omega (raw float64, cycles per world unit,
x y z) and our kernels' estimates (raw complex64) of G(omega) = sum V exp(-2 pi i omega . p), with p the voxel's
world position (volume centre at the origin, docs/contract.md).

FINUFFT's type 2 computes c_j = sum_k f_k exp(-i k . x_j) for integer modes
k in [-N/2, (N-1)/2]. Voxel index i sits at p = (i - (N-1)/2) s = (k + delta) s with
k = i - floor(N/2) and delta = 1/2 for even N, 0 for odd N, so
G(omega) = exp(-2 pi i sum_a omega_a s_a delta_a) * c(x = 2 pi omega s).
"""
import json
import os
import sys
import time

import numpy as np

EPS_LIST = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
NTHREADS = int(os.environ.get("OMP_NUM_THREADS", os.cpu_count() or 2))


def rel_err(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    manifest_path, out_path = args
    import finufft

    base = os.path.dirname(manifest_path)
    man = json.load(open(manifest_path))
    dims = np.array(man["dims"])  # x, y, z
    vol = np.fromfile(os.path.join(base, man["volume"]), dtype=np.float32).reshape(dims[::-1])  # (nz, ny, nx)
    spacing = np.array(man["spacing"], dtype=np.float64)  # x, y, z
    delta = np.where(dims % 2 == 0, 0.5, 0.0)
    omegas = [np.fromfile(os.path.join(base, v["omega"])).reshape(-1, 3) for v in man["views"]]  # (n, 3) x y z

    def nufft_args(om):
        t = 2 * np.pi * om * spacing  # radians per mode step, x y z
        phase = np.exp(-2j * np.pi * (om * spacing * delta).sum(axis=1))
        # Mode axes follow the array's (z, y, x); the point coordinates must follow them.
        return t[:, 2].copy(), t[:, 1].copy(), t[:, 0].copy(), phase

    def evaluate(om, eps, dtype, batched_points=None):
        """Plan + setpts + execute; returns (G, seconds of setpts + execute, plan seconds)."""
        f = vol.astype(np.complex64 if dtype == "single" else np.complex128)
        tz, ty, tx, phase = nufft_args(om)
        real = np.float32 if dtype == "single" else np.float64
        t0 = time.perf_counter()
        plan = finufft.Plan(2, f.shape, eps=eps, isign=-1, dtype=f.dtype, nthreads=NTHREADS)
        t1 = time.perf_counter()
        plan.setpts(tz.astype(real), ty.astype(real), tx.astype(real))
        c = plan.execute(f)
        t2 = time.perf_counter()
        return c.astype(np.complex128) * phase, t2 - t1, t1 - t0

    # Reference: double precision at eps 1e-12, checked against the direct sum over every
    # voxel at a few points (separable: sum_z e_z sum_y e_y sum_x V e_x).
    refs = [evaluate(om, 1e-12, "double")[0] for om in omegas]
    rng = np.random.default_rng(1)
    idx = rng.choice(len(omegas[0]), size=16 if quick else 48, replace=False)
    pos = [(np.arange(n) - (n - 1) / 2) * s for n, s in zip(dims, spacing)]  # x, y, z
    v64 = vol.astype(np.float64)
    e = [np.exp(-2j * np.pi * np.outer(omegas[0][idx, a], pos[a])) for a in range(3)]  # (points, n_a), x y z
    direct = np.array([e[2][k] @ ((v64 @ e[0][k]) @ e[1][k]) for k in range(len(idx))])
    ref_check = {"points": int(len(idx)), "rel_diff": rel_err(refs[0][idx], direct)}

    all_om = np.concatenate(omegas)
    all_ref = np.concatenate(refs)
    runs = []
    precisions = ([("single", [1e-3]), ("double", [1e-6])] if quick else
                  [("single", [e for e in EPS_LIST if e >= 1e-5]), ("double", EPS_LIST)])
    for dtype, eps_list in precisions:
        for eps in eps_list:
            singles = [evaluate(om, eps, dtype)[1] for om in omegas]
            g_all, s_all, plan_s = evaluate(all_om, eps, dtype)
            runs.append({"eps": eps, "precision": dtype, "ms_single": 1000 * float(np.median(singles)),
                         "ms_batched": 1000 * s_all / len(omegas), "plan_ms": 1000 * plan_s,
                         "rel_err": rel_err(g_all, all_ref)})
            print(f"finufft {dtype} eps {eps:g}: {runs[-1]['ms_single']:.1f} ms/slice, "
                  f"{runs[-1]['ms_batched']:.1f} batched, err {runs[-1]['rel_err']:.2e}", file=sys.stderr)

    ours = []
    for o in man["ours"]:
        g = np.concatenate([np.fromfile(os.path.join(base, f),
                                        dtype=np.complex64) for f in o["files"]]).astype(np.complex128)
        ours.append({"interp": o["interp"], "pad": o["pad"], "slice_ms": o["slice_ms"]["median"],
                     "preprocess_ms": o["preprocess_ms"], "rel_err": rel_err(g, all_ref)})

    out = {"finufft_version": getattr(finufft, "__version__", "unknown"), "nthreads": NTHREADS,
           "views": len(omegas), "points_per_view": int(len(omegas[0])), "reference": "FINUFFT double, eps 1e-12",
           "reference_check": ref_check, "runs": runs, "ours_errors": ours}
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
