"""The pure pipeline end to end: board view -> anchor -> flange -> IK joints (no PyBullet)."""

from __future__ import annotations

import numpy as np

from probrob.arm.charuco import CharucoSpec, estimate_board_pose, render_board_view
from probrob.arm.estimator import CameraIKEstimator
from probrob.arm.frames import anchor_camera_pose, camera_from_flange, flange_from_camera
from probrob.arm.ik import MatrixErrorLM
from probrob.arm.trajectories import HEAD_DOWN_IRB120
from probrob.core.beliefs import GaussianBelief
from probrob.core.metrics import rotation_angle_error
from probrob.core.se3 import make_transform
from probrob.geometry.dh import IRB120, forward_kinematics

SPEC = CharucoSpec()
K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
T_FLANGE_CAMERA = make_transform(None, [0.0, 0.0, 0.03])          # optical axis = flange z
# board face up on the base plate (z_board into the plate), centred under the head-down TCP
T_BASE_BOARD = make_transform(np.diag([1.0, -1.0, -1.0]), [0.36 - 0.14, 0.10, 0.0])


def test_board_anchor_gives_the_joints_within_a_few_mrad(rng):
    q_true = HEAD_DOWN_IRB120 + rng.normal(0, 0.05, 6)
    T_base_camera = camera_from_flange(forward_kinematics(IRB120, q_true), T_FLANGE_CAMERA)
    T_camera_board = np.linalg.inv(T_base_camera) @ T_BASE_BOARD
    image = render_board_view(SPEC, T_camera_board, K, (640, 480))
    pose = estimate_board_pose(image, SPEC, K)
    assert pose is not None and pose.n_corners >= 20
    anchored = anchor_camera_pose(T_BASE_BOARD, pose.T_camera_board)
    assert np.linalg.norm(anchored[:3, 3] - T_base_camera[:3, 3]) < 1.5e-3   # m (0.2-0.6 mm seen)
    assert rotation_angle_error(anchored[:3, :3], T_base_camera[:3, :3]) < 3e-3   # rad (0.5-1.5 mrad)
    res = MatrixErrorLM(IRB120).solve(flange_from_camera(anchored, T_FLANGE_CAMERA),
                                      HEAD_DOWN_IRB120)
    assert res.success
    assert np.abs(res.q - q_true).max() < 6e-3                 # rad (1-3 mrad seen)
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA)
    est.reset(GaussianBelief(HEAD_DOWN_IRB120, 0.01 * np.eye(6))).update(anchored)
    np.testing.assert_allclose(est.estimate().state, res.q, atol=1e-9)
