"""probrob.arm.slam: the RGB-D visual SLAM front end of the eye-in-hand estimator.

* :class:`~probrob.arm.slam.tracker.RGBDSlam` -- ORB features, PnP-RANSAC against a local
  map of keyframes, local bundle adjustment, tracking-lost flag and relocalization, all
  anchored on the base-plate ChArUco board (:class:`~probrob.arm.slam.anchor.BoardAnchor`).
* :class:`~probrob.arm.slam.vo.FrameToFrameVO` -- the baseline without a map.
* :class:`~probrob.arm.slam.pipeline.VisualJointEstimator` -- frames -> tracker -> flange
  -> the paper's LM IK (and optionally a joint Kalman filter): an Estimator on RGB-D frames.
* :mod:`~probrob.arm.slam.synthetic` (a textured plane rendered without PyBullet) and
  :mod:`~probrob.arm.slam.bench` (the tracking rate at 640 x 480).
* Building blocks: :mod:`~probrob.arm.slam.rgbd` (frames, back-projection),
  :mod:`~probrob.arm.slam.features` (ORB, matching), :mod:`~probrob.arm.slam.pnp`,
  :mod:`~probrob.arm.slam.bundle`, :mod:`~probrob.arm.slam.keyframes`.

Poses are T_world_camera with world = the robot base frame. OpenCV, numpy and scipy only.
"""

from probrob.arm.slam.anchor import BoardAnchor
from probrob.arm.slam.bundle import BundleResult, bundle_residuals, local_bundle_adjustment
from probrob.arm.slam.features import Features, OrbExtractor, match_descriptors
from probrob.arm.slam.keyframes import Keyframe, SlamMap, pose_distance
from probrob.arm.slam.pipeline import TRACKERS, VisualJointEstimator
from probrob.arm.slam.pnp import PnPResult, pnp_ransac, refine_pose_rgbd
from probrob.arm.slam.result import TrackResult, TrackState
from probrob.arm.slam.rgbd import RGBDFrame, backproject, depth_at
from probrob.arm.slam.tracker import RGBDSlam
from probrob.arm.slam.vo import FrameToFrameVO

__all__ = ["RGBDFrame", "backproject", "depth_at", "Features", "OrbExtractor",
           "match_descriptors", "PnPResult", "pnp_ransac", "BundleResult",
           "bundle_residuals", "local_bundle_adjustment", "Keyframe", "SlamMap",
           "pose_distance", "TrackState", "TrackResult", "BoardAnchor", "RGBDSlam",
           "FrameToFrameVO", "VisualJointEstimator", "TRACKERS", "refine_pose_rgbd"]
