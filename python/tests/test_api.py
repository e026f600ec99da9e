"""The Python API: zero copy, conversions, errors by class, render_many in place, threads,
the progressive and stack renderers, plan and timings."""
import threading
import tracemalloc

import numpy as np
import pytest

import fwvr
from conftest import rel_l2


def test_float32_c_contiguous_volume_is_not_copied(shepp32):
    a = np.ascontiguousarray(shepp32.array, dtype=np.float32).copy()
    tracemalloc.start()  # NumPy reports its buffers to tracemalloc: a copy would show as ~128 KiB
    vol = fwvr.Volume(a, spacing=(1.0, 1.0, 1.0))
    r = fwvr.Renderer(vol)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert vol._data_address == a.ctypes.data  # the library reads the caller's buffer
    assert vol.array is a
    assert peak < a.nbytes / 4, peak
    # ... and renders the same as the library's own copy of the same values.
    assert np.array_equal(r.render(30, 40), fwvr.Renderer(shepp32).render(30, 40))


def test_other_dtypes_and_layouts_are_converted_once(shepp32):
    ref = shepp32.array
    for a in (ref.astype(np.float64), np.asfortranarray(ref), ref.astype(">f4"), ref[::1, ::1, ::1].copy(order="F")):
        vol = fwvr.Volume(a)
        assert vol._data_address != a.ctypes.data
        assert vol.array.dtype == np.float32 and vol.array.flags.c_contiguous
        assert np.array_equal(vol.array, ref)
    vol = fwvr.Volume(np.zeros((4, 5, 6), np.int16), spacing=2)
    assert vol.shape == (4, 5, 6) and vol.spacing == (2.0, 2.0, 2.0)


def test_bad_inputs_raise_the_right_class(shepp32):
    ok = np.zeros((8, 8, 8), np.float32)
    with pytest.raises(fwvr.UsageError, match="3-D"):
        fwvr.Volume(np.zeros((8, 8), np.float32))
    with pytest.raises(fwvr.UsageError, match="dtype"):
        fwvr.Volume(np.zeros((8, 8, 8), np.complex64))
    with pytest.raises(fwvr.UsageError, match="spacing"):
        fwvr.Volume(ok, spacing=(1.0, float("nan"), 1.0))
    with pytest.raises(fwvr.UsageError, match="spacing"):
        fwvr.Volume(ok, spacing=(1.0, 2.0))
    with pytest.raises(fwvr.DataError, match="NaN"):
        bad = ok.copy()
        bad[3, 2, 1] = np.nan
        fwvr.Volume(bad)
    with pytest.raises(fwvr.DataError):
        fwvr.load("/nonexistent/volume.nrrd")
    with pytest.raises(fwvr.UsageError):
        fwvr.Device("no such device name")
    r = fwvr.Renderer(shepp32)
    with pytest.raises(fwvr.UsageError, match="theta"):
        r.render(181, 0)
    with pytest.raises(fwvr.UsageError, match="size"):
        r.render(0, 0, size=0)
    with pytest.raises(fwvr.UsageError, match="pixel"):
        r.render(0, 0, pixel=-1.0)
    with pytest.raises(fwvr.UsageError, match="views"):
        r.render_many(np.zeros((3, 3)))
    with pytest.raises(fwvr.UsageError, match="out"):
        r.render_many([(0, 0)], out=np.zeros((1, 2, 2), np.float64))
    with pytest.raises(fwvr.UsageError, match="tol"):
        fwvr.Renderer(shepp32, tol=2.0)
    with pytest.raises(fwvr.UsageError):
        fwvr.Renderer(shepp32, kernel="cubic-ish")
    assert issubclass(fwvr.UsageError, ValueError) and issubclass(fwvr.DeviceError, fwvr.Error)


def test_interp_is_the_deprecated_spelling_of_kernel(shepp32):
    new = fwvr.Renderer(shepp32, kernel="keys", pad=0.25)
    with pytest.warns(DeprecationWarning, match="kernel="):
        old = fwvr.Renderer(shepp32, interp="keys", pad=0.25)
    assert old.plan["interp"] == new.plan["interp"] == "keys"
    assert np.array_equal(old.render(30, 40), new.render(30, 40))
    with pytest.raises(TypeError, match="kernel="):
        fwvr.Renderer(shepp32, kernel="keys", interp="keys")


def test_known_views_build_part_of_the_spectrum_and_serve_only_them(shepp32):
    whole = fwvr.Renderer(shepp32, kernel="es4", pad=0.25)
    known = fwvr.Renderer(shepp32, kernel="es4", pad=0.25, known_views=[(90, 0), (35, 120)], known_size=(40, 30))
    assert known.plan["bins_built"] < 0.5 and whole.plan["bins_built"] == 1.0
    for t, p in [(90, 0), (35, 120)]:
        # The same bins; a split plane FFT rounds differently (C++ test_known_views: rel L2 <= 1e-6).
        assert rel_l2(known.render(t, p, size=(40, 30)), whole.render(t, p, size=(40, 30))) <= 1e-6
    got = known.render(90, 0, size=(40, 30), isocenter=(2.0, -1.0, 0.5))  # the isocentre moves phases only
    assert rel_l2(got, whole.render(90, 0, size=(40, 30), isocenter=(2.0, -1.0, 0.5))) <= 1e-6
    with pytest.raises(fwvr.UsageError, match="known_views"):
        known.render(90, 1, size=(40, 30))
    with pytest.raises(fwvr.UsageError, match="known_views"):
        known.render(90, 0, size=(40, 30), pixel=0.8)  # another slice grid
    # A size within the same slice grid (M = 56 here, set by the diagonal) reads the same bins.
    assert rel_l2(known.render(90, 0), whole.render(90, 0)) <= 1e-6


def test_render_many_in_place_equals_render(shepp32):
    r = fwvr.Renderer(shepp32, expected_views=3)
    views = np.array([[0, 0], [45, 30], [170, 200]], np.float64)
    out = np.full((3, 20, 30), np.nan, np.float32)
    got = r.render_many(views, size=(30, 20), pixel=1.5, out=out)
    assert got is out
    for i, (t, p) in enumerate(views):
        assert np.array_equal(out[i], r.render(t, p, size=(30, 20), pixel=1.5))
    t = r.timings
    assert t["last_batch_views"] == 3 and t["last_batch_ms"] > 0 and "total_ms" in t["preprocess"]
    assert r.plan["meets"] and r.plan["interp"] in ("es4", "es6", "es8", "bspline3", "keys")


def test_two_threads_render_at_once(shepp32):
    # One renderer per thread on the shared default device, plus both threads on one renderer.
    views = [(10.0 * i, 17.0 * i) for i in range(6)]
    shared = fwvr.Renderer(shepp32)
    want = [shared.render(t, p) for t, p in views]
    results, errors = {}, []

    def work(name, renderer):
        try:
            results[name] = [renderer.render(t, p) for t, p in views for _ in range(2)][::2]
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=("own", fwvr.Renderer(shepp32))),
               threading.Thread(target=work, args=("shared1", shared)),
               threading.Thread(target=work, args=("shared2", shared))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    for name, images in results.items():
        for a, b in zip(images, want):
            assert np.array_equal(a, b), name


def test_progressive_levels_reach_the_fvr_image(shepp32):
    p = fwvr.Progressive(shepp32, levels=2)
    assert p.levels == 2
    levels = list(p.refine(60, 20))
    assert [k for k, _ in levels] == [2, 1, 0]
    # views=100: the spectrum planned as a Progressive plans it (fwvr::kInteractiveViews).
    exact = fwvr.Renderer(shepp32, expected_views=100).render(60, 20)
    errors = [rel_l2(img, exact) for _, img in levels]
    # Level 0 is the FVR image (measured 1.6e-7: float rounding of another slice grid size).
    assert errors[-1] <= 1e-5 and errors[0] > errors[1] > errors[-1]
    native = list(p.refine(60, 20, native=True))
    assert native[0][1].shape == tuple(-(-n // 4) for n in exact.shape)


def test_stack_precompute_save_load_render(shepp32, tmp_path):
    p = fwvr.Progressive(shepp32, levels=1)
    calls = []
    stack = fwvr.Stack.precompute(p, dtheta=30, dphi=30, progress=lambda d, n: calls.append((d, n)))
    assert calls and calls[-1][0] == calls[-1][1] == stack.info["nodes"]
    node_view = stack.render(60, 90)  # a grid node: the interpolation is the node itself
    ref = dict(p.refine(60, 90))[1]
    assert rel_l2(node_view, ref) <= 1e-6  # measured 0: the same coefficients, reconstructed alike
    stack.save(str(tmp_path / "s.fwvs"))
    again = fwvr.Stack.load(p, str(tmp_path / "s.fwvs"))
    assert np.array_equal(again.render(45, 100), stack.render(45, 100))
    with pytest.raises(fwvr.UsageError):
        fwvr.Stack.precompute(p, dtheta=7)
    other = fwvr.Progressive(fwvr.load("phantom:gaussians:32"), levels=1)
    with pytest.raises(fwvr.DataError):
        fwvr.Stack.load(other, str(tmp_path / "s.fwvs"))


def test_devices_and_device():
    devs = fwvr.devices()
    assert devs and {"index", "name", "platform", "type"} <= devs[0].keys()
    d = fwvr.Device(0)
    assert d.info["index"] == 0 and d.name == devs[0]["name"]
