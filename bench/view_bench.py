#!/usr/bin/python3
"""fwvr view in headless Chromium on loopback: pointer-event-to-frame-drawn latency (median, p95) and
frames per second while dragging, and the time from the release to the first refined level (C^M at
rest) and to level 0. Usage: view_bench.py FWVR_CLI VOLUME [fwvr view options...] (e.g. the CThead
with --dtheta 10 --dphi 10). Prints one JSON object
(FWVR_VIEW_SCREENSHOT=PATH: also a screenshot). Times are the page's performance.now():
event.timeStamp of the pointermove whose angles a frame shows -> after its putImageData."""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "browser"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from provenance import stamp  # noqa: E402
from viewer_support import drag, open_browser, start_viewer, wait_for  # noqa: E402


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def main():
    cli, args = sys.argv[1], sys.argv[2:]
    t0 = time.time()
    proc, url, _ = start_viewer(cli, args, timeout=900)
    startup = time.time() - t0
    drv = open_browser(url)
    try:
        wait_for(drv, "window.fwvr.log.some(f => f.kind === 1 && f.level === 0)", timeout=120)
        runs = []
        # A mouse-like drag (60 moves, 16 ms each), then one of 240 moves as fast as WebDriver sends
        # them, which offers more moves than frames can be made: the page merges (drops) the rest.
        for steps, step_ms in [(60, 16), (60, 16), (240, 1), (240, 1)]:
            drv.execute_script("window.fwvr.log.length = 0; window.fwvr.S.dropped = 0")
            drag(drv, steps=steps, dx=1, dy=0, step_ms=step_ms)
            rest = wait_for(drv, "!window.fwvr.S.dragging && window.fwvr.S.restId")
            wait_for(drv, "window.fwvr.log.some(f => f.id === %d && f.level === 0)" % rest, timeout=120)
            log = drv.execute_script("return window.fwvr.log")
            merged = drv.execute_script("return window.fwvr.S.dropped")
            moving = [f for f in log if f["kind"] == 0 and f["id"] < rest]
            refine = [f for f in log if f["id"] == rest]
            span = (moving[-1]["tDraw"] - moving[0]["tDraw"]) / 1000 if len(moving) > 1 else 0
            runs.append({"moves": steps, "step_ms": step_ms, "frames": len(moving), "merged_moves": merged,
                         "size": [moving[0]["w"], moving[0]["h"]] if moving else None,
                         "fps": (len(moving) - 1) / span if span else 0,
                         "latency_ms": [f["tDraw"] - f["tEvent"] for f in moving],
                         "server_ms": [f["serverMs"] for f in moving],
                         "first_level_ms": refine[0]["tDraw"] - refine[0]["tEvent"],
                         "first_level": refine[0]["level"],
                         "level0_ms": refine[-1]["tDraw"] - refine[-1]["tEvent"],
                         "refine_server_ms": [f["serverMs"] for f in refine],
                         "refine_kib": [f["bytes"] / 1024 for f in refine]})
        lat = [x for r in runs[:2] for x in r["latency_ms"]]
        out = {**stamp(), "volume": args[0], "args": args[1:], "startup_s": startup, "load": os.getloadavg(),
               "latency_ms": {"median": statistics.median(lat), "p95": pct(lat, 0.95), "n": len(lat)},
               "frame_size": runs[0]["size"], "first_refined_level": runs[0]["first_level"],
               "moving_server_ms_median": statistics.median(x for r in runs for x in r["server_ms"]),
               "refine_server_ms": runs[-1]["refine_server_ms"], "refine_kib": runs[-1]["refine_kib"]}
        for k in ["moves", "step_ms", "frames", "merged_moves", "fps", "first_level_ms", "level0_ms"]:
            out[k] = [round(r[k], 1) for r in runs]
        out["latency_fast_ms"] = {"median": statistics.median(x for r in runs[2:] for x in r["latency_ms"])}
        print(json.dumps(out, indent=1))
        if os.environ.get("FWVR_VIEW_SCREENSHOT"):  # docs/images/viewer.png: the last view at rest
            drv.save_screenshot(os.environ["FWVR_VIEW_SCREENSHOT"])
    finally:
        drv.quit()
        proc.terminate()
        proc.wait(timeout=20)


if __name__ == "__main__":
    main()
