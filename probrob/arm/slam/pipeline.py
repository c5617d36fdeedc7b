"""The whole eye-in-hand estimator on RGB-D frames: tracker -> camera pose -> flange -> LM IK.

Per frame (the paper's fig. 1): the tracker (:class:`~probrob.arm.slam.tracker.RGBDSlam`,
or the :class:`~probrob.arm.slam.vo.FrameToFrameVO` baseline) gives T_base_camera, anchored
on the base-plate board; :class:`~probrob.arm.estimator.CameraIKEstimator` turns
T_base_flange = T_base_camera T_flange_camera^-1 into joints by the warm-started LM of
eqs. (1)-(2); optionally :class:`~probrob.arm.kalman.JointKalmanFilter` fuses those joints
with a constant-velocity model (the control is the time step dt). A frame the tracker
cannot place (no board yet, tracking lost) or an IK failure leaves the belief as it was
(predicted, with the filter): the estimate's ``info`` says why, never a silent wrong pose.
"""

from __future__ import annotations

import numpy as np

from probrob.arm.charuco import CharucoSpec
from probrob.arm.estimator import CameraIKEstimator, JointSpaceEstimator
from probrob.arm.kalman import JointKalmanFilter
from probrob.arm.slam.result import TrackState
from probrob.arm.slam.rgbd import RGBDFrame
from probrob.arm.slam.tracker import RGBDSlam
from probrob.arm.slam.vo import FrameToFrameVO
from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate
from probrob.geometry.dh import IRB120, DHTable

__all__ = ["VisualJointEstimator", "TRACKERS"]

#: tracker keyword -> class.
TRACKERS = {"slam": RGBDSlam, "vo": FrameToFrameVO}


class VisualJointEstimator(JointSpaceEstimator):
    """Joint angles from the flange camera's RGB-D frames.

    Parameters
    ----------
    board : CharucoSpec
        The base-plate board.
    T_base_board : array_like of shape (4, 4)
        Its pose in the base frame (calibration; may be wrong on purpose).
    T_flange_camera : array_like of shape (4, 4)
        The camera on the flange (hand-eye calibration).
    dh : DHTable
    tracker : {"slam", "vo"}
    kalman : bool
        Fuse the IK joints with :class:`JointKalmanFilter` (then ``predict(dt)`` needs the
        time step in seconds; without the filter ``predict`` ignores its control).
    translation_std, rotation_std : float
        Camera-pose noise for the IK belief (m, rad).
    acceleration_std, measurement_std : float
        The filter's white-noise acceleration and IK-joint noise (see JointKalmanFilter).
    n_features : int
        ORB keypoints per frame.

    Attributes
    ----------
    belief_ : GaussianBelief over the n joints
    tracker_ : RGBDSlam or FrameToFrameVO
    ik_ : CameraIKEstimator
    kf_ : JointKalmanFilter or None
    last_track_ : TrackResult or None
    """

    _probrob_tags = {"deterministic": True}

    def __init__(self, board: CharucoSpec, T_base_board, T_flange_camera, dh: DHTable = IRB120,
                 tracker: str = "slam", kalman: bool = False, translation_std: float = 0.003,
                 rotation_std: float = 0.005, acceleration_std: float = 1.0,
                 measurement_std: float = 0.01, n_features: int = 1000):
        self.board = board
        self.T_base_board = T_base_board
        self.T_flange_camera = T_flange_camera
        self.dh = dh
        self.tracker = tracker
        self.kalman = kalman
        self.translation_std = translation_std
        self.rotation_std = rotation_std
        self.acceleration_std = acceleration_std
        self.measurement_std = measurement_std
        self.n_features = n_features

    def _reset(self, prior, rng) -> GaussianBelief:
        if self.tracker not in TRACKERS:
            raise ValueError(f"tracker: expected one of {sorted(TRACKERS)}, got {self.tracker!r}")
        if prior is not None:
            raise ValueError("prior: expected None (the first pose comes from the ChArUco board)")
        tracker = TRACKERS[self.tracker](self.board, self.T_base_board, n_features=self.n_features)
        ik = CameraIKEstimator(self.dh, self.T_flange_camera, self.translation_std,
                               self.rotation_std).reset()
        kf = None
        if self.kalman:
            kf = JointKalmanFilter(self.dh.n_joints, self.acceleration_std,
                                   self.measurement_std).reset()
        self.tracker_, self.ik_, self.kf_ = tracker, ik, kf
        self.last_track_ = None
        return self._joint_belief()

    def _joint_belief(self) -> GaussianBelief:
        if self.kf_ is None:
            return self.ik_.belief_
        n = self.dh.n_joints
        b = self.kf_.belief_
        return GaussianBelief(b.mean_[:n], b.cov_[:n, :n])

    def _predict(self, control) -> GaussianBelief:
        if self.kf_ is None:
            return self.belief_                          # the paper's IK: no motion model
        self.kf_.predict(control)
        return self._joint_belief()

    def _update(self, observation) -> GaussianBelief:
        if not isinstance(observation, RGBDFrame):
            raise ValueError(f"observation: expected an RGBDFrame (rgb, depth, K) or None, got "
                             f"{type(observation).__name__}")
        result = self.tracker_.track(observation)
        self.last_track_ = result
        if not result.ok:
            return self.belief_
        self.ik_.update(result.T_world_camera)
        if not self.ik_.last_ik_.success:
            return self.belief_
        if self.kf_ is not None:
            self.kf_.update(self.ik_.belief_.mean_)
        return self._joint_belief()

    def estimate(self) -> Estimate:
        """The joints (n,), their covariance; ``info``: track state, inliers, IK outcome."""
        self._check_is_reset("estimate")
        b = self.belief_
        r = self.last_track_
        ik = self.ik_.last_ik_
        info = {"track_state": None if r is None else r.state.value,
                "tracking_ok": None if r is None else r.ok,
                "n_inliers": None if r is None else r.n_inliers,
                "ik_success": None if ik is None else ik.success,
                "lost": r is not None and r.state == TrackState.LOST}
        return Estimate(b.mean(), b.cov(), b.spread(), belief=b, info=info)
