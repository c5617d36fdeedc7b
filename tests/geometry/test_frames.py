"""Poses moved in their own frame by a fixed twist or a seeded random one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.se3 import make_transform
from probrob.geometry.frames import offset_pose, perturb_pose


def test_offset_pose_moves_in_the_poses_own_frame():
    rng = np.random.default_rng(20240502)
    T = make_transform(Rotation.random(random_state=rng), rng.normal(0, 0.3, 3))
    moved = offset_pose(T, [0.01, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(moved[:3, 3], T[:3, 3] + 0.01 * T[:3, 0], atol=1e-12)
    turned = offset_pose(T, [0, 0, 0, 0, 0, 0.02])
    np.testing.assert_allclose(Rotation.from_matrix(T[:3, :3].T @ turned[:3, :3]).as_rotvec(),
                               [0, 0, 0.02], atol=1e-12)


def test_perturb_pose_is_seeded_and_has_the_asked_spread():
    T = np.eye(4)
    a = perturb_pose(T, 0.002, 0.005, rng=3)
    np.testing.assert_array_equal(a, perturb_pose(T, 0.002, 0.005, rng=np.random.default_rng(3)))
    draws = np.array([perturb_pose(T, 0.002, 0.0, rng=np.random.default_rng(k))[:3, 3]
                      for k in range(400)])
    assert np.std(draws) == pytest.approx(0.002, rel=0.1)
    np.testing.assert_array_equal(perturb_pose(T, 0.0, 0.0, rng=1), T)
    with pytest.raises(ValueError, match="rotation_std"):
        perturb_pose(T, 0.001, -1.0, rng=1)


def test_offset_at_magnitude_has_the_asked_sizes_and_follows_the_seed():
    from probrob.core.se3 import invert, log_se3
    from probrob.geometry.frames import offset_at_magnitude

    T = np.eye(4)
    T[:3, 3] = [0.3, -0.2, 1.0]
    for t_m, r_rad in [(0.03, np.deg2rad(2.0)), (0.15, np.deg2rad(10.0)), (0.0, 0.0)]:
        out = offset_at_magnitude(T, t_m, r_rad, rng=7)
        xi = log_se3(out @ invert(T))                       # the offset, on the left
        np.testing.assert_allclose(np.linalg.norm(xi[3:]), r_rad, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(xi[:3]), t_m, atol=1e-12)
        np.testing.assert_array_equal(out, offset_at_magnitude(T, t_m, r_rad, rng=7))
    gen = np.random.default_rng(3)
    d, a = gen.normal(size=3), gen.normal(size=3)            # the draws, in the documented order
    out = offset_at_magnitude(T, 0.1, 0.2, np.random.default_rng(3))
    xi = log_se3(out @ invert(T))
    np.testing.assert_allclose(xi[3:], 0.2 * a / np.linalg.norm(a), atol=1e-12)
    np.testing.assert_allclose(xi[:3], 0.1 * d / np.linalg.norm(d), atol=1e-12)
    with pytest.raises(ValueError, match="translation_m"):
        offset_at_magnitude(T, -1.0, 0.1, rng=0)
    with pytest.raises(ValueError, match="rotation_rad"):
        offset_at_magnitude(T, 0.1, np.nan, rng=0)
