"""DH tables and forward kinematics: validation, hand-checked poses, the ROS-I URDF chain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.geometry.dh import (IRB120, DHTable, dh_transforms, forward_kinematics, link_frames,
                            within_limits)


def _urdf_chain(q):
    """Flange (``tool0``) of ROS-Industrial's irb120_3_58 URDF: origins, axes, then Ry(90 deg)."""
    origins = [(0, 0, 0), (0, 0, 0.29), (0, 0, 0.27), (0, 0, 0.07), (0.302, 0, 0), (0.072, 0, 0)]
    axes = [(0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)]
    T = np.eye(4)
    for origin, axis, angle in zip(origins, axes, q):
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(np.array(axis, float) * angle).as_matrix()
        step[:3, 3] = origin
        T = T @ step
    tool0 = np.eye(4)
    tool0[:3, :3] = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    return T @ tool0


def test_home_pose_is_the_documented_one():
    T = forward_kinematics(IRB120, np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.374, 0.0, 0.630], atol=1e-12)   # 302 + 72, 290 + 270 + 70
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0], atol=1e-12)             # tool z forward
    np.testing.assert_allclose(T[:3, 0], [0, 0, -1], atol=1e-12)            # tool x down


@pytest.mark.parametrize("q, position", [
    ([np.pi / 2, 0, 0, 0, 0, 0], [0.0, 0.374, 0.630]),         # axis 1 turns the arm to +y
    ([0, np.pi / 2, 0, 0, 0, 0], [0.34, 0.0, 0.29 - 0.374]),    # axis 2 tilts it forward
    ([0, 0, -np.pi / 2, 0, 0, 0], [-0.07, 0.0, 0.56 + 0.374]),  # axis 3 raises the forearm
    ([0, 0, 0, 0, np.pi / 2, 0], [0.302, 0.0, 0.630 - 0.072]),  # axis 5 bends the wrist down
    ([0, 0, 0, 1.0, 0, 2.0], [0.374, 0.0, 0.630]),             # axes 4, 6 turn about the line
])
def test_hand_checked_poses(q, position):
    np.testing.assert_allclose(forward_kinematics(IRB120, q)[:3, 3], position, atol=1e-12)


def test_fk_matches_ros_industrial_urdf_chain(random_q):
    for q in random_q:
        np.testing.assert_allclose(forward_kinematics(IRB120, q), _urdf_chain(q), atol=1e-12)


def test_link_transforms_match_the_dh_product(random_q):
    dh = IRB120
    A = dh_transforms(dh, random_q[0])
    for i in range(dh.n_joints):
        Rz = np.eye(4)
        Rz[:3, :3] = Rotation.from_euler("z", random_q[0, i] + dh.theta_offset[i]).as_matrix()
        Tz, Tx = np.eye(4), np.eye(4)
        Tz[2, 3], Tx[0, 3] = dh.d[i], dh.a[i]
        Rx = np.eye(4)
        Rx[:3, :3] = Rotation.from_euler("x", dh.alpha[i]).as_matrix()
        np.testing.assert_allclose(A[i], Rz @ Tz @ Tx @ Rx, atol=1e-12)


def test_batched_fk_equals_loop_and_frames_end_at_the_flange(random_q):
    batch = forward_kinematics(IRB120, random_q)
    frames = link_frames(IRB120, random_q)
    assert batch.shape == (8, 4, 4) and frames.shape == (8, 7, 4, 4)
    for k, q in enumerate(random_q):
        np.testing.assert_allclose(batch[k], forward_kinematics(IRB120, q), atol=1e-14)
        np.testing.assert_allclose(frames[k], link_frames(IRB120, q), atol=1e-14)
    np.testing.assert_allclose(frames[:, -1], batch, atol=1e-14)
    np.testing.assert_allclose(frames[:, 0], np.broadcast_to(np.eye(4), (8, 4, 4)))


def test_irb120_limits_are_the_product_specification_ranges():
    np.testing.assert_allclose(np.degrees(IRB120.limits),
                               [[-165, 165], [-110, 110], [-110, 70], [-160, 160],
                                [-120, 120], [-400, 400]], atol=1e-9)
    assert IRB120.names == tuple(f"joint_{i}" for i in range(1, 7))


def test_reach_bounds_the_distance_from_frame_one(random_q):
    frames = link_frames(IRB120, random_q)
    dist = np.linalg.norm(frames[:, -1, :3, 3] - frames[:, 1, :3, 3], axis=1)
    assert np.all(dist <= IRB120.reach)
    assert IRB120.reach == pytest.approx(0.27 + 0.07 + 0.302 + 0.072)


def test_within_limits_and_clip():
    q = np.zeros(6)
    assert within_limits(IRB120, q)
    q[2] = np.radians(75)                                      # axis 3 stops at +70 deg
    assert not within_limits(IRB120, q)
    assert within_limits(IRB120, IRB120.clip(q))
    assert IRB120.clip(q)[2] == pytest.approx(np.radians(70))
    np.testing.assert_array_equal(within_limits(IRB120, np.stack([np.zeros(6), q])),
                                  [True, False])


def _table(**overrides):
    kw = dict(a=[0, 1, 1], alpha=[0, 0, 0], d=[0, 0, 0])
    kw.update(overrides)
    return DHTable(**kw)


@pytest.mark.parametrize("overrides, field", [
    (dict(alpha=[0, 0]), "alpha"),
    (dict(d=[0, 0, 0, 0]), "d"),
    (dict(d=[0, np.nan, 0]), "d"),
    (dict(a=[0, np.inf, 1]), "a"),
    (dict(a=[]), "a"),
    (dict(theta_offset=[0, 0]), "theta_offset"),
    (dict(lower=[0, 0]), "lower"),
    (dict(upper=[1, np.nan, 1]), "upper"),
    (dict(lower=[0, 2, 0], upper=[1, 1, 1]), "lower[1]"),
    (dict(names=["j1", "j2"]), "names"),
    (dict(names=["j", "j", "k"]), "names"),
])
def test_invalid_tables_raise_naming_the_field(overrides, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        _table(**overrides)


def test_table_is_frozen_and_arrays_read_only():
    dh = _table()
    with pytest.raises(Exception):
        dh.a = np.zeros(3)
    with pytest.raises(ValueError):
        dh.a[0] = 5.0
    assert dh.n_joints == 3 and np.all(np.isinf(dh.limits))


@pytest.mark.parametrize("q", [np.zeros(5), np.zeros((2, 7)), [0, 0, 0, 0, 0, np.nan]])
def test_bad_joint_vectors_raise(q):
    with pytest.raises(ValueError, match="q"):
        forward_kinematics(IRB120, q)
