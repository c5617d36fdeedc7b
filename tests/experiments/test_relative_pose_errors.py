"""relative_pose_errors: the cooperative lecture's location (mm) and orientation (deg) errors."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.experiments.cooperative import relative_pose_errors


def _transform(rotation: Rotation, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation.as_matrix()
    T[:3, 3] = t
    return T


def test_known_offsets_come_back_in_millimetres_and_degrees():
    rng = np.random.default_rng(7)
    R_true = Rotation.random(random_state=rng)
    t_true = rng.normal(size=3)
    T_true = _transform(R_true, t_true)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    # 12 mm off along a random direction, turned 2.5 degrees about a random axis
    T = _transform(Rotation.from_rotvec(np.radians(2.5) * axis) * R_true, t_true + 0.012 * direction)
    location_mm, orientation_deg = relative_pose_errors(T, T_true)
    assert location_mm == pytest.approx(12.0, abs=1e-9)
    assert orientation_deg == pytest.approx(2.5, abs=1e-9)
    assert relative_pose_errors(T_true, T_true) == pytest.approx((0.0, 0.0), abs=1e-6)


def test_no_pose_is_nan_and_wrong_shapes_are_rejected():
    assert all(math.isnan(v) for v in relative_pose_errors(None, np.eye(4)))
    with pytest.raises(ValueError, match="T_true"):
        relative_pose_errors(np.eye(4), np.eye(3))
    with pytest.raises(ValueError, match="T:"):
        relative_pose_errors(np.eye(3), np.eye(4))
