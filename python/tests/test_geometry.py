"""Patient geometry from Python: origin and direction (LPS, SimpleITK's conventions), named views,
the isocentre, and DICOM series through fwvr.load, checked against re-stored volumes, SimpleITK,
the CLI's `fwvr info --json` and exact pixel shifts."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import fwvr
from conftest import CTHEAD, REPO, rel_l2

SPACING = (1.0, 1.5, 2.0)  # sx, sy, sz


def _lumps(shape=(20, 24, 24)):
    """Three off-centre Gaussians: no symmetry, so a wrong flip or permutation shows."""
    z, y, x = np.meshgrid(*[np.arange(n) - (n - 1) / 2 for n in shape], indexing="ij")
    out = np.zeros(shape)
    for (cz, cy, cx, s, w) in ((2, -3, 4, 2.5, 1.0), (-4, 5, -2, 2.0, 0.7), (3, 2, -5, 1.8, 0.5)):
        out += w * np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / (2 * s * s))
    return out.astype(np.float32)


# Index axis x runs along world -y, y along +z, z along -x (columns of D; a proper rotation).
D = np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float)
ORIGIN = (10.0, -20.0, 30.0)


def _restored(a):
    """The same voxels re-stored along the world axes (index axes = world x, y, z, D = I).

    World x = -(index z), world y = -(index x), world z = index y: B[k'][j'][i'] = A[k][j][i] with
    i' = Nz-1-k, j' = Nx-1-i, k' = j; B's voxel 0 is A's voxel (Nx-1, 0, Nz-1)."""
    nz, ny, nx = a.shape
    b = np.ascontiguousarray(a.transpose(1, 2, 0)[:, ::-1, ::-1])
    sx, sy, sz = SPACING
    origin = np.array(ORIGIN) + D @ np.array([(nx - 1) * sx, 0.0, (nz - 1) * sz])
    return b, (sz, sx, sy), origin


def test_origin_direction_properties_and_zero_copy():
    a = _lumps()
    vol = fwvr.Volume(a, spacing=SPACING, origin=ORIGIN, direction=D.ravel())
    assert vol._data_address == a.ctypes.data  # still used in place
    assert vol.has_transform
    assert np.array_equal(vol.origin, ORIGIN) and vol.origin.shape == (3,)
    assert np.array_equal(vol.direction, D) and vol.direction.shape == (3, 3)
    plain = fwvr.Volume(a, spacing=SPACING)
    assert not plain.has_transform and np.array_equal(plain.direction, np.eye(3))
    # Without a transform voxel 0 sits half the extent below the centred origin.
    assert np.allclose(plain.origin, [-(n - 1) / 2 * s for n, s in zip(a.shape[::-1], SPACING)])
    # A direction alone keeps the volume's centre at the world origin (the CLI's --direction).
    only = fwvr.Volume(a, spacing=SPACING, direction=D)
    centre = only.origin + D @ ((np.array(a.shape[::-1]) - 1) / 2 * SPACING)
    assert np.allclose(centre, 0, atol=1e-12)


def test_bad_geometry_is_a_usage_error():
    a = np.zeros((4, 4, 4), np.float32)
    for bad in (np.diag([1.0, 1.0, 1.001]), [[1, 0, 0], [1, 0, 0], [0, 0, 1]], [1, 0, 0, 0, 1, 0], np.full(9, np.nan)):
        with pytest.raises(fwvr.UsageError, match="direction"):
            fwvr.Volume(a, direction=bad)
    for bad in ((0, 0, np.inf), (0, 0), (np.nan, 0, 0)):
        with pytest.raises(fwvr.UsageError, match="origin"):
            fwvr.Volume(a, origin=bad)


def test_permuted_flipped_direction_renders_as_the_restored_volume():
    # Same voxels at the same world positions: the images of any world view agree up to float
    # rounding (the renderer rotates the view by D^T and interpolates the spectrum of the stored
    # grid; a signed permutation maps that grid's samples onto the re-stored grid's exactly).
    a = _lumps()
    b, spacing_b, origin_b = _restored(a)
    va = fwvr.Volume(a, spacing=SPACING, origin=ORIGIN, direction=D)
    vb = fwvr.Volume(b, spacing=spacing_b, origin=origin_b)
    assert np.allclose(va.origin + D @ ((np.array(a.shape[::-1]) - 1) / 2 * SPACING),
                       vb.origin + (np.array(b.shape[::-1]) - 1) / 2 * spacing_b)  # same world centre
    kw = dict(kernel="es6", pad=0.5)
    ia = fwvr.Renderer(va, **kw).render(37, 23, size=40, pixel=1.0)
    ib = fwvr.Renderer(vb, **kw).render(37, 23, size=40, pixel=1.0)
    assert rel_l2(ia, ib) <= 1e-5


def test_simpleitk_round_trip_keeps_origin_and_direction(tmp_path):
    sitk = pytest.importorskip("SimpleITK")
    a = _lumps()
    image = sitk.GetImageFromArray(a)
    image.SetSpacing(SPACING)
    image.SetOrigin(ORIGIN)
    image.SetDirection(tuple(D.ravel()))  # row-major, columns = index axes: the library's layout
    vol = fwvr.Volume(sitk.GetArrayViewFromImage(image), spacing=image.GetSpacing(), origin=image.GetOrigin(),
                      direction=image.GetDirection())
    assert tuple(vol.origin) == image.GetOrigin() and tuple(vol.direction.ravel()) == image.GetDirection()
    # SimpleITK's world position of an index is the library's p = o + D diag(s) (i, j, k).
    ijk = (3, 5, 7)
    want = image.TransformIndexToPhysicalPoint(ijk)
    assert np.allclose(vol.origin + vol.direction @ (np.array(ijk) * SPACING), want, atol=1e-12)
    # Written by SimpleITK as NRRD (space directions, LPS) and as MetaImage (TransformMatrix; its
    # AnatomicalOrientation, 'PIL' for this D, describes the matrix and is not applied again).
    for name in ("v.nrrd", "v.mha"):
        path = str(tmp_path / name)
        sitk.WriteImage(image, path)
        loaded = fwvr.load(path, values="none")
        assert loaded.has_transform and np.allclose(loaded.origin, ORIGIN) and np.allclose(loaded.direction, D)
        back = sitk.GetImageFromArray(loaded.array)
        back.SetSpacing(loaded.spacing)
        back.SetOrigin(tuple(loaded.origin))
        back.SetDirection(tuple(loaded.direction.ravel()))
        assert np.allclose(back.GetOrigin(), ORIGIN) and np.allclose(back.GetDirection(), D.ravel())
        assert np.array_equal(fwvr.Renderer(vol).render(40, 10), fwvr.Renderer(loaded).render(40, 10))
    # A reflection (x flipped) through MetaImage: flipped once, not twice.
    flip = np.diag([-1.0, 1.0, 1.0])
    image.SetDirection(tuple(flip.ravel()))
    sitk.WriteImage(image, str(tmp_path / "f.mha"))
    mha = fwvr.load(str(tmp_path / "f.mha"), values="none")
    assert np.allclose(mha.origin, ORIGIN) and np.allclose(mha.direction, flip) and mha.has_transform


def test_named_views_are_their_theta_phi(shepp32):
    r = fwvr.Renderer(shepp32)
    table = {"AP": (90, 90), "PA": (90, 270), "LL": (90, 0), "RL": (90, 180), "SI": (180, 270), "IS": (0, 90)}
    for name, (theta, phi) in table.items():  # docs/geometry.md
        assert np.allclose(fwvr.named_view(name), (theta, phi))
    ap = r.render(view="AP")
    assert np.array_equal(ap, r.render(90, 90))
    many = r.render_many([fwvr.named_view(n) for n in ("AP", "LL")])
    assert np.array_equal(many[0], ap) and np.array_equal(many[1], r.render(view="LL"))
    with pytest.raises(fwvr.UsageError, match="unknown"):
        r.render(view="XY")
    with pytest.raises(fwvr.UsageError, match="not both"):
        r.render(90, 0, view="AP")
    with pytest.raises(fwvr.UsageError, match="theta"):
        r.render()


def test_isocenter_shift_of_whole_pixels_shifts_the_image(shepp32):
    # theta 90, phi 0: u = +y (columns), v = -z (rows). Moving the isocentre by +2 pixels along u and
    # +3 along z (= -3 along v) moves the image by whole pixels: shifted[r][c] = image[r-3][c+2].
    # The renderer applies the offset as a phase ramp in the image's spectrum, for integer pixels an
    # exact circular shift of the padded image: only float rounding separates the two.
    r = fwvr.Renderer(shepp32)
    img = r.render(90, 0, size=48, pixel=1.0)
    shifted = r.render(90, 0, size=48, pixel=1.0, isocenter=(0.0, 2.0, 3.0))
    assert rel_l2(shifted[3:, :-2], img[:-3, 2:]) <= 1e-5
    assert rel_l2(shifted, img) > 0.1  # it did move
    many = r.render_many([(90, 0)], size=48, pixel=1.0, isocenter=(0.0, 2.0, 3.0))
    assert np.array_equal(many[0], shifted)


@pytest.fixture(scope="module")
def dicom_dir(tmp_path_factory):
    raw = CTHEAD.with_suffix(".raw.gz")
    if not raw.exists() or not os.access("/usr/bin/python3", os.X_OK):
        pytest.skip("needs ../shared/data's CThead and /usr/bin/python3 with pydicom")
    out = tmp_path_factory.mktemp("dicom")
    done = subprocess.run(["/usr/bin/python3", str(REPO / "tests" / "make_dicom_series.py"), str(raw), str(out)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip("tests/make_dicom_series.py failed (pydicom missing?): " + done.stderr.strip()[-200:])
    return pathlib.Path(out)


def test_load_dicom_series_matches_the_cli(cli, dicom_dir):
    path = str(dicom_dir / "negx")
    try:
        vol = fwvr.load(path, values="none")
    except fwvr.Error as e:
        if "needs GDCM" in str(e):  # built without libgdcm-dev (CMake FWVR_DICOM AUTO)
            pytest.skip("this build has no DICOM input: " + str(e))
        raise
    info = json.loads(subprocess.run([cli, "info", path, "--json"], capture_output=True, text=True,
                                     check=True).stdout)
    assert list(vol.shape[::-1]) == info["dims"] and vol.has_transform == info["has_transform"]
    assert np.allclose(vol.spacing, info["spacing"])
    assert np.allclose(vol.origin, info["origin"])
    assert np.allclose(vol.direction.ravel(), np.ravel(info["direction"]))
    assert np.allclose(vol.origin + vol.direction @ ((np.array(vol.shape[::-1]) - 1) / 2 * vol.spacing),
                       info["world_centre"])
    # The voxels: negx's column 0 is the subsample's column 63 (tests/make_dicom_series.py).
    sub = np.load(dicom_dir / "subsample.npy")
    assert np.array_equal(vol.array, sub[:, :, ::-1])
    assert np.allclose(vol.direction[:, 0], (-1, 0, 0))
