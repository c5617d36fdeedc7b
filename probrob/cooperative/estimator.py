"""The cooperative scheme behind the :class:`~probrob.core.Estimator` interface.

Wang et al.'s method is a one-shot estimate, not a filter: a static team takes one RGB-D
view per robot and :func:`~probrob.cooperative.team.localize_team` turns the views into
the poses of the robots in the reference robot's frame. :class:`CooperativeLocalizer`
wraps it so that ``probrob compare`` runs it beside its baselines on recorded episodes:

* ``update(TeamObservation)`` runs the whole scheme on the team's views; a robot it does
  not place keeps the pose it had (the prior after a move, its last pose while the team
  stands still);
* ``predict(TeamMotion.MOVED)`` forgets the poses (the robots moved: back to the prior),
  ``predict(TeamMotion.STATIC)`` keeps them;
* a view without one usable depth pixel (empty, all zero, NaN or inf) takes no part in the
  scheme; without the reference robot's view, or with fewer than two usable views, the
  update is skipped (a predict-only step): the estimate is kept and its ``info`` says why;
* the state is the stacked poses of robots 1..N-1 in robot 0's camera frame, then one
  localized flag per robot (see :func:`team_state_layout`).

A robot the dependency tree does not reach keeps the prior (mean 0, ``prior_std_m`` and
``prior_std_rad``) and the flag 0: it is reported disconnected, never given a pose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probrob.cooperative.frames import DepthFrame
from probrob.cooperative.icp import BidirectionalICP, ForwardICP, ProjectiveICP
from probrob.cooperative.point_to_point import PointToPointICP
from probrob.cooperative.team import TeamLocalization, localize_team
from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.core.se3 import pose_to_vector
from probrob.geometry.camera import check_camera_matrix

__all__ = ["TeamMotion", "Refinement", "TeamObservation", "TeamBelief", "CooperativeLocalizer",
           "team_state_layout"]


class TeamMotion(str, Enum):
    """The control between two snapshots of a team."""

    STATIC = "static"       # nobody moved: the poses stand
    MOVED = "moved"         # the robots moved: the poses are forgotten


class Refinement(str, Enum):
    """How the relative pose of a tree edge is refined after RANSAC."""

    BIDIRECTIONAL = "bidirectional"     # the paper's: BidirectionalICP
    FORWARD = "forward"                 # ForwardICP
    POINT_TO_POINT = "point_to_point"   # PointToPointICP
    NONE = "none"                       # RANSAC only

    def icp(self) -> ProjectiveICP | None:
        """A new ICP object of this kind (default parameters); None for ``NONE``."""
        return {Refinement.BIDIRECTIONAL: BidirectionalICP, Refinement.FORWARD: ForwardICP,
                Refinement.POINT_TO_POINT: PointToPointICP}.get(self, lambda: None)()


@dataclass(frozen=True, eq=False)
class TeamObservation:
    """One RGB-D view per robot of the team, robot 0 being the reference.

    Attributes
    ----------
    rgb : tuple of n ndarrays of shape (H, W, 3), uint8
    depth : tuple of n ndarrays of shape (H, W), float
        Metres along the optical axis; 0, NaN or inf where the sensor gave no depth.
    K : tuple of n ndarrays of shape (3, 3)
        Calibrated intrinsics of each robot's camera.
    """

    rgb: tuple[NDArray[np.uint8], ...]
    depth: tuple[NDArray[np.floating], ...]
    K: tuple[NDArray[np.float64], ...]

    @property
    def n_robots(self) -> int:
        return len(self.depth)


def _check_observation(observation: Any, n_robots: int) -> TeamObservation:
    if not isinstance(observation, TeamObservation):
        raise ValueError(f"observation: expected a TeamObservation or None, got "
                         f"{type(observation).__name__}")
    n = observation.n_robots
    if not 2 <= n <= n_robots or len(observation.rgb) != n or len(observation.K) != n:
        raise ValueError(f"observation: expected 2..{n_robots} robots with one rgb, depth and K "
                         f"each, got {len(observation.rgb)}, {n} and {len(observation.K)}")
    for i, (rgb, depth, K) in enumerate(zip(observation.rgb, observation.depth, observation.K)):
        rgb, depth = np.asarray(rgb), np.asarray(depth)
        if depth.ndim != 2 or rgb.shape != (*depth.shape, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"observation.rgb[{i}]/depth[{i}]: expected a uint8 (H, W, 3) image "
                             f"and an (H, W) depth image, got {rgb.dtype} {rgb.shape} and "
                             f"{depth.shape}")
        check_camera_matrix(K, f"observation.K[{i}]")
    return observation


def _depth_frame(depth: Any, K: Any) -> DepthFrame | None:
    """The view's :class:`DepthFrame`, or None when it has no usable pixel (an empty image,
    or depth that is zero, NaN or inf everywhere): such a view cannot place its robot."""
    d = np.asarray(depth, dtype=np.float64)
    if d.size == 0 or not np.any(np.isfinite(d) & (d > 0)):
        return None
    frame = DepthFrame.from_depth(np.nan_to_num(d, nan=0.0), K)
    return frame if frame.n_valid > 0 else None


def team_state_layout(n_robots: int) -> dict[str, slice]:
    """Where things are in the state of an ``n_robots`` team.

    ``state[6 (i-1) : 6 i]`` is ``(t_x, t_y, t_z, r_x, r_y, r_z)`` of robot i's camera in
    robot 0's camera frame (metres; rotation vector, radians) for i = 1..n-1, and
    ``state[6 (n-1) + i - 1]`` is 1.0 if robot i was localized, else 0.0.
    """
    m = n_robots - 1
    return {"poses": slice(0, 6 * m), "localized": slice(6 * m, 7 * m)}


@dataclass(frozen=True, eq=False)
class TeamBelief(GaussianBelief):
    """A Gaussian over the stacked poses, with what the scheme found out about the team.

    Attributes
    ----------
    localized : tuple of bool
        Robots 1..n-1: reached by the dependency tree (in the last update that placed them).
    parent : tuple of int
        Robots 0..n-1: the robot whose relative pose located this one (-1: the root, a
        disconnected robot, or no views yet).
    unusable : tuple of int
        Robots whose view in the last update had no usable depth pixel.
    skipped : str or None
        Why the last update did not run the scheme (None: it ran, or no update yet).
    """

    localized: tuple[bool, ...] = ()
    parent: tuple[int, ...] = ()
    unusable: tuple[int, ...] = ()
    skipped: str | None = None

    def log_prob(self, state: Any) -> float:
        """Gaussian log density of the poses; a whole state vector (flags last) is accepted."""
        s = np.asarray(state, dtype=np.float64).reshape(-1)
        if s.size == 7 * self.dim // 6:
            s = s[:self.dim]
        return super().log_prob(s)


class CooperativeLocalizer(Estimator):
    """Poses of a robot team from one RGB-D view per robot (Wang et al. 2015).

    Parameters
    ----------
    n_robots : int
        Team size N >= 2 (robot 0 is the reference); an observation may hold fewer robots
        (robots 0..n-1), the others stay unlocalized.
    refinement : Refinement or str
        ICP variant of the tree edges (``"none"``: RANSAC only).
    min_overlap : float
        Edges of the dependency graph with a smaller overlap ratio are not used.
    n_features : int
        ORB features per image for neighbour detection.
    prior_std_m, prior_std_rad : float
        Standard deviations of the prior (mean 0): the "don't know" of an unlocalized robot.
    pose_std_m, pose_std_rad : float
        Nominal standard deviations given to a localized robot's pose (the scheme gives a
        point estimate, not a covariance).

    Attributes
    ----------
    result_ : TeamLocalization or None
        The scheme's run of the last update (tree, overlaps, per-edge ICP results); None
        before the first update.

    References
    ----------
    X. Wang, Y. A. Sekercioglu, T. Drummond, "Vision-Based Cooperative Pose Estimation for
    Localization in Multi-Robot Systems Equipped with RGB-D Cameras", Robotics 4(1), 2015.
    """

    #: NaN (and 0, and inf) in a depth image mean "no depth at this pixel" (see
    #: TeamObservation), not an error.
    _probrob_tags = {"allow_nonfinite": ("depth",)}

    def __init__(self, n_robots: int, refinement: Refinement | str = Refinement.BIDIRECTIONAL,
                 *, min_overlap: float = 0.05, n_features: int = 2000, prior_std_m: float = 10.0,
                 prior_std_rad: float = np.pi, pose_std_m: float = 0.02,
                 pose_std_rad: float = 0.03) -> None:
        self.n_robots = n_robots
        self.refinement = refinement
        self.min_overlap = min_overlap
        self.n_features = n_features
        self.prior_std_m = prior_std_m
        self.prior_std_rad = prior_std_rad
        self.pose_std_m = pose_std_m
        self.pose_std_rad = pose_std_rad

    @property
    def state_dim(self) -> int:  # type: ignore[override]
        return 7 * (int(self.n_robots) - 1)

    # -- the loop -------------------------------------------------------------------------
    def _prior(self) -> TeamBelief:
        m = int(self.n_robots) - 1
        std = np.tile([self.prior_std_m] * 3 + [self.prior_std_rad] * 3, m)
        return TeamBelief(np.zeros(6 * m), np.diag(std ** 2), (False,) * m, (-1,) * (m + 1))

    def _reset(self, prior: Any, rng: np.random.Generator) -> TeamBelief:
        n = self.n_robots
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"n_robots: expected an int >= 2, got {n!r}")
        Refinement(self.refinement)
        for name in ("prior_std_m", "prior_std_rad", "pose_std_m", "pose_std_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        if prior is not None:
            raise ValueError("prior: expected None (the team starts unlocalized)")
        self.result_: TeamLocalization | None = None
        return self._prior()

    def _predict(self, control: Any) -> TeamBelief:
        try:
            motion = TeamMotion(control)
        except ValueError:
            raise ValueError(f"control: expected a TeamMotion ('static' or 'moved'), got "
                             f"{control!r}") from None
        if motion is TeamMotion.MOVED:
            return self._prior()
        b = self.belief_                                   # the poses stand; the flags of
        return b if not (b.unusable or b.skipped) else replace(b, unusable=(), skipped=None)

    def _update(self, observation: Any) -> TeamBelief:
        obs = _check_observation(observation, int(self.n_robots))
        frames = [_depth_frame(d, K) for d, K in zip(obs.depth, obs.K)]
        usable = [i for i, f in enumerate(frames) if f is not None]
        unusable = tuple(i for i, f in enumerate(frames) if f is None)
        b = self.belief_
        if 0 not in usable or len(usable) < 2:             # predict-only: keep what we know
            why = ("the reference robot 0's view has no usable depth" if 0 not in usable
                   else "fewer than two views have usable depth")
            return replace(b, unusable=unusable, skipped=f"{why} (robots {list(unusable)}: "
                           "empty, zero, NaN or inf depth)")
        result = localize_team([obs.rgb[i] for i in usable], [frames[i] for i in usable],
                               self.rng_, root=0, icp=Refinement(self.refinement).icp(),
                               min_overlap=self.min_overlap, n_features=self.n_features)
        mean, cov = b.mean(), b.cov()                      # robots not placed keep theirs
        localized, parent = list(b.localized), list(b.parent)
        pose_var = np.r_[[self.pose_std_m ** 2] * 3, [self.pose_std_rad ** 2] * 3]
        for k, T in result.poses.poses.items():
            i = usable[k]
            if i == 0:
                continue
            j = slice(6 * (i - 1), 6 * i)
            mean[j] = pose_to_vector(T)
            cov[j, :] = cov[:, j] = 0.0
            cov[j, j] = np.diag(pose_var)
            localized[i - 1] = True
            parent[i] = usable[result.tree.parent[k]]
        self.result_ = result
        return TeamBelief(mean, cov, tuple(localized), tuple(parent), unusable)

    def estimate(self) -> Estimate:
        """The stacked poses and localized flags (:func:`team_state_layout`).

        ``info``: ``localized`` and ``parent`` (see :class:`TeamBelief`),
        ``unusable_views`` (robots whose view in this step's update had no usable depth)
        and ``update_skipped`` (why the update was a predict-only step, else None).
        """
        b = self.belief_
        state = np.r_[b.mean_, np.asarray(b.localized, dtype=np.float64)]
        return Estimate(state=state, spread=b.spread(), belief=b,
                        info={"localized": b.localized, "parent": b.parent,
                              "unusable_views": b.unusable, "update_skipped": b.skipped})
