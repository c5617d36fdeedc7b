"""The eye-in-hand frame chain: board -> camera -> flange, all in the robot base frame.

Names follow ``T_AB`` = pose of frame B in frame A (maps B coordinates into A), as in
``probrob.core.se3``:

===================  ==========================================================
``T_base_board``     ChArUco board on the base plate (known, calibrated)
``T_camera_board``   board seen by the camera (:func:`~probrob.arm.charuco.estimate_board_pose`)
``T_flange_camera``  camera on the flange (hand-eye calibration, known)
``T_base_camera``    camera pose: the anchor, then SLAM
``T_base_flange``    the IK target T_D of the paper's eq. (2)
===================  ==========================================================

The paper's pipeline (sec. II): the board anchors the first camera pose,
T_base_camera0 = T_base_board T_camera_board^-1; SLAM gives camera motion relative to that
first frame, T_camera0_camera; each camera pose becomes a flange pose,
T_base_flange = T_base_camera T_flange_camera^-1, which the IK turns into joints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid, invert

__all__ = ["anchor_camera_pose", "camera_in_base", "flange_from_camera", "camera_from_flange"]


def anchor_camera_pose(T_base_board: ArrayLike, T_camera_board: ArrayLike) -> NDArray[np.float64]:
    """T_base_camera = T_base_board T_camera_board^-1 (the ChArUco anchor), shape (4, 4)."""
    return check_rigid(T_base_board, "T_base_board") @ invert(
        check_rigid(T_camera_board, "T_camera_board"))


def camera_in_base(T_base_camera0: ArrayLike, T_camera0_camera: ArrayLike) -> NDArray[np.float64]:
    """T_base_camera = T_base_camera0 T_camera0_camera: SLAM poses (relative to the first
    camera frame) in the base frame; ``T_camera0_camera`` may be a batch (n, 4, 4)."""
    return check_rigid(T_base_camera0, "T_base_camera0") @ check_rigid(
        T_camera0_camera, "T_camera0_camera")


def flange_from_camera(T_base_camera: ArrayLike, T_flange_camera: ArrayLike) -> NDArray[np.float64]:
    """T_base_flange = T_base_camera T_flange_camera^-1 (the IK target), (4, 4) or (n, 4, 4)."""
    return check_rigid(T_base_camera, "T_base_camera") @ invert(
        check_rigid(T_flange_camera, "T_flange_camera"))


def camera_from_flange(T_base_flange: ArrayLike, T_flange_camera: ArrayLike) -> NDArray[np.float64]:
    """T_base_camera = T_base_flange T_flange_camera (where the camera is, given the joints)."""
    return check_rigid(T_base_flange, "T_base_flange") @ check_rigid(
        T_flange_camera, "T_flange_camera")
