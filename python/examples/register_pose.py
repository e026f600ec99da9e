"""2D/3D pose registration with fwvr.Projector's analytic pose gradients, against a
derivative-free search on the same forward.

A target radiograph of a CT volume is rendered by the library's independent ray caster at a
pose the solver is not given. From starts up to --max-deg degrees and --max-mm mm away, the pose
(rotation vector w about the isocentre, isocentre shift t) minimises 1 - NCC(I(pose), target):
  gradient   L-BFGS (scipy) with the gradient from Projector.pose_vjp (one forward and one pose
             pass per evaluation), the rotation vector through the exponential's Jacobian;
  powell     scipy's Powell on the same forward, no gradient.
Success: the recovered pose within --tol-deg and --tol-mm of the truth (the shift along the beam
is not observable in a parallel projection and is left out of the error).

    python python/examples/register_pose.py [VOLUME] [--starts 20] [--size 128] [--json out.json]
Needs scipy.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import minimize

import fwvr
from fwvr.torch import _left_jacobian, rotvec_to_matrix  # NumPy helpers; torch itself is not used

SCALE = np.array([100.0, 100.0, 100.0, 1.0, 1.0, 1.0])  # parameters: w in 0.01 rad, t in mm


def default_volume() -> str:
    data = os.environ.get("FWVR_DATA_DIR") or str(pathlib.Path(__file__).resolve().parents[2] / ".." / "shared" / "data")
    return str(pathlib.Path(data) / "ct_head_cthead_stanford_256x256x113_uint16le.nhdr")


def matrix_to_rotvec(r):
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    if angle < 1e-12:
        return np.zeros(3)
    return angle / (2 * np.sin(angle)) * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def raycast(volume, rotation, iso, size, pixel):
    """The ray caster's image at the (theta, phi) view of a pose's beam (no roll), through the CLI."""
    d = rotation[:, 2]
    theta = float(np.degrees(np.arccos(np.clip(d[2], -1, 1))))
    phi = float(np.degrees(np.arctan2(d[1], d[0])) % 360)
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "t.npy"
        subprocess.run([fwvr.cli_path(), "render", volume, "--method", "raycast", "--theta", f"{theta:.12g}", "--phi",
                        f"{phi:.12g}", "--isocenter", ",".join(f"{float(c):.12g}" for c in iso), "--size",
                        str(size), "--pixel", f"{pixel:.12g}", "-o", str(out)], check=True, stdout=subprocess.DEVNULL)
        return np.load(out).astype(np.float32), theta, phi


def view_rotation(theta, phi):
    t, p = np.radians(theta), np.radians(phi)
    d = np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    u = np.array([-np.sin(p), np.cos(p), 0.0])
    return np.stack([np.cross(u, d), u, d], axis=1)


class Problem:
    def __init__(self, p, target, r_start, iso_start):
        self.p, self.r0, self.iso0 = p, r_start, iso_start
        target = target.astype(np.float64)  # NCC near 1 needs double sums: 1 - NCC reaches 1e-7
        self.t = target - target.mean()
        self.tn = np.linalg.norm(self.t)
        self.evaluations = 0

    def pose(self, q):
        q = q / SCALE
        return rotvec_to_matrix(q[:3]) @ self.r0, self.iso0 + q[3:]

    def loss(self, q, gradient=True):
        self.evaluations += 1
        rot, iso = self.pose(q)
        img = self.p.project(rotations=[rot], isocenters=[iso])[0].astype(np.float64)
        i = img - img.mean()
        inorm = np.linalg.norm(i)
        ncc = float(np.vdot(i, self.t) / (inorm * self.tn))
        if not gradient:
            return 1 - ncc
        dncc = self.t / (inorm * self.tn) - ncc * i / inorm**2
        g = self.p.pose_vjp((-dncc)[None].astype(np.float32), rotations=[rot], isocenters=[iso])[0]
        gw = _left_jacobian(q[:3] / SCALE[:3]).T @ g[:3]
        return 1 - ncc, np.concatenate([gw, g[3:]]) / SCALE


def pose_error(rot, iso, rot_true, iso_true):
    angle = np.degrees(np.linalg.norm(matrix_to_rotvec(rot @ rot_true.T)))
    d = rot_true[:, 2]
    shift = iso - iso_true
    in_plane = shift - np.dot(shift, d) * d
    return angle, float(np.linalg.norm(in_plane))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("volume", nargs="?", default=default_volume())
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--max-deg", type=float, default=10.0)
    ap.add_argument("--max-mm", type=float, default=10.0)
    ap.add_argument("--tol-deg", type=float, default=0.1)
    ap.add_argument("--tol-mm", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-powell", action="store_true")
    ap.add_argument("--target", choices=["raycast", "fvr"], default="raycast",
                    help="who renders the target: the ray caster (independent) or the projector itself")
    ap.add_argument("--json")
    args = ap.parse_args()

    vol = fwvr.load(args.volume)
    truth = np.array(vol.array, np.float32)
    base = fwvr.Renderer(vol).geometry()
    pixel = base["pixel"] * base["width"] / args.size
    transform = {"origin": vol.origin, "direction": vol.direction} if vol.has_transform else {}
    p = fwvr.Projector(truth.shape, spacing=vol.spacing, views=[(90, 30)], size=args.size, pixel=pixel, tol=1e-3,
                       **transform)
    p.forward(truth)
    r_true = view_rotation(90, 30)
    iso_true = p.world_centre + np.array([4.0, -3.0, 5.0])
    target, theta, phi = raycast(args.volume, r_true, iso_true, args.size, pixel)
    r_true = view_rotation(theta, phi)
    if args.target == "fvr":
        target = p.project(rotations=[r_true], isocenters=[iso_true])[0]
    rng = np.random.default_rng(args.seed)
    results = {"gradient": [], "powell": []}
    for k in range(args.starts):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        w0 = np.radians(rng.uniform(0, args.max_deg)) * axis
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        t0 = rng.uniform(0, args.max_mm) * direction
        r_start, iso_start = rotvec_to_matrix(w0) @ r_true, iso_true + t0
        for method in ("gradient", "powell"):
            if method == "powell" and args.no_powell:
                continue
            prob = Problem(p, target, r_start, iso_start)
            start = time.perf_counter()
            if method == "gradient":
                res = minimize(prob.loss, np.zeros(6), jac=True, method="L-BFGS-B",
                               options={"maxiter": 200, "gtol": 1e-12, "ftol": 1e-15})
            else:
                res = minimize(lambda q: prob.loss(q, gradient=False), np.zeros(6), method="Powell",
                               options={"maxiter": 4000, "xtol": 1e-4, "ftol": 1e-12})
            seconds = time.perf_counter() - start
            rot, iso = prob.pose(res.x)
            deg, mm = pose_error(rot, iso, r_true, iso_true)
            # The residual pose in the true view's frame (rows v, u, beam d): where a bias sits.
            frame = r_true.T
            ok = deg <= args.tol_deg and mm <= args.tol_mm
            results[method].append({"start_deg": float(np.degrees(np.linalg.norm(w0))),
                                    "start_mm": float(np.linalg.norm(t0)), "error_deg": deg, "error_mm": mm,
                                    "rotation_vud_deg": list(np.degrees(frame @ matrix_to_rotvec(rot @ r_true.T))),
                                    "shift_vud_mm": list(frame @ (iso - iso_true)), "message": str(res.message),
                                    "success": ok, "evaluations": prob.evaluations, "iterations": int(res.nit),
                                    "seconds": seconds, "loss": float(res.fun)})
            print(f"start {k:2d} {method:8s}: from {np.degrees(np.linalg.norm(w0)):5.2f} deg {np.linalg.norm(t0):5.2f}"
                  f" mm to {deg:.4f} deg {mm:.4f} mm, {prob.evaluations} evaluations, {seconds:.1f} s"
                  f"{'' if ok else '  (missed)'}", file=sys.stderr)
    summary = {}
    for method, runs in results.items():
        if runs:
            summary[method] = {"success_rate": sum(r["success"] for r in runs) / len(runs),
                               "median_seconds": float(np.median([r["seconds"] for r in runs])),
                               "median_evaluations": float(np.median([r["evaluations"] for r in runs])),
                               "median_error_deg": float(np.median([r["error_deg"] for r in runs])),
                               "median_error_mm": float(np.median([r["error_mm"] for r in runs]))}
            print(f"{method}: {summary[method]}", file=sys.stderr)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"volume": args.volume, "size": args.size, "pixel": pixel,
                                                        "summary": summary, "runs": results}, indent=1))


if __name__ == "__main__":
    main()
