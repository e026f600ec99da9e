#!/usr/bin/python3
"""`fwvr view` in a real browser (headless Chromium), on a small phantom with a coarse stack:
  - the transport's safety: only / is served, a foreign Origin is refused, an oversized, malformed or
    unmasked WebSocket frame closes that connection only (the server keeps serving);
  - a drag shows frames interpolated from the stack, and after it levels M..0 arrive in order; behind a
    slow link (--latency 100) pointer moves are merged (dropped), not queued, and a burst of requests
    is answered by the newest only;
  - the canvas read back equals `fwvr render --method fwvr --level 0` of the final view windowed the
    same way, within the display quantisation: the page maps v -> (v - lo)·255/(hi - lo) and the
    canvas rounds to 8 bits, so an exact float image gives 0 grey levels of difference and any
    float32 difference below 1/255 of the window can flip one rounding: |Δ| <= 1 grey level;
  - 16-bit frames decode to within half a quantisation step ((max - min)/65535/2) of the float image;
  - a screenshot: ARTIFACTS/viewer.png.
Usage: test_viewer.py FWVR_CLI ARTIFACT_DIR. Exit 77 (skipped) without Chromium or Selenium."""
import base64
import os
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from viewer_support import drag, open_browser, require_browser, skip, start_viewer, wait_for  # noqa: E402

try:
    import numpy as np
except ImportError:
    skip("python3-numpy is not installed")

CLI, ARTIFACTS = sys.argv[1], sys.argv[2]
VOLUME, SETTINGS = "phantom:shepp-logan:64", ["--levels", "2"]


def http(port, request):
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(request.encode())
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
        return data.decode(errors="replace")


def ws_open(port, origin):
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    request = ("GET /ws HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\nOrigin: %s\r\n\r\n" % (port, key, origin))
    s.sendall(request.encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(1)
        if not chunk:
            break
        head += chunk
    return s, head.decode(errors="replace")


def ws_frame(payload, opcode=1, masked=True):
    n = len(payload)
    head = bytes([0x80 | opcode])
    m = 0x80 if masked else 0
    head += bytes([m | n]) if n < 126 else bytes([m | 126]) + n.to_bytes(2, "big") if n < 65536 else \
        bytes([m | 127]) + n.to_bytes(8, "big")
    if not masked:
        return head + payload
    key = os.urandom(4)
    return head + key + bytes(b ^ key[i % 4] for i, b in enumerate(payload))


def split_frame(buf):
    """(opcode, payload, rest) of the first whole unmasked server frame in buf, or None if incomplete."""
    if len(buf) < 2:
        return None
    op, n, at = buf[0] & 15, buf[1] & 127, 2
    if n == 126:
        n, at = int.from_bytes(buf[2:4], "big"), 4
    elif n == 127:
        n, at = int.from_bytes(buf[2:10], "big"), 10
    if len(buf) < at + n:
        return None
    return op, buf[at:at + n], buf[at + n:]


def close_code(s):
    """Reads server frames until a close frame (returns its code) or EOF (None)."""
    buf = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                return None
            buf += chunk
            while (frame := split_frame(buf)) is not None:
                op, body, buf = frame
                if op == 8:
                    return int.from_bytes(body[:2], "big") if len(body) >= 2 else 0
    except (ConnectionResetError, socket.timeout):
        return None


def read_frames(s, until):
    """Binary server frames as (id, kind, level) until `until` holds for one (the hello text is skipped)."""
    buf, out = b"", []
    while True:
        chunk = s.recv(1 << 20)
        assert chunk, "connection closed after %s" % out
        buf += chunk
        while (frame := split_frame(buf)) is not None:
            op, body, buf = frame
            if op == 2:
                out.append((int.from_bytes(body[4:8], "little"), body[8], body[9]))
                if until(out[-1]):
                    return out


def check_transport(port):
    assert " 200 " in http(port, "GET / HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % port).split("\r\n")[0]
    for target in ["/../../etc/passwd", "/etc/passwd", "/index.html/.."]:
        status = http(port, "GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % (target, port)).split("\r\n")[0]
        assert " 404 " in status, (target, status)
    status = http(port, "GET / HTTP/1.1\r\nHost: evil.example:%d\r\n\r\n" % port).split("\r\n")[0]
    assert " 421 " in status, status  # DNS rebinding: a Host that is not this server's
    s, head = ws_open(port, "http://evil.example")
    assert " 403 " in head.split("\r\n")[0], head
    s.close()
    own = "http://127.0.0.1:%d" % port
    cases = [(ws_frame(b"x" * 8192), 1009),                  # over the 4096-byte message limit
             (ws_frame(b'{"id":1,"theta":400}'), 1008),      # a request out of range
             (ws_frame(b"not json"), 1008),
             (ws_frame(b'{"id":1,"theta":1,"phi":1}', masked=False), 1002),  # clients must mask
             (ws_frame(b"\x00\x01", opcode=2), 1007)]         # binary: requests are text
    for frame, want in cases:
        s, head = ws_open(port, own)
        assert " 101 " in head.split("\r\n")[0], head
        s.sendall(frame)
        got = close_code(s)
        s.close()
        assert got == want, (frame[:16], got, want)
    # Requests that arrive together: the older ones are dropped or cut short, the newest is answered in full.
    s, head = ws_open(port, own)
    req = '{"id":%d,"theta":%g,"phi":%g,"moving":%s}'
    burst = [req % (1, 90, 0, "false")] + [req % (i, 90, 3 * i, "true") for i in range(2, 30)] + \
        [req % (30, 45, 10, "false")]
    s.sendall(b"".join(ws_frame(m.encode()) for m in burst))
    frames = read_frames(s, until=lambda f: f[0] == 30 and f[2] == 0)
    s.close()
    # With --latency 100 the first frame is still waiting when the rest arrive: all but the newest merge.
    assert len(frames) <= 5, frames
    assert [f[2] for f in frames if f[0] == 30] == [2, 1, 0], frames
    print("burst of %d requests: %d frames (ids %s)" % (len(burst), len(frames), sorted({f[0] for f in frames})))
    # ... and each closed only its own connection.
    assert " 200 " in http(port, "GET / HTTP/1.1\r\nHost: localhost:%d\r\n\r\n" % port).split("\r\n")[0]
    print("transport: page only, foreign Origin/Host refused, %d bad frames each closed their connection" % len(cases))


def check_usage_errors():
    """Bad flags: exit 2 with one line naming the flag, before (or instead of) serving."""
    for args, flag in [(["--port", "70000"], "--port"), (["--bind", "999.1.1.1", "--port", "0"], "--bind"),
                       (["--view-interp", "nope", "--port", "0"], "nope")]:
        r = subprocess.run([CLI, "view", "phantom:shepp-logan:16", "--no-stack", *args], capture_output=True,
                           text=True, timeout=120)
        err = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(err) == 1 and flag in err[0], (args, r.returncode, r.stderr)


def main():
    require_browser()
    os.makedirs(ARTIFACTS, exist_ok=True)
    t0 = time.time()
    check_usage_errors()
    # --latency 100: every frame waits 100 ms (a slow link), so pointer moves outpace frames.
    proc, url, _ = start_viewer(CLI, [VOLUME, "--dtheta", "30", "--dphi", "30", "--latency", "100", *SETTINGS])
    try:
        port = int(url.rsplit(":", 1)[1].strip("/"))
        check_transport(port)
        drv = open_browser(url)
        try:
            run_browser(drv)
        finally:
            drv.quit()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    print("browser test passed in %.1f s" % (time.time() - t0))


def reference_render(theta, phi, path, *extra):
    """`fwvr render` of level 0 at (theta, phi) with the viewer's settings, as float64. --plan-views 100:
    the spectrum planned as fwvr view plans it (fwvr::kInteractiveViews)."""
    subprocess.run([CLI, "render", VOLUME, *SETTINGS, "--plan-views", "100", "--method", "fwvr", "--level", "0",
                    "--theta", repr(theta), "--phi", repr(phi), *extra, "-o", path],
                   check=True, stdout=subprocess.DEVNULL)
    return np.load(path).astype(np.float64)


def check_merging(drv, M):
    """Pointer moves while a moving request is in flight are merged, never queued. 20 moves
    dispatched in one script (one JavaScript task: no frame can arrive in between) from rest:
    the first sends a request, the second waits as the pending one, the other 18 are merged
    into it, whatever the scheduling; the release then sends the rest request at once."""
    got = drv.execute_script("""
        const S = window.fwvr.S, canvas = document.getElementById("view");
        if (S.moveInFlight) return null;
        const r = canvas.getBoundingClientRect(), x = r.left + r.width / 2, y = r.top + r.height / 2;
        const before = { dropped: S.dropped, id: S.id };
        S.dragging = true; S.lastX = x; S.lastY = y;
        for (let i = 1; i <= 20; i++)
          canvas.dispatchEvent(new PointerEvent("pointermove", { clientX: x + 2 * i, clientY: y + i, bubbles: true }));
        const during = { dropped: S.dropped - before.dropped, sent: S.id - before.id, pending: S.movePending !== null };
        canvas.dispatchEvent(new PointerEvent("pointerup", { clientX: x + 40, clientY: y + 20, bubbles: true }));
        return { during, sent_after_release: S.id - before.id, rest: S.restId };""")
    assert got is not None, "a moving request was still in flight at rest"
    print("burst of 20 pointer moves in one task: %s" % got)
    assert got["during"] == {"dropped": 18, "sent": 1, "pending": True}, got
    assert got["sent_after_release"] == 2, got
    rest = got["rest"]
    wait_for(drv, "window.fwvr.log.some(f => f.id === %d && f.kind === 1 && f.level === 0)" % rest)
    levels = [f["level"] for f in drv.execute_script("return window.fwvr.log") if f["id"] == rest]
    assert levels == list(range(M, -1, -1)), levels


def run_browser(drv):
    M = wait_for(drv, "window.fwvr.S.hello && window.fwvr.S.hello.levels")
    wait_for(drv, "window.fwvr.log.some(f => f.kind === 1 && f.level === 0)")  # the first view, refined
    check_merging(drv, M)
    drv.execute_script("window.fwvr.log.length = 0")
    drag(drv, steps=40, dx=3, dy=2)
    rest = wait_for(drv, "window.fwvr.S.dragging === false && window.fwvr.S.restId")
    wait_for(drv, "window.fwvr.log.some(f => f.id === %d && f.kind === 1 && f.level === 0)" % rest)
    log = drv.execute_script("return window.fwvr.log")
    moving = [f for f in log if f["kind"] == 0 and f["id"] < rest]
    levels = [f["level"] for f in log if f["id"] == rest]
    print("drag: %d interpolated frames drawn (sizes %s), then levels %s" %
          (len(moving), sorted({(f["w"], f["h"]) for f in moving}), levels))
    dropped = drv.execute_script("return window.fwvr.S.dropped")
    print("drag behind a 100 ms link: 40 pointer moves, %d frames, %d moves merged into later ones" %
          (len(moving), dropped))
    # How many moves the drag merged depends on how the browser and the server were scheduled:
    # only that it drew interpolated frames is asserted here; merging is checked below.
    assert len(moving) >= 1, log
    assert all(f["source"] == 1 and f["level"] == M for f in moving), moving  # Algorithm 3, C^M
    assert levels == list(range(M, -1, -1)), levels
    theta, phi = drv.execute_script("return [window.fwvr.S.theta, window.fwvr.S.phi]")
    assert theta != 90 or phi != 0, "the drag did not rotate the view"

    with tempfile.TemporaryDirectory() as tmp:
        ref_path = os.path.join(tmp, "ref.npy")
        ref = reference_render(theta, phi, ref_path)
    img = np.array(drv.execute_script("return Array.from(window.fwvr.S.img.data)")).reshape(ref.shape)
    peak = np.abs(ref).max()
    print("level 0 float image vs fwvr render: max |diff| / peak = %.2e" % (np.abs(img - ref).max() / peak))
    assert np.abs(img - ref).max() <= 1e-5 * peak

    lo, hi = float(ref.min()), float(ref.max())
    drv.execute_script("window.fwvr.setWindow(arguments[0], arguments[1])", repr(lo), repr(hi))
    g = drv.execute_script("return window.fwvr.grey()")
    grey = np.array(g["g"], dtype=np.int64).reshape(g["h"], g["w"])
    want = np.rint(np.clip((ref - lo) * (255.0 / (hi - lo)), 0, 255)).astype(np.int64)
    diff = np.abs(grey - want)
    print("canvas vs fwvr render windowed [%g, %g]: max %d grey levels, %d of %d pixels differ" %
          (lo, hi, diff.max(), np.count_nonzero(diff), diff.size))
    assert grey.shape == ref.shape and diff.max() <= 1
    drv.save_screenshot(os.path.join(ARTIFACTS, "viewer.png"))

    # 16-bit frames: the same view again, decoded on the page.
    drv.find_element("id", "u16").click()
    rest16 = drv.execute_script("return window.fwvr.S.restId")
    wait_for(drv, "window.fwvr.log.some(f => f.id === %d && f.level === 0)" % rest16)
    img16 = np.array(drv.execute_script("return Array.from(window.fwvr.S.img.data)")).reshape(ref.shape)
    step = (ref.max() - ref.min()) / 65535
    print("16-bit frame: max |diff| = %.3g steps of %.3g" % (np.abs(img16 - ref).max() / step, step))
    assert np.abs(img16 - ref).max() <= 0.5 * step * (1 + 1e-3) + 1e-6 * peak

    # The wheel zooms: a smaller pixel, W x H kept, equal to fwvr render at that pixel size.
    drv.find_element("id", "u16").click()
    drv.execute_script("document.getElementById('view').dispatchEvent("
                       "new WheelEvent('wheel', {deltaY: -100, cancelable: true}))")
    zoom = drv.execute_script("return window.fwvr.S.restId")
    wait_for(drv, "window.fwvr.log.some(f => f.id === %d && f.level === 0)" % zoom)
    pixel = drv.execute_script("return window.fwvr.S.pixel")
    assert pixel < drv.execute_script("return window.fwvr.S.hello.pixel")
    with tempfile.TemporaryDirectory() as tmp:
        zpath = os.path.join(tmp, "zoom.npy")
        zref = reference_render(theta, phi, zpath, "--pixel", repr(pixel),
                                "--size", "%dx%d" % (ref.shape[1], ref.shape[0]))
    zimg = np.array(drv.execute_script("return Array.from(window.fwvr.S.img.data)")).reshape(zref.shape)
    print("zoom to pixel %.4g: max |diff| / peak = %.2e" % (pixel, np.abs(zimg - zref).max() / np.abs(zref).max()))
    assert np.abs(zimg - zref).max() <= 1e-5 * np.abs(zref).max()


if __name__ == "__main__":
    main()
