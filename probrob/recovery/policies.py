"""The recovery's policies: from the belief to the next action (Blessing, Lanser, Zierl, Fig. 7).

The recovery planning module of the paper chooses, from the faults the indicators detected,
the next recovery operator: the next hypothesis, other preprocessing or interpretation
parameters, other camera settings, a camera move, or a report to the external error
handling. The three levels of error handling of the comparison are three policies on the
same :class:`~probrob.recovery.estimator.RecoveryEstimator` belief:

* :class:`AcceptUnchecked` (no error handling): never acts; the first verified pose is
  handed over without looking at the indicators;
* :class:`ReportFaults` (indicators only): a reliable pose is handed over, a detected
  fault is reported at once;
* :class:`RecoveryPlanner` (full): a reliable pose is handed over, else the first action of
  :func:`~probrob.recovery.planner.plan_recovery` for the detected faults, the ladders
  already used and the current request (all in the belief), within the action budget.

An action is a :class:`~probrob.recovery.planner.RecoveryAction` to execute (a new image
follows) or a :class:`Stop` that ends the episode.
"""

from __future__ import annotations

from dataclasses import dataclass

from probrob.core.policy import Policy
from probrob.recovery.estimator import RecoveryBelief
from probrob.recovery.planner import (ErrorHandling, RecoveryAction, RecoveryLimits, RecoveryOperator, StopReason,
                                      plan_recovery)

__all__ = ["Stop", "AcceptUnchecked", "ReportFaults", "RecoveryPlanner", "policy_for"]


@dataclass(frozen=True)
class Stop:
    """The end of an episode: why, a message, and the report to the external error
    handling that goes with it (REPORT_EXTERNAL; None when nothing is reported)."""

    reason: StopReason
    message: str
    report: RecoveryAction | None = None


def _after_an_image(belief) -> RecoveryBelief:
    if not isinstance(belief, RecoveryBelief):
        raise ValueError(f"belief: expected a RecoveryBelief, got {type(belief).__name__}")
    if belief.decision is None or belief.localisation is None:
        raise ValueError("belief: no image yet (update the estimator with the first image before proposing)")
    return belief


class _RecoveryPolicy(Policy):
    action_type = (RecoveryAction, Stop)

    def __init__(self, limits: RecoveryLimits = RecoveryLimits()):
        self.limits = limits

    def _reset(self, rng) -> None:
        if not isinstance(self.limits, RecoveryLimits):
            raise ValueError(f"limits: expected a RecoveryLimits, got {type(self.limits).__name__}")

    def _plan(self, b: RecoveryBelief) -> tuple[RecoveryAction, ...]:
        return plan_recovery(b.decision, b.request, b.initial_request, b.ladder_steps(), self.limits)


class AcceptUnchecked(Policy):
    """No error handling: hand over what the localisation verified, without checks."""

    action_type = Stop

    def __init__(self):
        pass

    def _propose(self, belief) -> Stop:
        b = _after_an_image(belief)
        return Stop(StopReason.ACCEPTED_UNCHECKED, b.localisation.message)


class ReportFaults(_RecoveryPolicy):
    """Detection only: a reliable pose is handed over, a detected fault reported.

    Parameters
    ----------
    limits : RecoveryLimits
        The ladders the report's plan is drawn from (its last action is the report).
    """

    def _propose(self, belief) -> Stop:
        b = _after_an_image(belief)
        d = b.decision
        if d.reliable:
            return Stop(StopReason.RELIABLE, "reliable")
        return Stop(StopReason.REPORTED, f"{', '.join(f.value for f in d.faults)}: {d.message}", self._plan(b)[-1])


class RecoveryPlanner(_RecoveryPolicy):
    """Detection and recovery: the first action of the plan for the detected faults.

    Parameters
    ----------
    limits : RecoveryLimits
        The operators' ladders and the action budget ``max_actions``.
    """

    def _propose(self, belief) -> RecoveryAction | Stop:
        b = _after_an_image(belief)
        d = b.decision
        if d.reliable:
            return Stop(StopReason.RELIABLE, "reliable")
        if len(b.actions) >= self.limits.max_actions:
            return Stop(StopReason.BUDGET, f"no reliable pose after {len(b.actions)} actions; last: {d.message}")
        step = self._plan(b)[0]
        if step.operator is RecoveryOperator.REPORT_EXTERNAL:
            names = ", ".join(f.value for f in d.faults)
            return Stop(StopReason.REPORTED, f"nothing left to try ({names}): {d.message}", step)
        return step


def policy_for(mode: ErrorHandling, limits: RecoveryLimits = RecoveryLimits()) -> Policy:
    """The policy of a level of error handling (un-reset)."""
    if not isinstance(mode, ErrorHandling):
        raise ValueError(f"mode: expected an ErrorHandling, got {mode!r}")
    if mode is ErrorHandling.NONE:
        return AcceptUnchecked()
    return ReportFaults(limits) if mode is ErrorHandling.INDICATORS else RecoveryPlanner(limits)
