"""A small DRR data set for learning: random views of one volume, rendered in batches through
the library's pipelined render_many, with a tqdm progress bar, saved as one .npz
(images float32 (N, H, W) line integrals, angles (N, 2) in degrees, spacing, pixel).

    python python/examples/drr_dataset.py [VOLUME] [-n 64] [--size 128] [-o drr.npz]
VOLUME: a volume file (.nrrd/.nhdr/.mhd/.mha/.npy) or phantom:NAME[:N] (default phantom:shepp-logan:64).
"""
import argparse

import numpy as np
from tqdm import tqdm

import fwvr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("volume", nargs="?", default="phantom:shepp-logan:64")
    ap.add_argument("-n", type=int, default=64, help="number of views")
    ap.add_argument("--size", type=int, default=128, help="image side in pixels")
    ap.add_argument("--batch", type=int, default=16, help="views per render_many call")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", default="drr.npz")
    args = ap.parse_args()

    vol = fwvr.load(args.volume)  # --values auto: HU data is mapped to attenuation, as the CLI does
    r = fwvr.Renderer(vol, expected_views=args.n)
    g = r.geometry()
    pixel = g["pixel"] * g["width"] / args.size  # the default field of view at args.size pixels
    rng = np.random.default_rng(args.seed)
    # Directions uniform on the sphere: cos(theta) uniform in [-1, 1], phi uniform in [0, 360).
    angles = np.column_stack([np.degrees(np.arccos(rng.uniform(-1, 1, args.n))), rng.uniform(0, 360, args.n)])
    images = np.empty((args.n, args.size, args.size), np.float32)
    with tqdm(total=args.n, unit="view", desc="DRRs") as bar:
        for i in range(0, args.n, args.batch):
            chunk = angles[i:i + args.batch]
            r.render_many(chunk, size=args.size, pixel=pixel, out=images[i:i + len(chunk)])
            bar.update(len(chunk))
    np.savez(args.output, images=images, angles=angles, spacing=np.array(vol.spacing), pixel=pixel)
    print(f"{args.output}: {args.n} views of {vol.source}, {args.size}x{args.size} px of {pixel:.3g}, "
          f"plan {r.plan['interp']}, preprocessing {r.timings['preprocess']['total_ms']:.0f} ms")


if __name__ == "__main__":
    main()
