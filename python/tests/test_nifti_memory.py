"""fwvr.load reads NIfTI through the library's reader (the transform in LPS), and
Renderer(max_memory=) keeps the plan within a memory budget."""
import numpy as np
import pytest

import fwvr

from conftest import rel_l2


def test_load_nifti_gz_matches_the_same_volume_given_as_an_array(tmp_path):
    nib = pytest.importorskip("nibabel")
    rng = np.random.default_rng(7)
    xyz = rng.random((18, 22, 14)).astype(np.float32)  # nibabel: [x, y, z]
    t = np.radians(30)
    rot = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    zooms = np.array([0.9, 1.2, 1.6])
    ras = np.eye(4)
    ras[:3, :3] = rot * zooms
    ras[:3, 3] = (4.0, -6.0, 10.0)
    img = nib.Nifti1Image(xyz, ras)
    img.set_qform(ras, code=1)
    img.set_sform(ras, code=1)
    path = tmp_path / "v.nii.gz"
    nib.save(img, str(path))

    v = fwvr.load(str(path), values="none")
    # NIfTI's RAS turned to LPS: x and y negated.
    flip = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(v.origin, flip @ ras[:3, 3], atol=1e-5)
    np.testing.assert_allclose(v.direction, flip @ rot, atol=1e-6)
    np.testing.assert_allclose(v.spacing, zooms, rtol=1e-6)
    assert v.shape == (14, 22, 18)

    # The reference: the sform and pixdim as stored (float32 fields, read back by nibabel):
    # on white noise the float32 rounding of the spacing alone moves the shadow's edge pixels
    # by 1e-5 of the image.
    hdr = nib.load(str(path)).header
    stored = hdr.get_sform()
    cols = stored[:3, :3] / np.linalg.norm(stored[:3, :3], axis=0)
    ref = fwvr.Volume(np.ascontiguousarray(xyz.transpose(2, 1, 0)), spacing=tuple(float(z) for z in hdr.get_zooms()),
                      origin=tuple(flip @ stored[:3, 3]), direction=flip @ cols)
    a = fwvr.Renderer(v, kernel="es4", pad=0.3).render(60, 30)
    b = fwvr.Renderer(ref, kernel="es4", pad=0.3).render(60, 30)
    assert rel_l2(a, b) <= 1e-6


def test_renderer_max_memory_keeps_the_plan_within_it(shepp32):
    free = fwvr.Renderer(shepp32, expected_views=500)
    need = free.plan["memory_need_bytes"]
    tight = fwvr.Renderer(shepp32, expected_views=500, max_memory=need - 1)
    assert tight.plan["memory_budget_bytes"] == need - 1
    assert tight.plan["memory_need_bytes"] <= need - 1
    assert tight.plan["meets"]
    assert tight.plan["limited_by_budget"]
    assert tight.plan["budget_note"].startswith("max_memory ")
    assert fwvr.Renderer(shepp32, max_memory="2G").plan["memory_budget_bytes"] == 2 << 30
    with pytest.raises(fwvr.DataError):
        fwvr.Renderer(shepp32, expected_views=500, max_memory="16k")
    with pytest.raises(fwvr.UsageError):
        fwvr.Renderer(shepp32, max_memory="lots")
    with pytest.raises(TypeError):
        fwvr.Renderer(shepp32, max_memory=1.5)
