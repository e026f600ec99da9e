"""Pipelines: fwvr under fork() and spawn, and pickled Volumes and Renderers.

Every child is waited for with a deadline (FORK_DEADLINE_S), so a child that hangs fails the
test instead of hanging the suite; the pools are terminated on the way out."""
import multiprocessing as mp
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fwvr

FORK_DEADLINE_S = 10  # the acceptance bound: a forked child succeeds or errs within 10 s
SPAWN_DEADLINE_S = 120  # a spawned child imports numpy and fwvr and builds its renderer first
VIEWS = [(0.0, 0.0), (37.5, 121.0), (90.0, 90.0), (180.0, 10.0)]


def _render_views(renderer):
    return np.stack([renderer.render(t, p) for t, p in VIEWS])


def _render_in_child(renderer):
    """Runs in a worker: renders VIEWS with the renderer it was sent (or inherited)."""
    return _render_views(renderer)


_INHERITED = {}  # what a forked worker inherits instead of receiving it pickled


def _error_in_child():
    """Runs in a forked worker: the inherited renderer's error (class name, message), or None."""
    try:
        _INHERITED["renderer"].render(30, 40)
    except fwvr.Error as e:
        return type(e).__name__, str(e)
    return None


def _cpu_work_in_child(array):
    """CPU-only fwvr work in a forked worker (the library's OpenMP loops): a mapped copy's sum."""
    v = fwvr.Volume(array, values="hu")
    return float(np.asarray(v.array, np.float64).sum())


def test_volume_pickles_as_its_voxels_and_geometry(shepp32):
    a = np.random.default_rng(3).normal(-600, 400, (9, 10, 11)).astype(np.float32)
    direction = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], np.float64)
    v = fwvr.Volume(a, spacing=(0.5, 0.75, 2.0), origin=(1, -2, 3), direction=direction)
    w = pickle.loads(pickle.dumps(v))
    assert np.array_equal(w.array, v.array) and w.shape == v.shape
    assert w.spacing == v.spacing and w.has_transform
    assert np.array_equal(w.origin, v.origin) and np.array_equal(w.direction, v.direction)
    assert (w.value_map, w.value_rule, w.source) == (v.value_map, v.value_rule, v.source)
    assert v.value_map == "hu"  # the receiver gets the mapped values, not the mapping again
    f = pickle.loads(pickle.dumps(shepp32))
    assert f.source == shepp32.source and np.array_equal(f.array, shepp32.array)


def test_renderer_pickle_round_trip_is_bit_identical(shepp32):
    r = fwvr.Renderer(shepp32, tol=1e-4, expected_views=7)
    r2 = pickle.loads(pickle.dumps(r))
    assert r2.plan == r.plan
    assert np.array_equal(_render_views(r2), _render_views(r))
    # Settings that change the images of a volume cut by its box: a taper, a kernel and padding
    # given, int16 storage, crop. Each is part of the pickle (one left out changes the images).
    cut = np.random.default_rng(11).uniform(0.5, 1.5, (20, 24, 28)).astype(np.float32)
    cut[:, :, :3] = 0  # something to crop
    for settings in ({"taper": 3}, {"kernel": "bspline3", "pad": 0.5}, {"precision": "int16"}, {"crop": True}):
        a = fwvr.Renderer(fwvr.Volume(cut, spacing=(1, 1.2, 0.9)), **settings)
        b = pickle.loads(pickle.dumps(a))
        assert np.array_equal(_render_views(b), _render_views(a)), settings
        default = fwvr.Renderer(fwvr.Volume(cut, spacing=(1, 1.2, 0.9)))
        assert not np.array_equal(_render_views(default), _render_views(a)), settings  # the setting matters
    # Known views and a device given by selector travel too.
    k = fwvr.Renderer(shepp32, device=fwvr.Device(0), known_views=[(30, 40)], known_size=24)
    k2 = pickle.loads(pickle.dumps(k))
    assert np.array_equal(k2.render(30, 40, size=24), k.render(30, 40, size=24))
    with pytest.raises(fwvr.UsageError, match="known_views"):
        k2.render(31, 40, size=24)


def test_spawn_workers_receive_pickled_renderers(shepp32):
    r = fwvr.Renderer(shepp32)
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_render_in_child, (r,)).get(timeout=SPAWN_DEADLINE_S)
        pool.terminate()
    assert np.array_equal(got, _render_views(r))


def test_fork_after_opencl_use_errs_naming_spawn_within_the_deadline(shepp32):
    r = fwvr.Renderer(shepp32)
    r.render(1, 2)  # OpenCL initialised and used here
    _INHERITED["renderer"] = r
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_error_in_child).get(timeout=FORK_DEADLINE_S)
        # CPU-only work in a forked child runs (libgomp's thread pool did not survive the fork).
        a = np.linspace(-1000, 1000, 24 * 24 * 24, dtype=np.float32).reshape(24, 24, 24)
        total = pool.apply_async(_cpu_work_in_child, (a,)).get(timeout=FORK_DEADLINE_S)
        pool.terminate()
    _INHERITED.clear()
    assert got is not None, "the forked child rendered with its parent's OpenCL state"
    kind, message = got
    assert kind == "DeviceError"
    assert "fork" in message and "'spawn'" in message, message
    assert total == pytest.approx(_cpu_work_in_child(a), rel=1e-12)


def _run_script(body, timeout=90):
    """Runs `body` in a fresh interpreter (a clean process to fork from); returns its stdout."""
    code = textwrap.dedent(body)
    env = dict(os.environ, FWVR_FFTW_PLANNER="estimate")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=env)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_fork_after_cpu_only_use_renders_in_the_child():
    # The parent used the library's OpenMP loops (phantom, plan) but no OpenCL: the child opens
    # OpenCL itself and renders what the parent renders afterwards, bit for bit.
    out = _run_script(f"""
        import multiprocessing as mp, numpy as np, fwvr
        vol = fwvr.load("phantom:shepp-logan:32")
        big = fwvr.Volume(np.linspace(-1000, 1000, 64**3, dtype=np.float32).reshape(64, 64, 64))
        def child(v):
            return fwvr.Renderer(v).render(30, 40)
        with mp.get_context("fork").Pool(1) as pool:
            img = pool.apply_async(child, (vol,)).get(timeout={FORK_DEADLINE_S})
            pool.terminate()
        assert np.array_equal(img, fwvr.Renderer(vol).render(30, 40))
        print("ok")
    """)
    assert out.strip() == "ok"


def test_fork_after_devices_errs_and_a_bare_child_exits():
    out = _run_script(f"""
        import multiprocessing as mp, os, time, fwvr
        fwvr.devices()
        def child():
            try:
                fwvr.Device()
            except fwvr.DeviceError as e:
                return "DeviceError: " + str(e)
            return "opened"
        with mp.get_context("fork").Pool(1) as pool:
            print(pool.apply_async(child).get(timeout={FORK_DEADLINE_S}))
            pool.terminate()
        pid = os.fork()  # a child that only exits (interpreter shutdown with inherited state)
        if pid == 0:
            raise SystemExit(0)
        t = time.time()
        while time.time() - t < {FORK_DEADLINE_S}:
            if os.waitpid(pid, os.WNOHANG)[0]:
                print("exited")
                break
            time.sleep(0.05)
        else:
            os.kill(pid, 9)
            print("hung")
    """)
    lines = out.split("\n")
    assert lines[0].startswith("DeviceError: Device: this process was forked"), out
    assert "'spawn'" in lines[0]
    assert lines[1] == "exited", out


class _Views:
    """A map-style data set of DRRs, as a pipeline writes one (torch's Dataset protocol)."""

    def __init__(self, renderer):
        self.renderer = renderer

    def __len__(self):
        return len(VIEWS)

    def __getitem__(self, i):
        return self.renderer.render(*VIEWS[i])


def test_torch_dataloader_with_two_workers(shepp32):
    torch = pytest.importorskip("torch")
    from torch.utils.data import DataLoader

    r = fwvr.Renderer(shepp32)
    want = _render_views(r)
    # spawn: the workers receive the pickled renderer and render the same bits.
    loader = DataLoader(_Views(r), batch_size=1, num_workers=2, multiprocessing_context="spawn", timeout=120)
    got = np.concatenate([b.numpy() for b in loader])
    assert np.array_equal(got, want)
    # The default start method (fork on Linux) after OpenCL use: each worker's error, not a hang.
    loader = DataLoader(_Views(r), batch_size=1, num_workers=2, timeout=FORK_DEADLINE_S)
    with pytest.raises(Exception, match="spawn"):
        list(loader)
    del torch


def test_torch_dataloader_default_start_method_with_renderers_made_in_the_workers():
    pytest.importorskip("torch")
    # The pattern that works under fork: the parent holds the Volume, and each worker builds its
    # own Renderer on first use (the parent touches no OpenCL before the workers start).
    out = _run_script(f"""
        import numpy as np, fwvr
        from torch.utils.data import DataLoader
        VIEWS = {VIEWS!r}
        class Views:
            def __init__(self, volume):
                self.volume, self.renderer = volume, None
            def __len__(self):
                return len(VIEWS)
            def __getitem__(self, i):
                if self.renderer is None:
                    self.renderer = fwvr.Renderer(self.volume)
                return self.renderer.render(*VIEWS[i])
        data = Views(fwvr.load("phantom:shepp-logan:32"))
        loader = DataLoader(data, batch_size=1, num_workers=2, timeout={FORK_DEADLINE_S})
        assert loader.multiprocessing_context is None  # the default start method: fork on Linux
        got = np.concatenate([b.numpy() for b in loader])
        want = np.stack([data[i] for i in range(len(VIEWS))])  # the parent's own renderer, after
        assert np.array_equal(got, want)
        print("ok")
    """, timeout=180)
    assert out.strip() == "ok"
