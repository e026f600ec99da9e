"""The Python API under hostile use: wrong argument types raise TypeError (not RuntimeError:
std::bad_cast), a malformed DICOM series is fwvr.DataError (the interpreter lives on), an
output over a FIFO is refused, a progress callback that re-enters its own Progressive raises
instead of deadlocking, and Ctrl-C interrupts a long render_many between views."""
import os
import struct
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fwvr


def test_wrong_types_are_type_errors(shepp32):
    with pytest.raises(TypeError, match="spacing"):
        fwvr.Volume(np.ones((4, 4, 4), np.float32), spacing="abc")
    with pytest.raises(TypeError, match="origin"):
        fwvr.Volume(np.ones((4, 4, 4), np.float32), origin="xyz")
    with pytest.raises(TypeError, match="spacing"):
        fwvr.Volume(np.ones((4, 4, 4), np.float32), spacing=(1, "b", 1))
    r = fwvr.Renderer(shepp32)
    with pytest.raises(TypeError, match="theta"):
        r.render("a", 0)
    with pytest.raises(TypeError, match="phi"):
        r.render(0, [1])
    with pytest.raises(TypeError, match="pixel"):
        r.render(0, 0, pixel="x")
    with pytest.raises(TypeError, match="isocenter"):
        r.render(0, 0, isocenter="abc")


def _element(group, elem, vr, value):
    if len(value) % 2:
        value += b"\0" if vr in ("UI", "OB") else b" "
    head = struct.pack("<HH", group, elem) + vr.encode()
    if vr in ("OB", "OW", "SQ", "UN", "UT"):
        return head + b"\0\0" + struct.pack("<I", len(value)) + value
    return head + struct.pack("<H", len(value)) + value


def _ct_slice(z, bits_allocated=16):
    """One 8x8 CT slice, explicit VR little endian (as tests/dicom_bytes.hpp writes them)."""
    meta = (_element(2, 1, "OB", b"\0\1") + _element(2, 2, "UI", b"1.2.840.10008.5.1.4.1.1.2") +
            _element(2, 3, "UI", b"1.2.3.%d" % z) + _element(2, 0x10, "UI", b"1.2.840.10008.1.2.1"))
    us = lambda v: struct.pack("<H", v)  # noqa: E731
    body = (_element(8, 0x60, "CS", b"CT") + _element(0x20, 0xE, "UI", b"1.2.3.4") +
            _element(0x20, 0x32, "DS", b"0\\0\\%d" % z) + _element(0x20, 0x37, "DS", b"1\\0\\0\\0\\1\\0") +
            _element(0x28, 2, "US", us(1)) + _element(0x28, 4, "CS", b"MONOCHROME2") +
            _element(0x28, 0x10, "US", us(8)) + _element(0x28, 0x11, "US", us(8)) +
            _element(0x28, 0x30, "DS", b"1\\1") + _element(0x28, 0x100, "US", us(bits_allocated)) +
            _element(0x28, 0x101, "US", us(16)) + _element(0x28, 0x102, "US", us(15)) +
            _element(0x28, 0x103, "US", us(0)) + _element(0x7FE0, 0x10, "OW", bytes(128)))
    return b"\0" * 128 + b"DICM" + _element(2, 0, "UL", struct.pack("<I", len(meta))) + meta + body


def _series(d, bad=None):
    d.mkdir()
    for z in range(3):
        data = _ct_slice(z)
        if z == 1 and bad:
            data = bad(data)
        (d / ("slice%03d.dcm" % z)).write_bytes(data)
    return str(d)


@pytest.mark.skipif(not os.path.exists("/usr/include/gdcm-3.0"), reason="built without GDCM")
def test_malformed_dicom_is_a_data_error(tmp_path):
    good = fwvr.load(_series(tmp_path / "good"))
    assert good.shape == (3, 8, 8)
    cases = {
        "bits12": (lambda b: _ct_slice(1, bits_allocated=12), "BitsAllocated"),
        "cut": (lambda b: b[:300], "truncated"),
        # the pixel data element (12-byte header, 128 bytes) claiming 0xFFFFFFF0 bytes
        "huge": (lambda b: b[:-140] + struct.pack("<HH", 0x7FE0, 0x10) + b"OW\0\0" + struct.pack("<I", 0xFFFFFFF0) +
                 bytes(128), "claims 4294967280 bytes"),
    }
    for name, (bad, says) in cases.items():
        with pytest.raises(fwvr.DataError, match=says) as e:
            fwvr.load(_series(tmp_path / name, bad))
        assert "slice001.dcm" in str(e.value)
    assert fwvr.load(str(tmp_path / "good")).shape == (3, 8, 8)  # still alive, still reading


def test_save_over_a_fifo_is_refused(tmp_path, shepp32):
    p = fwvr.Progressive(shepp32, levels=1)
    stack = fwvr.Stack.precompute(p, dtheta=45, dphi=90, size=16)
    fifo = tmp_path / "out.fwvs"
    os.mkfifo(fifo)
    with pytest.raises(fwvr.UsageError, match="a FIFO"):
        stack.save(str(fifo))
    assert os.path.exists(fifo) and not os.path.isfile(fifo)
    assert [f for f in os.listdir(tmp_path) if ".tmp-" in f] == []


def _run(code, timeout):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_reentering_from_a_progress_callback_raises():
    # In a child with a timeout: the deadlock this guards against would hang the test run.
    r = _run("""
        import fwvr
        p = fwvr.Progressive(fwvr.load("phantom:shepp-logan:32"), levels=1)
        def progress(done, total):
            p.start(30, 40)  # the same Progressive, from inside its own precompute
        try:
            fwvr.Stack.precompute(p, dtheta=45, dphi=90, size=16, progress=progress)
        except fwvr.UsageError as e:
            print("refused:", e)
        p.start(30, 40)  # usable again afterwards
        print("image", p.image(0).shape)
        """, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "refused:" in r.stdout and "own calls" in r.stdout
    assert "image (" in r.stdout


def test_ctrl_c_interrupts_render_many_between_views():
    r = _run("""
        import os, signal, threading, time
        import numpy as np
        import fwvr
        r = fwvr.Renderer(fwvr.load("phantom:shepp-logan:32"))
        views = np.stack([np.arange(20000) % 180, (7 * np.arange(20000)) % 360], axis=1).astype(float)
        sent = []
        def interrupt():
            time.sleep(1.0)
            sent.append(time.monotonic())
            os.kill(os.getpid(), signal.SIGINT)
        threading.Thread(target=interrupt, daemon=True).start()
        t0 = time.monotonic()
        try:
            r.render_many(views, size=32)
            print("finished", time.monotonic() - t0)
        except KeyboardInterrupt:
            print("interrupted after %.3f s" % (time.monotonic() - sent[0]))
        """, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "interrupted after" in r.stdout, r.stdout
    assert float(r.stdout.split("interrupted after ")[1].split()[0]) < 2.0
