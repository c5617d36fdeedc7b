"""Frame-to-frame RGB-D visual odometry: the baseline without a map.

Each frame's keypoints are matched to the previous frame's keypoints that have depth;
PnP-RANSAC on (previous camera-frame points, current pixels) gives T_prev_cur, and

    T_world_k = T_world_{k-1} T_{k-1,k}

so errors accumulate without bound (no map to return to). The first pose comes from the
ChArUco anchor; after a loss (too few features or inliers) the VO waits for the board again
(``RELOCALIZED``), having nothing else to relocalize against.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.arm.charuco import CharucoSpec
from probrob.arm.slam.anchor import BoardAnchor
from probrob.arm.slam.features import OrbExtractor, match_descriptors
from probrob.arm.slam.pnp import pnp_ransac, refine_pose_rgbd
from probrob.arm.slam.result import TrackResult, TrackState, trajectory_poses
from probrob.arm.slam.rgbd import RGBDFrame, backproject, depth_at

__all__ = ["FrameToFrameVO"]


class FrameToFrameVO:
    """RGB-D odometry by PnP between consecutive frames, anchored on the ChArUco board.

    Parameters
    ----------
    board : CharucoSpec
    T_base_board : array_like of shape (4, 4)
    n_features : int
    min_inliers : int
        Fewer PnP inliers: lost.
    anchor : object, optional
        What gives the first pose (and the pose after a loss), ``camera_pose(gray, K,
        depth) -> (T_world_camera or None, n)``; default ``BoardAnchor(board, T_base_board)``.

    Attributes
    ----------
    trajectory_ : list of TrackResult
    """

    def __init__(self, board: CharucoSpec | None, T_base_board: ArrayLike | None, *,
                 n_features: int = 1000, min_inliers: int = 20, anchor=None):
        self.anchor = BoardAnchor(board, T_base_board) if anchor is None else anchor
        self.extractor = OrbExtractor(n_features)
        if int(min_inliers) != min_inliers or min_inliers < 6:
            raise ValueError(f"min_inliers: expected an integer >= 6, got {min_inliers!r}")
        self.min_inliers = int(min_inliers)
        self.reset()

    def reset(self) -> "FrameToFrameVO":
        self.trajectory_: list[TrackResult] = []
        self._T: NDArray | None = None
        self._prev = None                                # (points (n, 3), descriptors (n, 32))
        self._anchored = False
        return self

    @property
    def lost(self) -> bool:
        return bool(self.trajectory_) and self.trajectory_[-1].state == TrackState.LOST

    def track(self, frame: RGBDFrame) -> TrackResult:
        """Track one frame (appended to :attr:`trajectory_`)."""
        if not isinstance(frame, RGBDFrame):
            raise ValueError(f"frame: expected an RGBDFrame, got {type(frame).__name__}")
        gray = frame.gray
        feats = self.extractor(gray)
        depth = depth_at(frame.depth, feats.uv)
        has = np.isfinite(depth)
        current = (backproject(feats.uv[has], depth[has], frame.K), feats.descriptors[has])
        if self._T is None:
            T, n_corners = self.anchor.camera_pose(gray, frame.K, frame.depth)
            if T is None:
                state = TrackState.LOST if self._anchored else TrackState.WAITING_FOR_ANCHOR
                result = TrackResult(state, None, len(feats),
                                     reason=f"no ChArUco board in view ({n_corners} corners)")
            else:
                state = TrackState.RELOCALIZED if self._anchored else TrackState.ANCHORED
                self._T, self._prev, self._anchored = T, current, True
                result = TrackResult(state, T.copy(), len(feats), 0, n_corners)
            self.trajectory_.append(result)
            return result
        X_prev, d_prev = self._prev
        qi, ti = match_descriptors(feats.descriptors, d_prev)
        pnp = pnp_ransac(X_prev[ti], feats.uv[qi], frame.K, min_inliers=self.min_inliers)
        if pnp is None:
            self._T = self._prev = None
            result = TrackResult(TrackState.LOST, None, len(feats), len(qi),
                                 reason=f"too few PnP inliers ({len(qi)} matches)")
        else:
            inl = pnp.inliers
            T_prev_cur = refine_pose_rgbd(pnp.T_world_camera, X_prev[ti[inl]], feats.uv[qi[inl]],
                                          depth[qi[inl]], frame.K,
                                          sigma_px=feats.sigma_px[qi[inl]])
            self._T = self._T @ T_prev_cur                 # T_world_prev T_prev_cur
            self._prev = current
            result = TrackResult(TrackState.TRACKING, self._T.copy(), len(feats), len(qi),
                                 pnp.n_inliers)
        self.trajectory_.append(result)
        return result

    def trajectory(self) -> NDArray[np.float64]:
        """Poses of all frames so far, shape (n_frames, 4, 4), NaN where none was given."""
        return trajectory_poses(self.trajectory_)
