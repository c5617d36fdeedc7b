"""The ChArUco anchor: the first camera pose in the robot base frame (the paper's sec. II-B).

    T_base_camera = T_base_board T_camera_board^-1

with T_camera_board from the board's detected corners. A small board seen nearly
face-on has two planar PnP solutions that reproject almost equally well (IPPE's pair,
mirror images in tilt; in the arm cell the wrong one is ~30 mrad off and shifts the camera
by ~14 mm). Without depth, :func:`probrob.arm.charuco.estimate_board_pose` keeps IPPE's
first. With the depth image, both solutions (``cv2.solvePnPGeneric``, ``SOLVEPNP_IPPE``,
each refined by ``solvePnPRefineLM``) are scored by how well their board plane predicts
the measured depth at the corners (median |z_measured - z_predicted|), and the better one
is kept, then refined with the depth: the detected corners (reprojection, sigma
``corner_sigma_px``) together with the measured depth at a grid of board points
(:func:`probrob.arm.slam.pnp.refine_pose_rgbd`, depth term only for those), so the board
plane's distance and tilt come from the depth image, its in-plane pose from the corners.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.arm.charuco import CharucoSpec, estimate_board_pose
from probrob.arm.frames import anchor_camera_pose
from probrob.arm.slam.pnp import refine_pose_rgbd
from probrob.arm.slam.rgbd import depth_at
from probrob.core.se3 import check_rigid, invert
from probrob.geometry.camera import check_camera_matrix, project_from_pose

__all__ = ["BoardAnchor"]


class BoardAnchor:
    """Camera poses in the base frame from views of the board on the base plate.

    Parameters
    ----------
    spec : CharucoSpec
        The board's layout.
    T_base_board : array_like of shape (4, 4)
        The board's pose in the robot base frame (known from assembly, or wrong on purpose
        for the paper's bias analysis, :func:`probrob.geometry.frames.offset_pose`).
    min_corners : int
        Fewer ChArUco corners: no anchor.
    max_reprojection_px : float
        A board pose whose corners reproject worse than this is refused.
    corner_sigma_px : float
        Pixel sigma of a detected corner in the depth refinement.
    """

    def __init__(self, spec: CharucoSpec, T_base_board: ArrayLike, *, min_corners: int = 8,
                 max_reprojection_px: float = 2.0, corner_sigma_px: float = 0.3):
        if not isinstance(spec, CharucoSpec):
            raise ValueError(f"spec: expected a CharucoSpec, got {type(spec).__name__}")
        self.spec = spec
        self.T_base_board = check_rigid(T_base_board, "T_base_board")
        if self.T_base_board.shape != (4, 4):
            raise ValueError(f"T_base_board: expected one 4x4 transform, got {self.T_base_board.shape}")
        self.min_corners = int(min_corners)
        self.max_reprojection_px = float(max_reprojection_px)
        self.corner_sigma_px = float(corner_sigma_px)
        sx, sy = spec.size                                  # depth samples on the board
        gx, gy = np.meshgrid(np.linspace(0.02 * sx, 0.98 * sx, 14), np.linspace(0.02 * sy, 0.98 * sy, 10))
        self._grid = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
        self._detector = cv2.aruco.CharucoDetector(spec.board())

    def camera_pose(self, gray: NDArray[np.uint8], K: ArrayLike,
                    depth: ArrayLike | None = None) -> tuple[NDArray[np.float64] | None, int]:
        """(T_base_camera or None, number of corners) from one grey image (and its depth).

        Parameters
        ----------
        gray : ndarray of shape (h, w), uint8
        K : array_like of shape (3, 3)
        depth : array_like of shape (h, w), optional
            Metric depth: picks the right one of the two planar solutions (module doc).
        """
        if depth is None:
            pose = estimate_board_pose(gray, self.spec, K, min_corners=self.min_corners,
                                       detector=self._detector)
            if pose is None or pose.reprojection_rms_px > self.max_reprojection_px:
                return None, 0 if pose is None else pose.n_corners
            return anchor_camera_pose(self.T_base_board, pose.T_camera_board), pose.n_corners
        T_cb, n = self._board_pose_with_depth(gray, check_camera_matrix(K), np.asarray(depth))
        if T_cb is None:
            return None, n
        return anchor_camera_pose(self.T_base_board, T_cb), n

    def _board_pose_with_depth(self, gray, K, depth) -> tuple[NDArray | None, int]:
        board = self._detector.getBoard()
        corners, ids, _, _ = self._detector.detectBoard(gray)
        if ids is None or len(ids) < self.min_corners or board.checkCharucoCornersCollinear(ids):
            return None, 0 if ids is None else len(ids)
        obj, pts = board.matchImagePoints(corners, ids)
        obj = obj.reshape(-1, 3).astype(np.float64)
        pts = pts.reshape(-1, 2).astype(np.float64)
        dist = np.zeros(5)
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, pts, K, dist, flags=cv2.SOLVEPNP_IPPE)
        z_meas = depth_at(depth, pts)
        best, best_score = None, np.inf
        for rvec, tvec in zip(rvecs[:n], tvecs[:n]):
            rvec, tvec = cv2.solvePnPRefineLM(obj, pts, K, dist, rvec, tvec)
            proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
            rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pts) ** 2, axis=1))))
            R = cv2.Rodrigues(rvec)[0]
            z_pred = (obj @ R.T + tvec.reshape(1, 3))[:, 2]
            ok = np.isfinite(z_meas)
            if rms > self.max_reprojection_px or tvec.ravel()[2] <= 0 or ok.sum() < 4:
                continue
            score = float(np.median(np.abs(z_meas[ok] - z_pred[ok])))
            if score < best_score:
                best_score = score
                best = np.eye(4)
                best[:3, :3], best[:3, 3] = R, tvec.ravel()
        if best is None:
            return None, len(ids)
        # refine: corners (2-D) + the depth at the grid points (depth only)
        uv_grid, _ = project_from_pose(best, K, self._grid)
        z_grid = depth_at(depth, uv_grid)
        X = np.vstack([obj, self._grid])
        uv = np.vstack([pts, uv_grid])
        z = np.r_[np.full(len(obj), np.nan), z_grid]
        sigma = np.r_[np.full(len(obj), self.corner_sigma_px), np.full(len(self._grid), 1e6)]
        T_board_camera = refine_pose_rgbd(invert(best), X, uv, z, K, sigma_px=sigma,
                                          huber_px=1e9, iterations=10)
        return invert(T_board_camera), len(ids)
