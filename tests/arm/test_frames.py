"""The board -> camera -> flange chain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.arm.frames import anchor_camera_pose, camera_from_flange, camera_in_base, flange_from_camera
from probrob.core.se3 import make_transform
from probrob.geometry.dh import IRB120, forward_kinematics


def _random_pose(rng):
    return make_transform(Rotation.random(random_state=rng), rng.normal(0, 0.3, 3))


def test_anchor_and_flange_chain_round_trip(rng, random_q):
    T_base_board = _random_pose(rng)
    T_flange_camera = _random_pose(rng)
    T_base_flange = forward_kinematics(IRB120, random_q[0])
    T_base_camera = camera_from_flange(T_base_flange, T_flange_camera)
    T_camera_board = np.linalg.inv(T_base_camera) @ T_base_board      # what the camera sees
    anchored = anchor_camera_pose(T_base_board, T_camera_board)
    np.testing.assert_allclose(anchored, T_base_camera, atol=1e-12)
    np.testing.assert_allclose(flange_from_camera(anchored, T_flange_camera), T_base_flange,
                               atol=1e-12)


def test_slam_poses_relative_to_the_first_camera_batch(rng, random_q):
    T_flange_camera = _random_pose(rng)
    cams = camera_from_flange(forward_kinematics(IRB120, random_q), T_flange_camera)
    relative = np.linalg.inv(cams[0]) @ cams                          # T_camera0_camera
    np.testing.assert_allclose(camera_in_base(cams[0], relative), cams, atol=1e-12)
    np.testing.assert_allclose(flange_from_camera(cams, T_flange_camera),
                               forward_kinematics(IRB120, random_q), atol=1e-12)


def test_non_rigid_inputs_raise():
    with pytest.raises(ValueError, match="T_camera_board"):
        anchor_camera_pose(np.eye(4), np.diag([1.0, 1.0, 2.0, 1.0]))
