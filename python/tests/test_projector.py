"""fwvr.Projector: forward equals the renderer's images, adjoint is forward's exact transpose.

The inner-product identity <P x, y> = <x, P^T y> is checked for random x, y, relative to
|P x|·|y|; both sides are float32 sums in different orders, a few 1e-8 here, so the bound 1e-5
(what reconstruction needs) leaves room for rounding while any wrong tap, phase or copy in the
adjoint is off by 1e-3 or more (tests/test_projector.cpp shows mutants).
"""
import numpy as np
import pytest

import fwvr

VIEWS = [(37, 123), (90, 0), (90, 90), (0, 0), (61, 300)]


def identity_error(p, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, p.shape).astype(np.float32)
    y = rng.uniform(-1, 1, p.image_shape).astype(np.float32)
    px = p.forward(x)
    pty = p.adjoint(y)
    lhs = float(np.dot(px.ravel().astype(np.float64), y.ravel()))
    rhs = float(np.dot(x.ravel().astype(np.float64), pty.ravel()))
    return abs(lhs - rhs) / (np.linalg.norm(px) * np.linalg.norm(y))


@pytest.mark.parametrize("kernel", ["trilinear", "es6"])
def test_adjoint_is_the_transpose(kernel):
    p = fwvr.Projector((10, 11, 12), spacing=(1.0, 0.8, 1.3), views=VIEWS, size=(21, 17), pixel=0.9, kernel=kernel,
                       pad=0.3)
    assert p.image_shape == (len(VIEWS), 17, 21)
    assert identity_error(p) <= 1e-5


def test_adjoint_in_world_geometry():
    c, s = np.cos(0.3), np.sin(0.3)
    direction = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    p = fwvr.Projector((9, 14, 16), spacing=0.7, views=VIEWS, origin=(-20, 12, 40), direction=direction, tol=1e-3)
    assert identity_error(p, seed=5) <= 1e-5


def test_forward_equals_render_many():
    vol = np.zeros((20, 22, 24), np.float32)
    vol[5:15, 6:16, 4:20] = 1.0
    vol[8:10, 9:12, 10:13] = 3.0
    p = fwvr.Projector(vol.shape, spacing=(1.0, 1.1, 0.9), views=VIEWS, size=30, pixel=1.0, kernel="es4", pad=0.2)
    r = fwvr.Renderer(fwvr.Volume(vol, spacing=(1.0, 1.1, 0.9)), kernel="es4", pad=0.2)
    expected = r.render_many(VIEWS, size=30, pixel=1.0)
    got = p.forward(vol)
    assert np.array_equal(got, expected)
    # A second volume through the same plan: the spectrum is rebuilt in place.
    vol2 = vol[::-1].copy()
    r2 = fwvr.Renderer(fwvr.Volume(vol2, spacing=(1.0, 1.1, 0.9)), kernel="es4", pad=0.2)
    assert np.array_equal(p.forward(vol2), r2.render_many(VIEWS, size=30, pixel=1.0))


def test_bad_inputs_name_the_parameter():
    p = fwvr.Projector((8, 8, 8), views=VIEWS[:2], size=12)
    with pytest.raises(fwvr.UsageError, match=r"Projector.forward: x has shape \(8, 8, 9\)"):
        p.forward(np.zeros((8, 8, 9), np.float32))
    with pytest.raises(fwvr.UsageError, match=r"Projector.adjoint: y has shape"):
        p.adjoint(np.zeros((3, 12, 12), np.float32))
    with pytest.raises(fwvr.UsageError, match=r"dtype complex64"):
        p.forward(np.zeros((8, 8, 8), np.complex64))
    with pytest.raises(fwvr.UsageError, match=r"out must be a writable C-contiguous float32"):
        p.forward(np.zeros((8, 8, 8), np.float32), out=np.zeros((2, 12, 12), np.float64))
    with pytest.raises(fwvr.UsageError, match=r"views must be \(theta, phi\) pairs"):
        fwvr.Projector((8, 8, 8), views=[1, 2, 3])
    with pytest.raises(fwvr.UsageError, match=r"shape must be three sizes"):
        fwvr.Projector((8, 8), views=VIEWS)
    # Strided and float64 input is converted (a copy), and gives the same images.
    x = np.random.default_rng(0).uniform(size=(8, 8, 16)).astype(np.float64)[:, :, ::2]
    assert np.array_equal(p.forward(x), p.forward(np.ascontiguousarray(x, np.float32)))


def test_torch_tensors_in_and_out():
    torch = pytest.importorskip("torch")
    p = fwvr.Projector((8, 8, 8), views=VIEWS[:2], size=12)
    x = torch.rand(8, 8, 8)
    y = p.forward(x)
    assert isinstance(y, torch.Tensor) and tuple(y.shape) == (2, 12, 12)
    assert np.array_equal(y.numpy(), p.forward(x.numpy()))
    assert isinstance(p.adjoint(y), torch.Tensor)


def test_torch_autograd_gives_the_adjoint():
    torch = pytest.importorskip("torch")
    import fwvr.torch as ft

    p = fwvr.Projector((8, 9, 10), spacing=(1.0, 1.2, 0.9), views=VIEWS[:3], size=14)
    rng = np.random.default_rng(4)
    x = torch.tensor(rng.uniform(size=p.shape), dtype=torch.float32, requires_grad=True)
    w = torch.tensor(rng.uniform(-1, 1, size=p.image_shape), dtype=torch.float32)
    (ft.project(p, x) * w).sum().backward()
    assert np.array_equal(x.grad.numpy(), p.adjoint(w.numpy()))
    # A batch of two volumes, float64 in: float64 gradients, each the adjoint.
    xb = torch.tensor(rng.uniform(size=(2,) + p.shape), dtype=torch.float64, requires_grad=True)
    yb = ft.project(p, xb)
    assert tuple(yb.shape) == (2,) + p.image_shape and yb.dtype == torch.float64
    yb.sum().backward()
    ones = np.ones(p.image_shape, np.float32)
    assert np.allclose(xb.grad[1].numpy(), p.adjoint(ones), rtol=0, atol=1e-6)
    # backproject's gradient is the forward.
    y = torch.tensor(rng.uniform(size=p.image_shape), dtype=torch.float32, requires_grad=True)
    v = torch.tensor(rng.uniform(size=p.shape), dtype=torch.float32)
    (ft.backproject(p, y) * v).sum().backward()
    assert np.array_equal(y.grad.numpy(), p.forward(v.numpy()))
    with pytest.raises(fwvr.UsageError, match="shape"):
        ft.project(p, torch.zeros(8, 9))


def rotvec_matrix(w):
    angle = float(np.linalg.norm(w))
    if angle == 0:
        return np.eye(3)
    k = np.asarray(w, float) / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def view_rotation(theta, phi):
    t, p = np.radians(theta), np.radians(phi)
    d = np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    u = np.array([-np.sin(p), np.cos(p), 0.0])
    return np.stack([np.cross(u, d), u, d], axis=1)  # columns v, u, d


def test_pose_vjp_matches_central_differences():
    rng = np.random.default_rng(2)
    z, y, x = np.mgrid[0:20, 0:22, 0:24].astype(np.float32)
    # Smooth and ~0 (< 1e-6) on the box's faces: the shadow mask moves with the pose, and a
    # volume that is not 0 at its faces would make pixels step in and out of it.
    vol = np.exp(-((x - 11.5) ** 2 / 8 + (y - 11) ** 2 / 6 + (z - 9.5) ** 2 / 7)).astype(np.float32)
    vol += 0.5 * np.exp(-((x - 14) ** 2 + (y - 9) ** 2 + (z - 11) ** 2) / 4).astype(np.float32)
    p = fwvr.Projector(vol.shape, spacing=(1.0, 0.9, 1.1), views=[(63, 31)], size=36, kernel="es6", pad=0.5)
    p.forward(vol)
    assert np.allclose(p.project(rotations=[view_rotation(63, 31)]), p.forward(vol), rtol=0, atol=1e-4)
    c = rng.uniform(size=(1,) + p.image_shape[1:]).astype(np.float32)
    r0 = view_rotation(63, 31)
    iso0 = np.zeros(3)  # the world centre of a volume without a transform
    g = p.pose_vjp(c, rotations=[r0], isocenters=[iso0])[0]
    fd = np.zeros(6)
    for j in range(6):
        h = 1e-3 if j < 3 else 1e-2
        step = np.zeros(6)
        step[j] = h
        resp = []
        for s in (1, -1):
            rot = rotvec_matrix(s * step[:3]) @ r0
            img = p.project(rotations=[rot], isocenters=[iso0 + s * step[3:]])
            resp.append(float(np.dot(img.ravel().astype(np.float64), c.ravel())))
        fd[j] = (resp[0] - resp[1]) / (2 * h)
    assert np.linalg.norm(g - fd) <= 1e-2 * np.linalg.norm(fd)


def test_torch_pose_gradients():
    torch = pytest.importorskip("torch")
    import fwvr.torch as ft

    z, y, x = np.mgrid[0:20, 0:22, 0:24].astype(np.float32)
    vol = np.exp(-((x - 11.5) ** 2 / 8 + (y - 11) ** 2 / 6 + (z - 9.5) ** 2 / 7)).astype(np.float32)
    p = fwvr.Projector(vol.shape, views=[(63, 31), (90, 17)], size=36, kernel="es6", pad=0.5)
    xt = torch.tensor(vol)
    w = torch.tensor([[0.05, -0.02, 0.03], [0.0, 0.04, -0.01]], dtype=torch.float64, requires_grad=True)
    t = torch.tensor([[0.5, -0.3, 0.2], [0.0, 0.1, 0.4]], dtype=torch.float64, requires_grad=True)
    c = torch.tensor(np.random.default_rng(1).uniform(size=(2, 36, 36)), dtype=torch.float32)
    (ft.project_pose(p, xt, w, t) * c).sum().backward()
    # Central differences of the same function in w and t (away from w = 0: the exponential's
    # Jacobian is in play).
    def loss(wv, tv):
        with torch.no_grad():
            return float((ft.project_pose(p, xt, wv, tv) * c).double().sum())

    for grad, param in ((w.grad, w), (t.grad, t)):
        fd = np.zeros((2, 3))
        h = 1e-3 if param is w else 1e-2
        for i in range(2):
            for j in range(3):
                e = torch.zeros(2, 3, dtype=torch.float64)
                e[i, j] = h
                args_p = (w.detach() + e, t.detach()) if param is w else (w.detach(), t.detach() + e)
                args_m = (w.detach() - e, t.detach()) if param is w else (w.detach(), t.detach() - e)
                fd[i, j] = (loss(*args_p) - loss(*args_m)) / (2 * h)
        assert np.linalg.norm(grad.numpy() - fd) <= 1e-2 * np.linalg.norm(fd)
    # The volume's gradient at those poses is their transpose.
    xg = xt.clone().requires_grad_(True)
    (ft.project_pose(p, xg, w.detach(), t.detach()) * c).sum().backward()
    rot = ft.rotvec_to_matrix(w.detach().numpy()) @ p._view_rotations()
    iso = p.world_centre + t.detach().numpy()
    assert np.array_equal(xg.grad.numpy(), p.backproject(c.numpy(), rotations=rot, isocenters=iso))


def test_projector_pickles_as_its_inputs():
    import pickle

    p = fwvr.Projector((8, 9, 10), spacing=(1.0, 1.2, 0.9), views=VIEWS[:3], size=14, kernel="es4", pad=0.3)
    q = pickle.loads(pickle.dumps(p))
    x = np.random.default_rng(8).uniform(size=p.shape).astype(np.float32)
    y = np.random.default_rng(9).uniform(size=p.image_shape).astype(np.float32)
    assert np.array_equal(q.forward(x), p.forward(x))
    assert np.array_equal(q.adjoint(y), p.adjoint(y))


class _DlpackOnly:
    """An array that exports DLPack alone (no __array__, no buffer protocol), as JAX's do."""

    def __init__(self, a, device=1):
        self._a, self._device = a, device

    def __dlpack__(self, **kwargs):
        return self._a.__dlpack__(**kwargs)

    def __dlpack_device__(self):
        return (self._device, 0)


def test_dlpack_exporters_are_read_and_device_arrays_refused():
    p = fwvr.Projector((8, 8, 8), views=VIEWS[:2], size=12)
    x = np.random.default_rng(3).uniform(size=p.shape).astype(np.float32)
    assert np.array_equal(p.forward(_DlpackOnly(x)), p.forward(x))
    with pytest.raises(fwvr.UsageError, match="DLPack device type 2"):
        p.forward(_DlpackOnly(x, device=2))
