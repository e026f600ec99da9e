"""Per-view poses in render / render_many: rotations, quaternions, rotation vectors, rigid
poses and isocentres; the rotation convention R = Rz(phi) @ Ry(theta) checked against the
(theta, phi) views; bad entries named by index; the display option."""
import numpy as np
import pytest

import fwvr
from conftest import rel_l2

# Two parametrisations of one view compute d, u, v with different rounding (1e-16): images
# then differ by float32 rounding of the render, rel L2 well under 1e-5.
SAME_VIEW_TOL = 1e-5


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def random_rotations(n, rng):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], 1), q


@pytest.fixture(scope="module")
def renderer(shepp32):
    return fwvr.Renderer(shepp32, expected_views=100)


def test_100_rigid_poses_equal_100_single_renders_bit_for_bit(renderer):
    rng = np.random.default_rng(7)
    rot, _ = random_rotations(100, rng)
    poses = np.zeros((100, 4, 4))
    poses[:, :3, :3] = rot
    poses[:, :3, 3] = rng.uniform(-4, 4, (100, 3))
    poses[:, 3, 3] = 1
    batch = renderer.render_many(poses=poses, size=40)
    assert batch.shape == (100, 40, 40)
    for i in range(100):
        assert np.array_equal(batch[i], renderer.render(pose=poses[i], size=40)), i
    # ... and a pose is its rotation with its translation as the isocentre.
    assert np.array_equal(batch[5], renderer.render(rotation=rot[5], isocenter=poses[5, :3, 3], size=40))
    assert np.abs(batch).max() > 1  # the views see the phantom


def test_rotation_convention_is_rz_phi_ry_theta(renderer):
    for theta, phi in [(0, 0), (30, 40), (90, 90), (120, 300), (180, 10)]:
        r = rz(np.radians(phi)) @ ry(np.radians(theta))
        want = renderer.render(theta, phi)
        assert rel_l2(renderer.render(rotation=r), want) < SAME_VIEW_TOL, (theta, phi)
        # The same as a quaternion (w, x, y, z) and as a rotation vector (scipy's conventions).
        qz = np.array([np.cos(np.radians(phi) / 2), 0, 0, np.sin(np.radians(phi) / 2)])
        qy = np.array([np.cos(np.radians(theta) / 2), 0, np.sin(np.radians(theta) / 2), 0])
        w1, v1, w2, v2 = qz[0], qz[1:], qy[0], qy[1:]
        q = np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
        assert rel_l2(renderer.render(quaternion=q), want) < SAME_VIEW_TOL, (theta, phi)
    # theta = 0: a rotation about z by phi, as a rotation vector.
    assert rel_l2(renderer.render(rotvec=(0, 0, np.radians(70))), renderer.render(0, 70)) < SAME_VIEW_TOL
    # The identity is the view theta = phi = 0 (beam along +z, rows along +x, columns along +y).
    assert rel_l2(renderer.render(rotation=np.eye(3)), renderer.render(0, 0)) < SAME_VIEW_TOL


def test_roll_about_the_beam_rotates_the_image(renderer):
    # R @ Rz(90 deg): new rows = old columns, new columns = -old rows, so image' = rot90(image, -1).
    base = rz(np.radians(25)) @ ry(np.radians(65))
    img = renderer.render(rotation=base, size=48)
    rolled = renderer.render(rotation=base @ rz(np.pi / 2), size=48)
    assert rel_l2(rolled, np.rot90(img, -1)) < SAME_VIEW_TOL
    # Near the (theta, phi) pole, where phi is singular, a roll still is one.
    pole = ry(1e-9)
    assert rel_l2(renderer.render(rotation=pole @ rz(np.pi / 2), size=48),
                  np.rot90(renderer.render(rotation=pole, size=48), -1)) < SAME_VIEW_TOL


def test_per_view_isocentres_and_every_pose_form_match_single_renders(renderer):
    rng = np.random.default_rng(1)
    views = np.array([(10, 20), (80, 200), (150, 330)], float)
    centres = rng.uniform(-3, 3, (3, 3))
    batch = renderer.render_many(views, isocenters=centres)
    for i in range(3):
        assert np.array_equal(batch[i], renderer.render(*views[i], isocenter=centres[i]))
    rot, quat = random_rotations(3, rng)
    angle = np.arccos(np.clip((np.trace(rot, axis1=1, axis2=2) - 1) / 2, -1, 1))
    axis = np.stack([rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0], rot[:, 1, 0] - rot[:, 0, 1]], 1)
    rotvecs = axis / np.linalg.norm(axis, axis=1, keepdims=True) * angle[:, None]
    by_matrix = renderer.render_many(rotations=rot, isocenters=centres)
    for i in range(3):
        assert np.array_equal(by_matrix[i], renderer.render(rotation=rot[i], isocenter=centres[i]))
    for form, value in (("quaternions", quat), ("rotvecs", rotvecs)):
        other = renderer.render_many(**{form: value}, isocenters=centres)
        assert rel_l2(other, by_matrix) < SAME_VIEW_TOL, form
    # The batch isocentre still applies to all.
    shared = renderer.render_many(views, isocenter=centres[0])
    assert np.array_equal(shared[2], renderer.render(*views[2], isocenter=centres[0]))


def test_bad_entries_name_their_index(renderer):
    rot, quat = random_rotations(6, np.random.default_rng(2))
    bad = rot.copy()
    bad[3] *= 1.01
    with pytest.raises(fwvr.UsageError, match=r"render_many: rotations\[3\]: not a rotation"):
        renderer.render_many(rotations=bad)
    mirror = rot.copy()
    mirror[4][:, 0] *= -1
    with pytest.raises(fwvr.UsageError, match=r"rotations\[4\]: a reflection"):
        renderer.render_many(rotations=mirror)
    q = quat.copy()
    q[2] *= 2
    with pytest.raises(fwvr.UsageError, match=r"quaternions\[2\]: norm 2\.0"):
        renderer.render_many(quaternions=q)
    poses = np.tile(np.eye(4), (6, 1, 1))
    poses[5, 3, 0] = 1
    with pytest.raises(fwvr.UsageError, match=r"poses\[5\]: the last row"):
        renderer.render_many(poses=poses)
    rv = np.zeros((6, 3))
    rv[1, 2] = np.nan
    with pytest.raises(fwvr.UsageError, match=r"rotvecs\[1\]: holds a NaN"):
        renderer.render_many(rotvecs=rv)
    with pytest.raises(fwvr.UsageError, match=r"views\[1\]: theta=200\.0 is outside \[0, 180\]"):
        renderer.render_many([(0, 0), (200, 0)])
    with pytest.raises(fwvr.UsageError, match=r"isocenters\[2\]: must be finite"):
        renderer.render_many([(0, 0)] * 3, isocenters=[(0, 0, 0), (0, 0, 0), (np.inf, 0, 0)])
    with pytest.raises(fwvr.UsageError, match=r"isocenters: 2 rows for 3 views"):
        renderer.render_many([(0, 0)] * 3, isocenters=[(0, 0, 0)] * 2)
    with pytest.raises(fwvr.UsageError, match=r"shape \(N, 3, 3\)"):
        renderer.render_many(rotations=np.eye(3))
    with pytest.raises(fwvr.UsageError, match="exactly one of views, rotations"):
        renderer.render_many([(0, 0)], rotations=rot[:1])
    with pytest.raises(fwvr.UsageError, match="translation is its isocentre"):
        renderer.render_many(poses=np.eye(4)[None], isocenter=(0, 0, 0))


def test_a_list_of_isocentres_as_isocenter_is_the_packages_error(renderer):
    # Was RuntimeError: std::bad_cast.
    with pytest.raises(fwvr.UsageError, match="per-view isocentres go in isocenters="):
        renderer.render_many([(0, 0), (90, 0)], isocenter=[[0, 0, 0], [1, 1, 1]])
    with pytest.raises(fwvr.UsageError, match="per-view isocentres go in isocenters="):
        renderer.render(0, 0, isocenter=np.zeros((2, 3)))
    with pytest.raises(fwvr.UsageError, match=r"expected three numbers"):
        renderer.render_many([(0, 0)], isocenter=[1, 2])


def test_display_source_mirrors_the_columns(renderer):
    img = renderer.render(view="AP", size=(40, 30))
    assert np.array_equal(renderer.render(view="AP", size=(40, 30), display="source"), img[:, ::-1])
    batch = renderer.render_many([(90, 90), (30, 40)], size=(40, 30), display="source")
    assert np.array_equal(batch[0], img[:, ::-1])
    with pytest.raises(fwvr.UsageError, match="display='radiology' is unknown"):
        renderer.render(view="AP", display="radiology")


def test_ap_shows_the_patients_right_on_the_image_right_unless_display_source():
    # World LPS: +x is the patient's left, so a block at small x index (x < 0) is on the right.
    a = np.zeros((16, 16, 16), np.float32)
    a[6:10, 6:10, 1:4] = 1  # [z][y][x]: x = 1..3, the patient's right
    r = fwvr.Renderer(fwvr.Volume(a))
    img = r.render(view="AP", size=16)
    cols = img.sum(axis=0)
    assert cols[8:].sum() > 10 * cols[:8].sum()  # detector display: right on the right
    src = r.render(view="AP", size=16, display="source").sum(axis=0)
    assert src[:8].sum() > 10 * src[8:].sum()  # radiograph display: the patient's right on the left


def test_wrong_pose_types_and_combinations(renderer):
    with pytest.raises(TypeError, match="render_many: rotations: expected numbers"):
        renderer.render_many(rotations="abc")
    with pytest.raises(fwvr.UsageError, match="render_many: poses: expected numbers .*ragged"):
        renderer.render_many(poses=[[1, 2], [3]])
    with pytest.raises(fwvr.UsageError, match="none was given"):
        renderer.render_many()
    with pytest.raises(fwvr.UsageError, match="not several"):
        renderer.render(30, 40, rotation=np.eye(3))
    with pytest.raises(fwvr.UsageError, match="one of rotation, quaternion, rotvec or pose"):
        renderer.render(rotation=np.eye(3), rotvec=(0, 0, 0))
    with pytest.raises(fwvr.UsageError, match=r"render: quaternion: expected shape \(4,\)"):
        renderer.render(quaternion=np.ones((1, 4)) / 2)
