"""Round trips from NumPy and SimpleITK: array order [z][y][x] and spacing (sx, sy, sz) carry
over unchanged, and a volume through SimpleITK renders as the same volume from NumPy."""
import numpy as np
import pytest

import fwvr


def _blob(spacing=(1.0, 1.5, 2.0), shape=(20, 24, 24), sigma=2.5):
    """exp(-|p|^2 / (2 sigma^2)) at the voxel centres (world units, the volume centred on 0)."""
    axes = [(np.arange(n) - (n - 1) / 2) * s for n, s in zip(shape, spacing[::-1])]
    z, y, x = np.meshgrid(*axes, indexing="ij")
    return np.exp(-(x * x + y * y + z * z) / (2 * sigma * sigma)).astype(np.float32)


def test_numpy_round_trip():
    a = _blob()
    vol = fwvr.Volume(a, spacing=(1.0, 1.5, 2.0))
    assert vol.shape == a.shape and vol.spacing == (1.0, 1.5, 2.0)
    assert np.shares_memory(vol.array, a)
    # theta = 90, phi = 0 looks along +x; columns run along +y: with pixel = sy and W = Ny they sit
    # on voxel centres, so a column's sum times the pixel is sx * sz * sum_{x,z} V[z][y][x] (the rows,
    # 1.5 apart, sample the band-limited profile above its Nyquist rate: their sum is exact).
    img = fwvr.Renderer(vol, tol=1e-4).render(90, 0, size=(24, 31), pixel=1.5)
    got = img.sum(axis=0) * 1.5
    want = a.sum(axis=(0, 2)).astype(np.float64) * 1.0 * 2.0
    # The blob is 4.8 sigma from the faces and 1.25 sigma/sz wide: aliasing ~ exp(-7.7) = 5e-4.
    assert np.max(np.abs(got - want)) <= 2e-3 * want.max()


def test_simpleitk_round_trip(tmp_path):
    sitk = pytest.importorskip("SimpleITK")
    a = _blob()
    image = sitk.GetImageFromArray(a)  # SimpleITK: array [z][y][x], spacing (sx, sy, sz)
    image.SetSpacing((1.0, 1.5, 2.0))
    path = str(tmp_path / "v.mha")
    sitk.WriteImage(image, path)
    # In memory: GetArrayViewFromImage is float32 C order -> used in place.
    view = sitk.GetArrayViewFromImage(image)
    vol = fwvr.Volume(view, spacing=image.GetSpacing())
    assert vol.spacing == image.GetSpacing() and np.array_equal(vol.array, a)
    # Through a file: the library's MetaImage reader sees what SimpleITK wrote.
    loaded = fwvr.load(path, values="none")
    assert loaded.shape == a.shape and loaded.spacing == (1.0, 1.5, 2.0)
    assert np.array_equal(loaded.array, a)
    # ... and back: the library's array and spacing make the same SimpleITK image.
    back = sitk.GetImageFromArray(loaded.array)
    back.SetSpacing(loaded.spacing)
    assert np.array_equal(sitk.GetArrayFromImage(back), a) and back.GetSpacing() == image.GetSpacing()
    r1 = fwvr.Renderer(vol).render(40, 10)
    r2 = fwvr.Renderer(loaded).render(40, 10)
    assert np.array_equal(r1, r2)
