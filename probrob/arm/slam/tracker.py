"""RGB-D visual SLAM front end: ORB, PnP-RANSAC against a local map, keyframes, local BA.

Per frame (ORB-SLAM's RGB-D tracking, much simplified):

1. ORB keypoints (:class:`~probrob.arm.slam.features.OrbExtractor`).
2. Before the first pose: the ChArUco anchor (:class:`~probrob.arm.slam.anchor.BoardAnchor`)
   gives T_base_camera; the first keyframe back-projects every keypoint with depth into
   map points (p_world = T_base_camera [z K^-1 (u, v, 1)']). No board: the state is
   ``WAITING_FOR_ANCHOR`` and no pose is given.
3. Tracking: predict the pose with constant velocity, T_pred = T_{k-1} (T_{k-2}^-1 T_{k-1});
   take the points of the ``n_local_keyframes`` keyframes nearest T_pred (the local map),
   keep those projecting into the image, match each keypoint to the points predicted within
   ``gate_px`` of it (:func:`~probrob.arm.slam.features.match_guided`, ratio test), solve
   PnP-RANSAC and refine the pose with the keypoints' depths
   (:func:`~probrob.arm.slam.pnp.refine_pose_rgbd`).
4. Too few inliers, too few features or a pose jump beyond ``max_jump_m``: ``LOST`` (no
   pose). While lost, each frame is matched against every keyframe (relocalization);
   enough PnP inliers against one of them gives ``RELOCALIZED``.
5. A keyframe when the inliers fall below ``keyframe_inlier_ratio`` of the last keyframe's
   or the camera is ``keyframe_distance_m`` (:func:`~probrob.arm.slam.keyframes.pose_distance`)
   from every keyframe; its unmatched keypoints with depth become new points, then a
   local bundle adjustment (:func:`~probrob.arm.slam.bundle.local_bundle_adjustment`)
   refines the ``ba_window`` nearest keyframes and their points, the other keyframes that
   see them and the anchor keyframe held fixed.

References
----------
R. Mur-Artal, J. D. Tardos, "ORB-SLAM2: an open-source SLAM system for monocular, stereo
and RGB-D cameras", IEEE T-RO 33(5), 2017; C. Campos et al., "ORB-SLAM3", IEEE T-RO 37(6),
2021 (the paper's ref. [13]).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.arm.charuco import CharucoSpec
from probrob.arm.slam.anchor import BoardAnchor
from probrob.arm.slam.bundle import local_bundle_adjustment
from probrob.arm.slam.features import Features, OrbExtractor, match_descriptors, match_guided
from probrob.arm.slam.keyframes import Keyframe, SlamMap, pose_distance
from probrob.arm.slam.pnp import pnp_ransac, refine_pose_rgbd
from probrob.arm.slam.result import TrackResult, TrackState, trajectory_poses
from probrob.arm.slam.rgbd import RGBDFrame, backproject, depth_at
from probrob.core.se3 import invert
from probrob.geometry.camera import project_from_pose

__all__ = ["RGBDSlam"]


class RGBDSlam:
    """Keyframe-based RGB-D SLAM anchored on the base-plate ChArUco board.

    Parameters
    ----------
    board : CharucoSpec
    T_base_board : array_like of shape (4, 4)
        The board's pose in the robot base frame (the SLAM world frame).
    n_features : int
        ORB keypoints per frame.
    min_inliers : int
        Fewer PnP inliers: lost.
    relocalization_inliers : int
        PnP inliers needed against one keyframe to relocalize.
    n_local_keyframes : int
        Keyframes whose points form the local map.
    gate_px : float
        Search radius around each map point's predicted pixel (pixels at 640 px width,
        scaled with the image width).
    max_jump_m : float
        Largest :func:`pose_distance` between the predicted and the solved pose.
    keyframe_inlier_ratio, keyframe_distance_m : float
        Keyframe criteria (see the module docstring).
    ba_window : int
        Keyframes refined by each local BA (0: no BA).
    ba_evaluations : int
        ``max_nfev`` of each of a local BA's two solves.
    ba_max_points : int
        Most map points in one local BA (those seen by the most keyframes; points seen by
        one keyframe only are never included: they could move freely).
    max_new_points : int
        Most new map points per keyframe.
    anchor : object, optional
        What gives the first pose, ``camera_pose(gray, K, depth) -> (T_world_camera or
        None, n)``; default ``BoardAnchor(board, T_base_board)`` (then ``board`` and
        ``T_base_board`` are not used).

    Attributes
    ----------
    map_ : SlamMap
    trajectory_ : list of TrackResult
        Every frame's result, in order.
    mapping_s_ : float
        Time spent making keyframes and in local BA (s), the part ORB-SLAM runs in its
        local-mapping thread; :func:`probrob.arm.slam.bench.bench_tracking` reports the
        tracking rate with and without it.
    """

    def __init__(self, board: CharucoSpec | None, T_base_board: ArrayLike | None, *,
                 n_features: int = 1000, min_inliers: int = 20, relocalization_inliers: int = 30,
                 n_local_keyframes: int = 6, gate_px: float = 40.0, max_jump_m: float = 0.15,
                 keyframe_inlier_ratio: float = 0.6, keyframe_distance_m: float = 0.05,
                 ba_window: int = 3, ba_evaluations: int = 6, ba_max_points: int = 300,
                 max_new_points: int = 400, anchor=None):
        self.anchor = BoardAnchor(board, T_base_board) if anchor is None else anchor
        self.extractor = OrbExtractor(n_features)
        if int(min_inliers) != min_inliers or min_inliers < 6:
            raise ValueError(f"min_inliers: expected an integer >= 6, got {min_inliers!r}")
        self.min_inliers = int(min_inliers)
        self.relocalization_inliers = max(int(relocalization_inliers), self.min_inliers)
        self.n_local_keyframes = int(n_local_keyframes)
        self.gate_px = float(gate_px)
        self.max_jump_m = float(max_jump_m)
        self.keyframe_inlier_ratio = float(keyframe_inlier_ratio)
        self.keyframe_distance_m = float(keyframe_distance_m)
        self.ba_window = int(ba_window)
        self.ba_evaluations = int(ba_evaluations)
        self.ba_max_points = int(ba_max_points)
        self.max_new_points = int(max_new_points)
        self.reset()

    def reset(self) -> "RGBDSlam":
        """Forget the map and the trajectory."""
        self.map_ = SlamMap()
        self.trajectory_: list[TrackResult] = []
        self._last: NDArray | None = None           # last pose given
        self._velocity = np.eye(4)                   # T_{k-2}^-1 T_{k-1}
        self._kf_inliers = 0
        self.mapping_s_ = 0.0
        return self

    @property
    def lost(self) -> bool:
        """The last frame gave no pose after the anchor (tracking lost, not yet recovered)."""
        return bool(self.trajectory_) and self.trajectory_[-1].state == TrackState.LOST

    # -- one frame ------------------------------------------------------------------------
    def track(self, frame: RGBDFrame) -> TrackResult:
        """Track one frame; the result is also appended to :attr:`trajectory_`."""
        if not isinstance(frame, RGBDFrame):
            raise ValueError(f"frame: expected an RGBDFrame, got {type(frame).__name__}")
        gray = frame.gray
        feats = self.extractor(gray)
        if self._last is None and not self.map_.keyframes:
            result = self._anchor(frame, gray, feats)
        elif self._last is None:
            result = self._relocalize(frame, feats)
        else:
            result = self._track_local(frame, feats)
        self.trajectory_.append(result)
        return result

    def _anchor(self, frame: RGBDFrame, gray, feats: Features) -> TrackResult:
        T, n_corners = self.anchor.camera_pose(gray, frame.K, frame.depth)
        if T is None:
            return TrackResult(TrackState.WAITING_FOR_ANCHOR, None, len(feats),
                               reason=f"no ChArUco board in view ({n_corners} corners)")
        self._add_keyframe(frame, feats, T, np.zeros(0, np.int64), np.zeros(0, np.int64),
                           fixed=True)
        self._set_pose(T, reset_velocity=True)
        self._kf_inliers = len(self.map_.keyframes[0].point_ids)
        return TrackResult(TrackState.ANCHORED, T.copy(), len(feats), 0, n_corners, True)

    def _set_pose(self, T: NDArray, *, reset_velocity: bool = False) -> None:
        self._velocity = np.eye(4) if reset_velocity or self._last is None \
            else invert(self._last) @ T
        self._last = T.copy()

    def _lost(self, feats: Features, n_matches: int, n_inliers: int, reason: str) -> TrackResult:
        self._last = None
        self._velocity = np.eye(4)
        return TrackResult(TrackState.LOST, None, len(feats), n_matches, n_inliers, reason=reason)

    def _track_local(self, frame: RGBDFrame, feats: Features) -> TrackResult:
        if len(feats) < self.min_inliers:
            return self._lost(feats, 0, 0, f"too few features ({len(feats)})")
        K = frame.K
        h, w = frame.shape
        T_pred = self._last @ self._velocity
        kfs = self.map_.nearest_keyframes(T_pred, self.n_local_keyframes)
        ids = self.map_.local_points(kfs)
        uv_pred, z = project_from_pose(invert(T_pred), K, self.map_.points[ids])
        margin = 0.05 * w
        vis = (z > 0) & (uv_pred[:, 0] > -margin) & (uv_pred[:, 0] < w + margin) \
            & (uv_pred[:, 1] > -margin) & (uv_pred[:, 1] < h + margin)
        ids, uv_pred = ids[vis], uv_pred[vis]
        qi, ti = match_guided(feats.uv, feats.descriptors, uv_pred, self.map_.descriptors[ids],
                              self.gate_px * w / 640.0)
        pnp = pnp_ransac(self.map_.points[ids[ti]], feats.uv[qi], K, T_world_camera_guess=T_pred,
                         min_inliers=self.min_inliers)
        if pnp is None:
            return self._lost(feats, len(qi), 0, f"too few PnP inliers ({len(qi)} matches)")
        if pose_distance(T_pred, pnp.T_world_camera) > self.max_jump_m:
            return self._lost(feats, len(qi), pnp.n_inliers, "pose jump beyond max_jump_m")
        f_idx, p_idx = qi[pnp.inliers], ids[ti[pnp.inliers]]
        T = refine_pose_rgbd(pnp.T_world_camera, self.map_.points[p_idx], feats.uv[f_idx],
                             depth_at(frame.depth, feats.uv[f_idx]), K,
                             sigma_px=feats.sigma_px[f_idx])
        is_kf = self._need_keyframe(T, pnp.n_inliers)
        if is_kf:
            t0 = time.perf_counter()
            T = self._add_keyframe(frame, feats, T, f_idx, p_idx)
            self._kf_inliers = pnp.n_inliers
            self.mapping_s_ += time.perf_counter() - t0
        self._set_pose(T)
        return TrackResult(TrackState.TRACKING, T.copy(), len(feats), len(qi), pnp.n_inliers, is_kf)

    def _relocalize(self, frame: RGBDFrame, feats: Features) -> TrackResult:
        if len(feats) < self.relocalization_inliers:
            return self._lost(feats, 0, 0, f"lost: too few features ({len(feats)}) to relocalize")
        best = None
        for kf in reversed(self.map_.keyframes):
            qi, ti = match_descriptors(feats.descriptors, kf.descriptors)
            pnp = pnp_ransac(self.map_.points[kf.point_ids[ti]], feats.uv[qi], frame.K,
                             min_inliers=self.relocalization_inliers, iterations=200)
            if pnp is not None and (best is None or pnp.n_inliers > best[0].n_inliers):
                best = (pnp, len(qi), qi[pnp.inliers], kf.point_ids[ti[pnp.inliers]])
        if best is None:
            return self._lost(feats, 0, 0, "lost: no keyframe matched")
        pnp, n_matches, f_idx, p_idx = best
        T = refine_pose_rgbd(pnp.T_world_camera, self.map_.points[p_idx], feats.uv[f_idx],
                             depth_at(frame.depth, feats.uv[f_idx]), frame.K,
                             sigma_px=feats.sigma_px[f_idx])
        self._set_pose(T, reset_velocity=True)
        return TrackResult(TrackState.RELOCALIZED, T.copy(), len(feats), n_matches,
                           pnp.n_inliers)

    # -- mapping --------------------------------------------------------------------------
    def _need_keyframe(self, T: NDArray, n_inliers: int) -> bool:
        if n_inliers < self.keyframe_inlier_ratio * self._kf_inliers:
            return True
        d = pose_distance(T, self.map_.keyframe_poses())
        return bool(d.min() > self.keyframe_distance_m)

    def _add_keyframe(self, frame: RGBDFrame, feats: Features, T: NDArray, f_idx: NDArray,
                      p_idx: NDArray, *, fixed: bool = False) -> NDArray:
        """Make a keyframe from tracked matches (f_idx -> p_idx) and new points; returns
        its pose after local BA."""
        depth = depth_at(frame.depth, feats.uv)
        new = np.setdiff1d(np.flatnonzero(np.isfinite(depth)), f_idx)
        new = new[:self.max_new_points]                    # ORB orders by response
        X = backproject(feats.uv[new], depth[new], frame.K) @ T[:3, :3].T + T[:3, 3]
        new_ids = self.map_.add_points(X, feats.descriptors[new])
        self.map_.set_descriptors(p_idx, feats.descriptors[f_idx])   # latest view of tracked points
        obs = np.concatenate([f_idx, new])
        kf = Keyframe(len(self.map_.keyframes), T.copy(), np.concatenate([p_idx, new_ids]),
                      feats.uv[obs], depth[obs], feats.descriptors[obs], fixed)
        self.map_.add_keyframe(kf)
        if self.ba_window > 0 and len(self.map_.keyframes) > 1 and not fixed:
            self._local_ba(kf, frame.K)
        return kf.T_world_camera

    def _local_ba(self, kf: Keyframe, K: NDArray) -> None:
        window = self.map_.nearest_keyframes(kf.T_world_camera, self.ba_window)
        points = self.map_.local_points(window)
        others = [k for k in self.map_.nearest_keyframes(kf.T_world_camera,
                                                         self.ba_window + self.n_local_keyframes)
                  if k not in window]
        anchor = self.map_.keyframes[0]
        if anchor not in window and anchor not in others:
            others.append(anchor)
        members = window + others
        fixed = np.array([k.fixed or k not in window for k in members])
        pose_idx, point_idx, uv, depth = [], [], [], []
        counts = np.bincount(np.concatenate([k.point_ids for k in members]),
                             minlength=self.map_.n_points)
        points = points[counts[points] >= 2]               # a point seen once moves freely
        if len(points) > self.ba_max_points:                # the most observed ones
            points = np.sort(points[np.argsort(-counts[points], kind="stable")[:self.ba_max_points]])
        if len(points) < self.min_inliers:
            return
        local = np.full(self.map_.n_points, -1)
        local[points] = np.arange(len(points))
        for i, k in enumerate(members):
            sel = local[k.point_ids] >= 0
            pose_idx.append(np.full(sel.sum(), i))
            point_idx.append(local[k.point_ids[sel]])
            uv.append(k.uv[sel])
            depth.append(k.depth[sel])
        res = local_bundle_adjustment(
            invert(np.array([k.T_world_camera for k in members])), self.map_.points[points],
            np.concatenate(pose_idx), np.concatenate(point_idx), np.concatenate(uv),
            np.concatenate(depth), K, fixed, max_evaluations=self.ba_evaluations)
        T_wc = invert(res.T_camera_world)
        for i, k in enumerate(members):
            if not fixed[i]:
                k.T_world_camera = T_wc[i]
        self.map_.set_points(points, res.points)

    def trajectory(self) -> NDArray[np.float64]:
        """Poses of all frames so far, shape (n_frames, 4, 4), NaN where none was given."""
        return trajectory_poses(self.trajectory_)
