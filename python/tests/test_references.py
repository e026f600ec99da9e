"""Independent references: the analytic projections of the Gaussian phantom, and the axis
views of both real CT heads against NumPy voxel sums."""
import numpy as np
import pytest

import fwvr
from conftest import CTHEAD, INVESALIUS, rel_l2


def test_gaussians_match_analytic_projections():
    # Eight blobs with sigma >= 2 voxels: sampling them aliases by < exp(-2 pi^2) ~ 3e-9, so the
    # renderer's own error is what is measured; the plan promises rel L2 <= tol.
    spec, tol = "phantom:gaussians:64", 1e-3
    r = fwvr.Renderer(fwvr.load(spec), tol=tol)
    g = r.geometry()
    for theta, phi in [(0, 0), (90, 0), (33, 71), (118, 250)]:
        ref = fwvr.phantom_projection(spec, theta, phi, g["width"], g["height"], g["pixel"])
        e = rel_l2(r.render(theta, phi), ref)
        assert e <= tol, (theta, phi, e)


def _head(path, hu):
    if not path.exists():
        pytest.skip(f"{path} not present")
    raw = fwvr.load(str(path), values="none")
    v = raw.array.astype(np.float64)
    if hu:  # docs/cli.md: --values auto takes data with min < -500 as HU -> mu = max(0, (HU+1000)/1000)
        assert v.min() < -500
        v = np.maximum(0.0, (v + 1000.0) / 1000.0)
    return fwvr.load(str(path)), v


@pytest.mark.parametrize("path,hu", [(CTHEAD, False), (INVESALIUS, True)], ids=["cthead", "invesalius"])
def test_ct_head_theta0_equals_voxel_sums(path, hu):
    # theta = 0 looks along +z, columns along u = +y, rows along v = +x: with W = Ny, H = Nx and
    # pixel = sx = sy every ray passes through voxel centres, so image[x][y] = sz * sum_z V[z][y][x].
    vol, v = _head(path, hu)
    assert vol.value_map == ("hu" if hu else "none")
    sx, sy, sz = vol.spacing
    assert sx == sy
    nz, ny, nx = v.shape
    tol = 1e-3
    img = fwvr.Renderer(vol, tol=tol).render(0, 0, size=(ny, nx), pixel=sx)
    ref = (v.sum(axis=0) * sz).T
    e = rel_l2(img, ref)
    print(f"{path.name}: theta 0 rel L2 vs voxel sums {e:.2e} (tol {tol})")
    assert e <= tol
