"""The closed loop of an estimator and a policy (Blessing, Lanser, Zierl, Fig. 2).

The robot guiding system asks for the workpiece; the camera takes an image
(:meth:`~probrob.recovery.observations.Perception.capture`); the estimator recognises it and
runs the indicators (``update``); the policy decides (``propose``): hand the pose over,
report, or act, and then the action is carried out in the world (a new image with the
action's request), the estimator learns what was done (``predict``, with the known camera
motion between the two images) and sees the new image (``update``), and again::

    estimator.reset(); policy.reset()
    observation = perception.capture(request)
    estimator.update(observation)
    while not isinstance(action := policy.propose(estimator.belief_), Stop):
        new = perception.capture(action.request)
        estimator.predict(ExecutedAction.of(action, T_new_old)).update(new)

The loop always ends: the policies stop on a reliable pose, a report or their budget. An
exception raised by the perception ends the episode with PERCEPTION_FAILED and its message.
"""

from __future__ import annotations

import numpy as np

from probrob.core.estimator import Estimator
from probrob.core.policy import Policy
from probrob.core.se3 import invert
from probrob.core.seeding import RNGLike, as_generator
from probrob.recovery.estimator import ExecutedAction, RecoveryBelief, RecoveryEstimator
from probrob.recovery.indicators import Thresholds
from probrob.recovery.observations import Perception
from probrob.recovery.planner import (ErrorHandling, PerceptionRequest, RecoveryAction, RecoveryLimits,
                                      RecoveryOperator, RecoveryOutcome, StopReason)
from probrob.recovery.policies import Stop, policy_for

__all__ = ["run_closed_loop", "run_recovery"]


def _outcome(b: RecoveryBelief | None, decisions: list, stop: StopReason, message: str,
             actions: tuple[RecoveryAction, ...] = ()) -> RecoveryOutcome:
    moves = sum(a.operator is RecoveryOperator.MOVE_CAMERA for a in actions)
    handed_over = stop in (StopReason.RELIABLE, StopReason.ACCEPTED_UNCHECKED) and b is not None and b.recognised
    T = np.array(b.localisation.T_camera_object) if handed_over else None
    checked = () if stop is StopReason.ACCEPTED_UNCHECKED else tuple(decisions)   # unchecked: nothing decided
    return RecoveryOutcome(handed_over, stop, T, checked, actions, moves, message, 0 if b is None else b.n_images)


def run_closed_loop(estimator: Estimator, policy: Policy, perception: Perception,
                    request: PerceptionRequest = PerceptionRequest(), *, rng: RNGLike = None) -> RecoveryOutcome:
    """Capture, update, propose and act until the policy stops (module docstring).

    Parameters
    ----------
    estimator : Estimator
        Its belief must be a :class:`~probrob.recovery.estimator.RecoveryBelief` (a
        :class:`~probrob.recovery.estimator.RecoveryEstimator`); reset here.
    policy : Policy
        Proposes :class:`~probrob.recovery.planner.RecoveryAction` or
        :class:`~probrob.recovery.policies.Stop`; reset here.
    perception : Perception
    request : PerceptionRequest
        The robot guiding system's first request.
    rng : int, SeedSequence, Generator or None
        Shared by the estimator and the policy (both reset with it).

    Returns
    -------
    RecoveryOutcome
        ``success`` when a pose was handed over (reliable, or accepted unchecked and
        verified); ``decisions`` one per image unless the pose was accepted unchecked.
    """
    if not isinstance(request, PerceptionRequest):
        raise ValueError(f"request: expected a PerceptionRequest, got {type(request).__name__}")
    generator = as_generator(rng)
    estimator.reset(rng=generator)
    policy.reset(rng=generator)
    decisions = []
    try:
        last = perception.capture(request)
    except Exception as exc:                                   # the loop must end with an outcome
        return _outcome(None, decisions, StopReason.PERCEPTION_FAILED, f"{type(exc).__name__}: {exc}")
    estimator.update(last)
    while True:
        b = estimator.belief_
        decisions.append(b.decision)
        action = policy.propose(b)
        if isinstance(action, Stop):
            report = () if action.report is None else (action.report,)
            return _outcome(b, decisions, action.reason, action.message, b.actions + report)
        if not isinstance(action, RecoveryAction) or action.operator is RecoveryOperator.REPORT_EXTERNAL:
            raise ValueError(f"policy: expected a RecoveryAction to execute or a Stop, got {action!r:.80}")
        try:
            new = perception.capture(action.request)
        except Exception as exc:
            return _outcome(b, decisions, StopReason.PERCEPTION_FAILED, f"{type(exc).__name__}: {exc}",
                            b.actions + (action,))
        motion = invert(new.T_world_camera) @ last.T_world_camera          # T_new_old, as the robot knows it
        estimator.predict(ExecutedAction.of(action, motion)).update(new)
        last = new


def run_recovery(perception: Perception, request: PerceptionRequest = PerceptionRequest(), *,
                 mode: ErrorHandling = ErrorHandling.FULL, limits: RecoveryLimits = RecoveryLimits(),
                 thresholds: Thresholds = Thresholds()) -> RecoveryOutcome:
    """One episode of a level of error handling: :class:`~probrob.recovery.estimator.RecoveryEstimator`
    on the perception's workpiece with the level's policy
    (:func:`~probrob.recovery.policies.policy_for`) in :func:`run_closed_loop`.

    Bounded: at most ``limits.max_actions`` actions (each operator's ladder is finite as well).
    """
    policy = policy_for(mode, limits)
    return run_closed_loop(RecoveryEstimator(perception.view_model, thresholds), policy, perception, request, rng=0)
