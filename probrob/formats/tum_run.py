"""The arm's RGB-D SLAM front end (or frame-to-frame VO) on a TUM sequence, with ATE / RPE.

The tracker (:class:`~probrob.arm.slam.RGBDSlam`, :class:`~probrob.arm.slam.FrameToFrameVO`)
runs on every associated frame of the sequence. Its first pose comes from

* the ChArUco board when ``camera.json`` names one (probrob's arm-cell export): the
  trajectory is then in the robot base frame, the ground truth's;
* otherwise :class:`FirstFrameAnchor`: the first frame is the world origin (a sequence
  recorded elsewhere has no board); ATE aligns the trajectories and RPE needs no common
  frame, so both are as meaningful as with the board.

Frames the tracker cannot place (lost) have no pose in the estimate, as a SLAM system's
output file leaves them out; the errors are those of :mod:`probrob.formats.trajectory_metrics`
(evo's association, ``--align`` ATE, delta-1 RPE).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid
from probrob.formats.errors import FormatError
from probrob.formats.trajectory_metrics import EVO_MAX_DIFF, TrajectoryErrors, trajectory_errors
from probrob.formats.tum import Trajectory, TumSequence, read_sequence, write_trajectory

__all__ = ["FirstFrameAnchor", "SequenceRun", "run_sequence", "make_tracker"]


class FirstFrameAnchor:
    """The first call gives ``T_world_camera`` (default the identity), every later call
    none: the anchor of a sequence without a ChArUco board.

    Parameters
    ----------
    T_world_camera : array_like of shape (4, 4), optional
    """

    def __init__(self, T_world_camera: ArrayLike | None = None) -> None:
        T = np.eye(4) if T_world_camera is None else check_rigid(T_world_camera,
                                                                  "T_world_camera")
        if T.shape != (4, 4):
            raise ValueError(f"T_world_camera: expected one 4x4 transform, got {T.shape}")
        self.T_world_camera = T
        self.used_ = False

    def camera_pose(self, gray: Any, K: Any, depth: Any = None) -> tuple[NDArray | None, int]:
        """``(T_world_camera, 0)`` the first time, then ``(None, 0)``."""
        if self.used_:
            return None, 0
        self.used_ = True
        return self.T_world_camera.copy(), 0


def _board_anchor(seq: TumSequence) -> Any | None:
    """A BoardAnchor from ``camera.json``'s ``board`` and ``T_base_board``, if both are there."""
    from probrob.arm.charuco import CharucoSpec
    from probrob.arm.slam import BoardAnchor

    cam = seq.camera
    if "board" not in cam:
        return None
    path = seq.root / "camera.json"
    if "T_base_board" not in cam:
        raise FormatError(path, "T_base_board", "missing (a board needs its pose)")
    b = cam["board"]
    try:
        spec = CharucoSpec(int(b["squares_x"]), int(b["squares_y"]), float(b["square_length"]),
                           float(b["marker_length"]), str(b["dictionary"]))
        return BoardAnchor(spec, np.array(cam["T_base_board"], dtype=np.float64))
    except (KeyError, TypeError, ValueError) as err:
        raise FormatError(path, "board", f"expected squares_x, squares_y, square_length, "
                                         f"marker_length, dictionary and a rigid T_base_board "
                                         f"({err})") from None


def make_tracker(seq: TumSequence, tracker: str = "slam", *, n_features: int = 1000,
                 use_board: bool = True) -> Any:
    """The tracker for ``seq``: anchored on the board of ``camera.json`` if there is one
    (and ``use_board``), else on the first frame."""
    from probrob.arm.slam import TRACKERS

    if tracker not in TRACKERS:
        raise ValueError(f"tracker: expected one of {sorted(TRACKERS)}, got {tracker!r}")
    anchor = _board_anchor(seq) if use_board else None
    return TRACKERS[tracker](None, None, n_features=n_features,
                             anchor=anchor if anchor is not None else FirstFrameAnchor())


@dataclass(frozen=True, eq=False)
class SequenceRun:
    """A tracker's run on a sequence.

    Attributes
    ----------
    estimate : Trajectory
        The poses of the frames the tracker placed.
    states : tuple of str
        Every frame's :class:`~probrob.arm.slam.TrackState` value.
    errors : TrajectoryErrors or None
        Against the sequence's ground truth (None without one).
    anchor : str
        ``"board"`` or ``"first_frame"``.
    note : str
        Why there are no errors although there is a ground truth (too few associated poses,
        collinear positions), else ``""``.
    """

    estimate: Trajectory
    states: tuple[str, ...]
    errors: TrajectoryErrors | None
    anchor: str
    note: str = ""

    def summary(self) -> dict[str, Any]:
        """JSON-able: frame counts, the anchor and the errors."""
        out: dict[str, Any] = {"n_frames": len(self.states), "n_posed": len(self.estimate),
                               "n_lost": self.states.count("lost"), "anchor": self.anchor}
        if self.errors is not None:
            out.update(self.errors.as_dict())
        if self.note:
            out["note"] = self.note
        return out


def run_sequence(sequence: TumSequence | str | os.PathLike, tracker: str = "slam", *,
                 n_features: int = 1000, use_board: bool = True, K: ArrayLike | None = None,
                 max_diff: float = EVO_MAX_DIFF,
                 estimate_out: str | os.PathLike | None = None) -> SequenceRun:
    """Track every frame of a TUM sequence; ATE / RPE against its ground truth.

    Parameters
    ----------
    sequence : TumSequence or path
    tracker : {"slam", "vo"}
    K : array_like of shape (3, 3), optional
        The camera matrix when the folder has no ``camera.json``.
    max_diff : float
        Association of estimate and ground truth (s; evo's default).
    estimate_out : path, optional
        Write the estimate there (TUM trajectory format, for evo).
    """
    from probrob.arm.slam import RGBDFrame

    seq = sequence if isinstance(sequence, TumSequence) else read_sequence(sequence, K=K)
    rgbs, depths = seq.load()                       # every image checked before tracking
    trk = make_tracker(seq, tracker, n_features=n_features, use_board=use_board)
    anchor = "first_frame" if isinstance(trk.anchor, FirstFrameAnchor) else "board"
    stamps, poses, states = [], [], []
    for t, rgb, depth in zip(seq.timestamps, rgbs, depths):
        result = trk.track(RGBDFrame(rgb, depth, seq.K))
        states.append(result.state.value)
        if result.ok:
            stamps.append(t)
            poses.append(result.T_world_camera)
    if not poses:
        raise ValueError(f"sequence: the {tracker} tracker placed no frame of {seq.root} "
                         f"(anchor: {anchor})")
    estimate = Trajectory(np.array(stamps), np.array(poses))
    if estimate_out is not None:
        write_trajectory(Path(estimate_out), estimate,
                         header=f"estimate of probrob's {tracker} tracker on {seq.root.name}\n"
                                f"timestamp tx ty tz qx qy qz qw")
    errors, note = None, ""
    if seq.groundtruth is not None:
        try:
            errors = trajectory_errors(seq.groundtruth, estimate, max_diff=max_diff)
        except ValueError as err:                   # too few poses, or collinear ones
            note = f"no ATE / RPE: {err}"
    return SequenceRun(estimate, tuple(states), errors, anchor, note)
