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
