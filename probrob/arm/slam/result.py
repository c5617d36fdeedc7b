"""What a tracker reports per frame: a state (never a silent wrong pose) and the pose."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence
from enum import Enum

import numpy as np
from numpy.typing import NDArray

__all__ = ["TrackState", "TrackResult", "trajectory_poses"]


class TrackState(Enum):
    """Tracking state of one frame."""

    WAITING_FOR_ANCHOR = "waiting_for_anchor"   #: no ChArUco board seen yet: no pose
    ANCHORED = "anchored"                       #: pose from the board (first frame)
    TRACKING = "tracking"                       #: pose from PnP against the map / last frame
    LOST = "lost"                               #: too few features or inliers: no pose
    RELOCALIZED = "relocalized"                 #: found again (keyframes, or the board for VO)


@dataclass(frozen=True, eq=False)
class TrackResult:
    """One frame's outcome.

    Attributes
    ----------
    state : TrackState
    T_world_camera : ndarray of shape (4, 4) or None
        Camera pose in the SLAM world (the robot base frame, via the ChArUco anchor);
        None unless :attr:`ok`.
    n_features : int
        ORB keypoints found.
    n_matches : int
        Descriptor matches given to PnP.
    n_inliers : int
        PnP inliers (board corners when anchored).
    keyframe : bool
        A keyframe was made from this frame.
    reason : str
        Why the state is what it is (``""`` when tracking).
    """

    state: TrackState
    T_world_camera: NDArray[np.float64] | None
    n_features: int = 0
    n_matches: int = 0
    n_inliers: int = 0
    keyframe: bool = False
    reason: str = ""

    @property
    def ok(self) -> bool:
        """A pose is given (anchored, tracking or relocalized)."""
        return self.state in (TrackState.ANCHORED, TrackState.TRACKING, TrackState.RELOCALIZED)


def trajectory_poses(results: Sequence[TrackResult]) -> NDArray[np.float64]:
    """The camera poses of ``results``, shape (n_frames, 4, 4), NaN where a frame gave none."""
    out = np.full((len(results), 4, 4), np.nan)
    for i, r in enumerate(results):
        if r.ok:
            out[i] = r.T_world_camera
    return out
