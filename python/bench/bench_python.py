"""Python overhead of fwvr.Renderer at 512 x 512, measured in one run (medians):
  * render(): wall time of the Python call minus the library's own frame time (FrameTimes.total_ms,
    timed inside the C++ call), as a fraction of that frame;
  * render_many(): views per second of the Python call against the library's batch alone (the C++
    render_many timed inside the binding), both into the same (N, H, W) array.
    python python/bench/bench_python.py [VOLUME] [--reps 15] [--views 32]
Prints one summary line (--json FILE: the numbers too). Load from other processes inflates both sides
alike; rerun when noisy."""
import argparse
import json
import os
import statistics
import sys
import time

os.environ.setdefault("FWVR_FFTW_PLANNER", "estimate")
import numpy as np  # noqa: E402

import fwvr  # noqa: E402

# The CT heads: $FWVR_DATA_DIR, else ../shared/data beside the checkout (docs/data.md).
DATA = os.environ.get("FWVR_DATA_DIR") or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..",
                                                       "shared", "data")
DEFAULT = os.path.normpath(os.path.join(DATA, "ct_head_cthead_stanford_256x256x113_uint16le.nhdr"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("volume", nargs="?", default=DEFAULT if os.path.exists(DEFAULT) else "phantom:shepp-logan:128")
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--views", type=int, default=32)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--json", help="also write the numbers to this file (bench/run_bench.sh: python_bench.json)")
    args = ap.parse_args()

    vol = fwvr.load(args.volume)
    r = fwvr.Renderer(vol, expected_views=args.views)
    size = args.size
    r.render(30, 40, size=size)  # warm: FFT plan and buffers of this size
    wall, frame = [], []
    for i in range(args.reps):
        t0 = time.perf_counter()
        r.render(30 + i, 40, size=size)
        wall.append((time.perf_counter() - t0) * 1e3)
        frame.append(r.timings["last_frame"]["total_ms"])
    over = [w - f for w, f in zip(wall, frame)]
    f_med, o_med = statistics.median(frame), statistics.median(over)

    views = np.column_stack([np.linspace(0, 180, args.views), np.linspace(0, 360, args.views)])
    out = np.empty((args.views, size, size), np.float32)
    r.render_many(views, size=size, out=out)  # warm
    py_rate, cpp_rate = [], []
    for _ in range(max(3, args.reps // 3)):
        t0 = time.perf_counter()
        r.render_many(views, size=size, out=out)
        py_rate.append(args.views / (time.perf_counter() - t0))
        cpp_rate.append(args.views / (r.timings["last_batch_ms"] / 1e3))
    py_med, cpp_med = statistics.median(py_rate), statistics.median(cpp_rate)
    print(f"volume {vol.source} {vol.shape}, plan {r.plan['interp']}, {r.device}, load {os.getloadavg()[0]:.1f}")
    print(f"REPORT python render {size}x{size}: C++ frame {f_med:.2f} ms, Python overhead {o_med * 1e3:.0f} us "
          f"({100 * o_med / f_med:.2f} % of the frame); render_many {args.views} views: Python {py_med:.1f} "
          f"views/s vs C++ batch {cpp_med:.1f} views/s ({100 * py_med / cpp_med:.1f} %); medians of {args.reps} / "
          f"{len(py_rate)} runs")
    if args.json:
        sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench"))
        from provenance import stamp

        result = {**stamp(), "device": str(r.device), "volume": vol.source, "shape": list(vol.shape),
                  "plan": r.plan["interp"], "size": size, "reps": args.reps, "views": args.views,
                  "frame_ms": f_med, "overhead_ms": o_med, "overhead_us": o_med * 1e3,
                  "python_views_per_s": py_med, "cpp_views_per_s": cpp_med}
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
