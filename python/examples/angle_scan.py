"""A similarity metric over angles, as a 2D/3D registration's first search does: a 'fixed'
X-ray (here a DRR at an angle the search does not know, plus noise) against DRRs of the volume
over a grid of (theta, phi); prints the best angles and the metric's profile.

    python python/examples/angle_scan.py [VOLUME] [--truth 62,35] [--step 4]
"""
import argparse

import numpy as np

import fwvr


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised cross-correlation (1 = equal up to gain and offset)."""
    a = a - a.mean()
    b = b - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("volume", nargs="?", default="phantom:shepp-logan:64")
    ap.add_argument("--truth", default="62,35", help="theta,phi (degrees) of the fixed image")
    ap.add_argument("--step", type=float, default=4.0, help="grid step in degrees")
    ap.add_argument("--size", type=int, default=96)
    args = ap.parse_args()

    vol = fwvr.load(args.volume)
    theta0, phi0 = (float(s) for s in args.truth.split(","))
    thetas = np.arange(theta0 - 20, theta0 + 20 + 1e-9, args.step)
    phis = np.arange(phi0 - 20, phi0 + 20 + 1e-9, args.step)
    grid = np.array([(t, p) for t in thetas for p in phis])
    r = fwvr.Renderer(vol, expected_views=len(grid) + 1)
    g = r.geometry()
    pixel = g["pixel"] * g["width"] / args.size
    fixed = r.render(theta0, phi0, size=args.size, pixel=pixel)
    fixed = fixed + np.random.default_rng(1).normal(0, 0.02 * fixed.max(), fixed.shape).astype(np.float32)

    moving = r.render_many(grid, size=args.size, pixel=pixel)  # one batch: the plan is paid once
    scores = np.array([ncc(m, fixed) for m in moving]).reshape(len(thetas), len(phis))
    i, j = np.unravel_index(np.argmax(scores), scores.shape)
    print(f"{len(grid)} DRRs in {r.timings['last_batch_ms']:.0f} ms; best NCC {scores[i, j]:.4f} at "
          f"theta {thetas[i]:.1f}, phi {phis[j]:.1f} (truth {theta0:.1f}, {phi0:.1f})")
    print("NCC along theta at the best phi: " + " ".join(f"{s:.3f}" for s in scores[:, j]))


if __name__ == "__main__":
    main()
