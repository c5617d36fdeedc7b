"""The PoseRBPF orientation grid: sizes, index round trips, nearest, crop rotation."""

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.geometry.camera import project
from probrob.tracking.rotations import COARSE_GRID, FULL_GRID, RotationGrid, rotate_crop


@pytest.fixture
def rng():
    return np.random.default_rng(11)


def test_full_grid_is_posercbpf_grid():
    assert FULL_GRID.shape == (37, 72, 72)
    assert FULL_GRID.n_rotations == 191_808
    assert FULL_GRID.n_views == 2664
    assert COARSE_GRID.shape == (13, 24, 24)


@pytest.mark.parametrize("bad", [0, -5, 7, float("nan"), 200])
def test_bad_step_is_rejected(bad):
    with pytest.raises(ValueError, match="step_deg"):
        RotationGrid(bad)


def test_index_round_trip(rng):
    g = COARSE_GRID
    k = rng.integers(0, g.n_rotations, 500)
    e, a, i = g.unravel(k)
    np.testing.assert_array_equal(g.index(e, a, i), k)
    np.testing.assert_array_equal(g.view_index(k), e * g.n_azimuth + a)
    np.testing.assert_array_equal(g.index(e, a + g.n_azimuth, i - g.n_inplane), k)  # wraps
    with pytest.raises(ValueError, match="index"):
        g.unravel(g.n_rotations)


def test_matrices_are_rotations_and_match_scipy_euler():
    g = RotationGrid(30.0)
    R = g.matrices()
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    ang = g.angles()
    # R_oc = Rz(a) Ry(-e) B Rz(theta), built here by scipy's intrinsic Euler angles
    B = Rotation.from_matrix([[0, 0, -1], [1, 0, 0], [0, -1, 0]])
    R_oc = (Rotation.from_euler("z", ang[:, 0:1]) * Rotation.from_euler("y", -ang[:, 1:2]) * B
            * Rotation.from_euler("z", ang[:, 2:3]))
    np.testing.assert_allclose(R_oc.inv().as_matrix(), R, atol=1e-12)


def test_viewing_ray_is_azimuth_elevation():
    g = COARSE_GRID
    k = g.index(3, 5, 7)
    a, e, _ = g.angles(k)
    R_oc = g.matrices(k).T
    v = -R_oc[:, 2]                                   # camera -> object is +z_c
    np.testing.assert_allclose(v, [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)],
                               atol=1e-12)


def test_nearest_recovers_grid_rotations(rng):
    g = COARSE_GRID
    k = rng.integers(0, g.n_rotations, 400)
    got = g.nearest(g.rotations(k))
    err = (g.rotations(got).inv() * g.rotations(k)).magnitude()
    np.testing.assert_allclose(err, 0.0, atol=1e-9)     # same rotation (poles repeat)
    off_pole = (g.unravel(k)[0] > 0) & (g.unravel(k)[0] < g.n_elevation - 1)
    np.testing.assert_array_equal(got[off_pole], k[off_pole])


def test_inplane_bin_is_a_rotation_of_the_crop(rng):
    """Points seen at in-plane bin i project where the in-plane-0 projection, turned by
    crop_angle_deg(i) with OpenCV's rotation about the principal point, puts them."""
    g = COARSE_GRID
    K = np.array([[100.0, 0, 31.5], [0, 100.0, 31.5], [0, 0, 1]])
    pts = rng.uniform(-0.05, 0.05, (30, 3))
    t = np.array([0.0, 0.0, 1.0])
    for i in (1, 5, 13):
        k0, ki = g.index(4, 9, 0), g.index(4, 9, i)
        uv0 = project(K, pts @ g.matrices(k0).T + t)
        uvi = project(K, pts @ g.matrices(ki).T + t)
        M = cv2.getRotationMatrix2D((31.5, 31.5), float(g.crop_angle_deg(i)), 1.0)
        np.testing.assert_allclose(uv0 @ M[:, :2].T + M[:, 2], uvi, atol=1e-9)


def test_rotate_crop_agrees_with_numpy_rotation():
    crop = np.zeros((33, 33), np.float32)
    crop[16, 24] = 1.0                                  # 8 px right of the centre
    out = rotate_crop(crop, 90.0)                       # counter-clockwise on screen
    v, u = np.unravel_index(np.argmax(out), out.shape)
    assert (v, u) == (8, 16)                            # now 8 px above the centre
    np.testing.assert_allclose(rotate_crop(crop, 0.0), crop)
    rgb = np.repeat(crop[:, :, None], 3, axis=2)
    np.testing.assert_allclose(rotate_crop(rgb, 90.0)[:, :, 1], out)
    with pytest.raises(ValueError, match="crop"):
        rotate_crop(np.zeros((4, 4, 2)), 10.0)
