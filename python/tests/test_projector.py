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
