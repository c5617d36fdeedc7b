"""The recovery's state as an Estimator: the workpiece pose and the faults the indicators report.

Blessing, Lanser and Zierl, "Vision-based handling with a mobile robot", Figs. 2 and 7:
after every image the object recognition unit localises the workpiece, the fault-detection
indicators analyse the image and the result, and a decision says whether the pose is
reliable enough to grasp. :class:`RecoveryEstimator` keeps that state as its belief
(:class:`RecoveryBelief`); a policy (:mod:`probrob.recovery.policies`) chooses what to do
about it.

* ``update(ImageObservation)``: recognition and localisation of the image
  (:func:`~probrob.recovery.observations.localise_observation`), the indicators and the
  decision (:func:`~probrob.recovery.planner.decide`). A verified pose becomes the pose
  belief ``N(x, Sigma)``, ``x = (t, rotvec)`` of ``T_camera_object`` and ``Sigma`` the
  refinement's ``sigma^2 (J' J)^-1`` (:func:`~probrob.recovery.pose.refine_pose`). Every
  image is recognised from scratch (the hypotheses come from its own lines, sec. "3D Pose
  Estimation"), so the previous pose is not fused in: the pose is that of the latest
  verified image. An image without a verified pose leaves the pose as it was and sets
  ``recognised`` to False.
* ``predict(ExecutedAction)``: the action the robot carried out, i.e. the camera request
  now in effect and the known camera motion ``T_new_old`` (arm kinematics and hand-eye
  calibration). The pose moves with the camera,

      t' = R_m t + p_m,   r' = log(R_m Exp(r)),
      Sigma' = J Sigma J' + motion_cov,   J = diag(R_m, J_r(r')^-1 J_r(r))

  (``J_r`` the right Jacobian of SO(3)); ``motion_cov`` is the move's own uncertainty.
* ``estimate()``: the pose ``(t, rotvec)`` and its covariance; ``info`` says whether the
  latest image was recognised, whether it is reliable, which faults are suspected, the
  pose as a 4x4 transform and the localisation's status.

Uncertainty where the refinement gives none: a covariance that is not finite (fewer than
four matches, a singular ``J' J``) or not positive semi-definite (rounding in an
ill-conditioned inverse) is replaced by the prior's covariance: the image verified a pose
but says nothing trustworthy about how well it fixes it, so the estimator claims no more
than it knew before any image.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.core.se3 import check_rigid, pose_to_vector, so3_left_jacobian, vector_to_pose
from probrob.recovery.indicators import FaultKind, Thresholds
from probrob.recovery.localisation import Localisation
from probrob.recovery.observations import ImageObservation, localise_observation, readonly_transform
from probrob.recovery.planner import (Decision, Observation, PerceptionRequest, RecoveryAction, RecoveryOperator,
                                      decide)
from probrob.recovery.recognition import ViewModel

__all__ = ["ExecutedAction", "RecoveryBelief", "RecoveryEstimator", "DEFAULT_PRIOR", "move_pose"]

#: before any image: a part somewhere about 0.6 m in front of the camera, any orientation
DEFAULT_PRIOR = GaussianBelief(np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0]),
                               np.diag([0.3 ** 2] * 3 + [np.pi ** 2] * 3))


@dataclass(frozen=True, eq=False)
class ExecutedAction:
    """The control of :class:`RecoveryEstimator`: what the robot carried out.

    Attributes
    ----------
    request : PerceptionRequest
        The camera settings, viewpoint and processing now in effect.
    T_new_old : ndarray of shape (4, 4)
        The known camera motion from the old camera frame to the new one (identity when the
        camera did not move).
    action : RecoveryAction or None
        The recovery action executed (None: the robot guiding system's own request, e.g.
        the first one). Reporting is not an executed action.
    """

    request: PerceptionRequest
    T_new_old: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    action: RecoveryAction | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.request, PerceptionRequest):
            raise ValueError(f"request: expected a PerceptionRequest, got {type(self.request).__name__}")
        object.__setattr__(self, "T_new_old", readonly_transform(self.T_new_old, "T_new_old"))
        a = self.action
        if a is not None and not isinstance(a, RecoveryAction):
            raise ValueError(f"action: expected a RecoveryAction or None, got {type(a).__name__}")
        if a is not None and a.operator is RecoveryOperator.REPORT_EXTERNAL:
            raise ValueError("action: REPORT_EXTERNAL ends the episode, it is not executed")

    @classmethod
    def of(cls, action: RecoveryAction, T_new_old: ArrayLike | None = None) -> "ExecutedAction":
        """``action`` carried out, with the camera motion it made (identity if None)."""
        if not isinstance(action, RecoveryAction):
            raise ValueError(f"action: expected a RecoveryAction, got {type(action).__name__}")
        return cls(action.request, np.eye(4) if T_new_old is None else T_new_old, action)


@dataclass(frozen=True, eq=False)
class RecoveryBelief:
    """The workpiece pose and the fault hypotheses after the images so far.

    Attributes
    ----------
    pose : GaussianBelief
        Over ``(t, rotvec)`` of ``T_camera_object`` in the current camera frame (m, rad).
    recognised : bool
        Whether the latest image's localisation verified a pose.
    decision : Decision or None
        The latest image's decision: reliable, or the faults its indicators detected (None
        before the first image).
    localisation : Localisation or None
        The latest image's recognition result.
    request : PerceptionRequest or None
        The camera request in effect.
    initial_request : PerceptionRequest or None
        The request of the first image (the ladders' reference).
    actions : tuple of RecoveryAction
        The recovery actions executed so far, in order.
    n_images : int
        Images taken (motion stereo's second image not counted).
    """

    pose: GaussianBelief
    recognised: bool = False
    decision: Decision | None = None
    localisation: Localisation | None = None
    request: PerceptionRequest | None = None
    initial_request: PerceptionRequest | None = None
    actions: tuple[RecoveryAction, ...] = ()
    n_images: int = 0

    @property
    def dim(self) -> int:
        return 6

    def mean(self) -> NDArray[np.float64]:
        return self.pose.mean()

    def cov(self) -> NDArray[np.float64]:
        return self.pose.cov()

    def spread(self) -> float:
        return self.pose.spread()

    def log_prob(self, state: ArrayLike) -> float:
        return self.pose.log_prob(state)

    def is_normalized(self, atol: float = 1e-9) -> bool:
        return self.pose.is_normalized(atol)

    @property
    def T_camera_object(self) -> NDArray[np.float64]:
        """The pose's mean as a 4x4 transform."""
        return vector_to_pose(self.pose.mean_)

    @property
    def reliable(self) -> bool:
        """The latest image gave a pose reliable enough to grasp."""
        return self.decision is not None and self.decision.reliable

    @property
    def faults(self) -> tuple[FaultKind, ...]:
        """The faults the latest image's indicators detected."""
        return () if self.decision is None else self.decision.faults

    def ladder_steps(self) -> dict[str, int]:
        """Steps taken on each operator's ladder so far (``RecoveryAction.key[0]``)."""
        out: dict[str, int] = {}
        for a in self.actions:
            out[a.key[0]] = out.get(a.key[0], 0) + 1
        return out

    @property
    def n_camera_moves(self) -> int:
        return sum(a.operator is RecoveryOperator.MOVE_CAMERA for a in self.actions)


def move_pose(pose: GaussianBelief, T_new_old: ArrayLike, motion_cov: ArrayLike | None = None) -> GaussianBelief:
    """The pose belief seen from the moved camera (module docstring, ``predict``).

    Parameters
    ----------
    pose : GaussianBelief
        Over ``(t, rotvec)`` of ``T_old_object``.
    T_new_old : array_like of shape (4, 4)
    motion_cov : array_like of shape (6, 6), optional
        Added after the move.
    """
    M = check_rigid(T_new_old, "T_new_old")
    R_m = M[:3, :3]
    x = pose.mean_
    moved = pose_to_vector(M @ vector_to_pose(x))                        # t' = R_m t + p_m, R' = R_m R
    J = np.zeros((6, 6))
    J[:3, :3] = R_m                                                       # dt'/dt
    J_r_old = so3_left_jacobian(x[3:]).T                                  # J_r(r)
    J_r_new = so3_left_jacobian(moved[3:]).T                              # J_r(r')
    J[3:, 3:] = np.linalg.solve(J_r_new, J_r_old)                         # dr'/dr
    cov = J @ pose.cov_ @ J.T
    if motion_cov is not None:
        cov = cov + np.asarray(motion_cov, dtype=np.float64)
    return GaussianBelief(moved, cov)


def _usable_covariance(cov: NDArray[np.float64]) -> NDArray[np.float64] | None:
    c = np.asarray(cov, dtype=np.float64)
    if c.shape != (6, 6) or not np.all(np.isfinite(c)):
        return None
    c = 0.5 * (c + c.T)
    if np.linalg.eigvalsh(c).min() < -1e-9 * max(1.0, np.abs(c).max()):
        return None
    return c


class RecoveryEstimator(Estimator):
    """The recovery's state (module docstring); state ``(t, rotvec)`` of ``T_camera_object``.

    Parameters
    ----------
    view_model : ViewModel
        The workpiece the robot guiding system asked for.
    thresholds : Thresholds
        Of the fault indicators.
    motion_cov : array_like of shape (6, 6), optional
        Covariance a camera move adds to the pose (in the new camera's ``(t, rotvec)``);
        None: the move is known exactly.
    """

    state_dim = 6
    _probrob_tags = {"deterministic": True}

    def __init__(self, view_model: ViewModel, thresholds: Thresholds = Thresholds(),
                 motion_cov: ArrayLike | None = None):
        self.view_model = view_model
        self.thresholds = thresholds
        self.motion_cov = motion_cov

    def _reset(self, prior: Any, rng: np.random.Generator) -> RecoveryBelief:
        if not isinstance(self.view_model, ViewModel):
            raise ValueError(f"view_model: expected a ViewModel, got {type(self.view_model).__name__}")
        if not isinstance(self.thresholds, Thresholds):
            raise ValueError(f"thresholds: expected a Thresholds, got {type(self.thresholds).__name__}")
        if self.motion_cov is not None:
            GaussianBelief(np.zeros(6), self.motion_cov)                 # 6x6, symmetric, PSD
        prior = DEFAULT_PRIOR if prior is None else prior
        if not isinstance(prior, GaussianBelief) or prior.dim != 6:
            raise ValueError(f"prior: expected a 6-D GaussianBelief over (t, rotvec) or None, got {prior!r:.80}")
        self.prior_ = prior
        return RecoveryBelief(prior)

    def _predict(self, control: Any) -> RecoveryBelief:
        if not isinstance(control, ExecutedAction):
            raise ValueError(f"control: expected an ExecutedAction, got {type(control).__name__}")
        b: RecoveryBelief = self.belief_
        added = () if control.action is None else (control.action,)
        return replace(b, pose=move_pose(b.pose, control.T_new_old, self.motion_cov), request=control.request,
                       actions=b.actions + added)

    def _pose_of(self, loc: Localisation) -> GaussianBelief:
        cov = _usable_covariance(loc.pose.covariance)
        return GaussianBelief(pose_to_vector(loc.T_camera_object), self.prior_.cov_ if cov is None else cov)

    def _update(self, observation: Any) -> RecoveryBelief:
        if not isinstance(observation, ImageObservation):
            raise ValueError(f"observation: expected an ImageObservation or None, got {type(observation).__name__}")
        b: RecoveryBelief = self.belief_
        loc = localise_observation(observation, self.view_model)
        decision = decide(Observation(observation.image, loc, observation.context), self.thresholds)
        initial = observation.request if b.initial_request is None else b.initial_request
        return RecoveryBelief(self._pose_of(loc) if loc.ok else b.pose, loc.ok, decision, loc, observation.request,
                              initial, b.actions, b.n_images + 1)

    def estimate(self) -> Estimate:
        """The pose and its covariance; ``info``: ``recognised``, ``reliable``, ``faults``
        (their names), ``T_camera_object`` (4x4, None unless recognised), ``status`` (the
        localisation's), ``n_images``, ``n_actions``."""
        self._check_is_reset("estimate")
        b: RecoveryBelief = self.belief_
        info = {"recognised": b.recognised, "reliable": b.reliable, "faults": tuple(f.value for f in b.faults),
                "T_camera_object": b.T_camera_object if b.recognised else None,
                "status": "no image" if b.localisation is None else b.localisation.status.value,
                "n_images": b.n_images, "n_actions": len(b.actions)}
        return Estimate(state=b.mean(), cov=b.cov(), spread=b.spread(), belief=b, info=info)
