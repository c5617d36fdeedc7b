"""Decision and recovery planning (Blessing, Lanser, Zierl, Figs. 2, 7 and 9).

After every image the indicators and the localisation give a decision: reliable enough to
grasp, or the list of detected faults. For an unreliable result the planner turns the
faults into a plan, an ordered list of recovery actions not tried yet; the closed loop
(:mod:`probrob.recovery.loop`, the policy :class:`~probrob.recovery.policies.RecoveryPlanner`)
executes the first, takes a new image and decides again, until the pose is reliable or
nothing is left to try. Every operator has a finite ladder of settings (``RecoveryLimits``)
and the loop a budget of actions, so it always ends, and the outcome says how.

Fault -> operators, in order of preference:

=====================  ===========================================================
BAD_IMAGE (black)      ADAPT_CAMERA (exposure up)
BAD_IMAGE (saturated)  ADAPT_CAMERA (exposure down)
BAD_IMAGE (other)      REPORT_EXTERNAL (a broken camera: nothing to do here)
UNCALIBRATED           REPORT_EXTERNAL (calibrate first)
REFLECTION             MOVE_CAMERA, ADAPT_CAMERA (exposure down)
BLUR                   ADAPT_CAMERA (focus sweep)
CONTRAST               ADAPT_CAMERA (exposure up), ADAPT_PREPROCESSING
WRONG_IMAGE_PART       MOVE_CAMERA
HIDDEN_OBJECT          MOVE_CAMERA, ADAPT_INTERPRETATION
IMPLAUSIBLE_DISTANCE   NEXT_HYPOTHESIS, ADAPT_INTERPRETATION
UNSTABLE_POSE          MOVE_CAMERA (motion stereo: a second image after a known move)
AMBIGUOUS              MOVE_CAMERA (motion stereo, then another viewpoint)
NOT_RECOGNISED         NEXT_HYPOTHESIS, ADAPT_PREPROCESSING, ADAPT_INTERPRETATION, MOVE_CAMERA
=====================  ===========================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from probrob.recovery.images import ImageProblem, check_image
from probrob.recovery.indicators import FaultKind, IndicatorContext, IndicatorResult, Thresholds, run_indicators
from probrob.recovery.lines import LineDetector, Preprocessing
from probrob.recovery.localisation import Localisation, LocalisationStatus
from probrob.recovery.recognition import Interpretation

__all__ = ["RecoveryOperator", "CameraSettings", "PerceptionRequest", "Observation", "Decision",
           "decide", "RecoveryAction", "RecoveryLimits", "plan_recovery", "ErrorHandling", "StopReason",
           "RecoveryOutcome", "PREPROCESSING_LADDER", "INTERPRETATION_LADDER", "FAULT_PRIORITY"]


class RecoveryOperator(Enum):
    NEXT_HYPOTHESIS = "next hypothesis"
    ADAPT_PREPROCESSING = "adapt preprocessing"
    ADAPT_INTERPRETATION = "adapt interpretation"
    ADAPT_CAMERA = "adapt camera"
    MOVE_CAMERA = "move camera"
    REPORT_EXTERNAL = "report external"


@dataclass(frozen=True)
class CameraSettings:
    """Simulated camera parameters: exposure gain (1 = nominal), f-number, focus distance (m)."""

    exposure: float = 1.0
    aperture: float = 4.0
    focus: float = 0.6

    def __post_init__(self):
        for name in ("exposure", "aperture", "focus"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")


@dataclass(frozen=True)
class PerceptionRequest:
    """Everything the loop can change before the next image.

    Attributes
    ----------
    camera : CameraSettings
    viewpoint : int
        Index of the camera viewpoint (0: the initial one; the robot guiding system knows
        the candidate moves).
    motion_stereo : bool
        Also take an image after a known move and align the model to both.
    preprocessing : Preprocessing
    interpretation : Interpretation
    first_hypothesis : int
        Rank of the first hypothesis to verify.
    """

    camera: CameraSettings = CameraSettings()
    viewpoint: int = 0
    motion_stereo: bool = False
    preprocessing: Preprocessing = Preprocessing()
    interpretation: Interpretation = Interpretation()
    first_hypothesis: int = 0


@dataclass(frozen=True)
class Observation:
    """What a perception returns: the image, its localisation and the context of this view."""

    image: object
    localisation: Localisation
    context: IndicatorContext


@dataclass(frozen=True)
class Decision:
    """Whether the pose is reliable enough to grasp, and else which faults were detected."""

    reliable: bool
    faults: tuple[FaultKind, ...]
    indicators: tuple[IndicatorResult, ...]
    image_problem: ImageProblem
    message: str


def decide(obs: Observation, th: Thresholds = Thresholds()) -> Decision:
    """Reliable iff the localisation verified a pose and no indicator is faulty."""
    ind = run_indicators(obs.image, obs.localisation, obs.context, th)
    faults = [r.fault for r in ind if r.faulty]
    problem = check_image(obs.image, obs.context.image_size).problem
    if obs.localisation.status is LocalisationStatus.UNCALIBRATED:
        faults.insert(0, FaultKind.UNCALIBRATED)
    elif not obs.localisation.ok and FaultKind.BAD_IMAGE not in faults:
        faults.append(FaultKind.NOT_RECOGNISED)
    reliable = not faults
    msg = "reliable" if reliable else "; ".join(r.message for r in ind if r.faulty) or obs.localisation.message
    return Decision(reliable, tuple(faults), ind, problem, msg)


@dataclass(frozen=True)
class RecoveryLimits:
    """The finite ladders of the operators and the loop's budget.

    Attributes
    ----------
    max_actions : int
        Budget of recovery actions per episode.
    n_viewpoints : int
        Candidate camera viewpoints (0 .. n - 1).
    exposure_up, exposure_down : tuple of float
        Exposure gains relative to the initial one.
    focus_offsets : tuple of float
        Focus distances relative to the initial one (m), tried in order.
    max_hypothesis : int
        Last hypothesis rank NEXT_HYPOTHESIS may reach.
    """

    max_actions: int = 12
    n_viewpoints: int = 4
    exposure_up: tuple[float, ...] = (2.0, 4.0, 8.0, 16.0)
    exposure_down: tuple[float, ...] = (0.5, 0.25)
    focus_offsets: tuple[float, ...] = (0.1, -0.1, 0.2, -0.2, 0.3, -0.3)
    max_hypothesis: int = 4

    def __post_init__(self):
        if int(self.max_actions) != self.max_actions or self.max_actions < 0:
            raise ValueError(f"max_actions: expected an integer >= 0, got {self.max_actions!r}")
        if int(self.n_viewpoints) != self.n_viewpoints or self.n_viewpoints < 1:
            raise ValueError(f"n_viewpoints: expected an integer >= 1, got {self.n_viewpoints!r}")


#: preprocessing variants tried in turn by ADAPT_PREPROCESSING
PREPROCESSING_LADDER = (Preprocessing(smoothing_sigma=1.0), Preprocessing(detector=LineDetector.HOUGH),
                        Preprocessing(smoothing_sigma=1.0, min_length_px=8.0))
#: interpretation variants tried in turn by ADAPT_INTERPRETATION
INTERPRETATION_LADDER = (Interpretation(sigma_midpoint=0.2, sigma_angle_deg=10.0, min_confidence=0.1),
                         Interpretation(sigma_midpoint=0.3, sigma_angle_deg=15.0, min_confidence=0.05,
                                        max_hypotheses=12))


@dataclass(frozen=True)
class RecoveryAction:
    """One step of a plan: operator, the fault it addresses, what it changes, the new request."""

    operator: RecoveryOperator
    fault: FaultKind
    detail: str
    request: PerceptionRequest
    key: tuple = field(compare=False, default=())


#: planning order: a fault earlier in the list can cause the later ones (an object outside the
#: expected region also makes the region's contrast low; a reflection hides edges, ...)
FAULT_PRIORITY = (FaultKind.UNCALIBRATED, FaultKind.BAD_IMAGE, FaultKind.WRONG_IMAGE_PART, FaultKind.REFLECTION, FaultKind.BLUR,
                  FaultKind.CONTRAST, FaultKind.HIDDEN_OBJECT, FaultKind.IMPLAUSIBLE_DISTANCE,
                  FaultKind.UNSTABLE_POSE, FaultKind.AMBIGUOUS, FaultKind.NOT_RECOGNISED)

_PREFERENCES = {
    FaultKind.REFLECTION: ("move", "exposure_down"),
    FaultKind.BLUR: ("focus",),
    FaultKind.CONTRAST: ("exposure_up", "preprocessing"),
    FaultKind.WRONG_IMAGE_PART: ("move",),
    FaultKind.HIDDEN_OBJECT: ("move", "interpretation"),
    FaultKind.IMPLAUSIBLE_DISTANCE: ("hypothesis", "interpretation"),
    FaultKind.UNSTABLE_POSE: ("stereo", "move"),
    FaultKind.AMBIGUOUS: ("stereo", "move"),
    FaultKind.NOT_RECOGNISED: ("hypothesis", "preprocessing", "interpretation", "move"),
}


def _ladder_step(kind: str, req: PerceptionRequest, initial: PerceptionRequest, used: dict, lim: RecoveryLimits):
    """The next untried setting of one ladder: (operator, detail, request, key) or None."""
    k = used.get(kind, 0)
    cam0 = initial.camera
    if kind == "focus" and k < len(lim.focus_offsets):
        f = cam0.focus + lim.focus_offsets[k]
        if f > 0:
            return (RecoveryOperator.ADAPT_CAMERA, f"focus {f:.2f} m", replace(req, camera=replace(req.camera, focus=f)))
    if kind in ("exposure_up", "exposure_down"):
        ladder = lim.exposure_up if kind == "exposure_up" else lim.exposure_down
        if k < len(ladder):
            e = cam0.exposure * ladder[k]
            return (RecoveryOperator.ADAPT_CAMERA, f"exposure x{e:.2f}", replace(req, camera=replace(req.camera, exposure=e)))
    if kind == "move" and req.viewpoint + 1 < lim.n_viewpoints:
        return (RecoveryOperator.MOVE_CAMERA, f"viewpoint {req.viewpoint + 1}",
                replace(req, viewpoint=req.viewpoint + 1, first_hypothesis=0))
    if kind == "stereo" and not req.motion_stereo:
        return (RecoveryOperator.MOVE_CAMERA, "second image (motion stereo)", replace(req, motion_stereo=True))
    if kind == "preprocessing" and k < len(PREPROCESSING_LADDER):
        return (RecoveryOperator.ADAPT_PREPROCESSING, f"preprocessing {k + 1}",
                replace(req, preprocessing=PREPROCESSING_LADDER[k]))
    if kind == "interpretation" and k < len(INTERPRETATION_LADDER):
        return (RecoveryOperator.ADAPT_INTERPRETATION, f"interpretation {k + 1}",
                replace(req, interpretation=INTERPRETATION_LADDER[k]))
    if kind == "hypothesis" and req.first_hypothesis + 1 <= lim.max_hypothesis:
        return (RecoveryOperator.NEXT_HYPOTHESIS, f"hypothesis {req.first_hypothesis + 2}",
                replace(req, first_hypothesis=req.first_hypothesis + 1))
    return None


def plan_recovery(decision: Decision, request: PerceptionRequest, initial: PerceptionRequest,
                  used: dict[str, int] | None = None, limits: RecoveryLimits = RecoveryLimits()
                  ) -> tuple[RecoveryAction, ...]:
    """The ordered plan for the detected faults; empty when the result is reliable.

    Faults are taken in :data:`FAULT_PRIORITY` order, and for each its operators in the
    order of the module table, skipping ladders that are used up.

    ``used`` counts the steps taken on each ladder so far (the loop keeps it). A plan that
    cannot clear a fault ends with REPORT_EXTERNAL; a bad image that no camera setting can
    fix (wrong size, dtype, NaN) is reported at once.
    """
    if decision.reliable:
        return ()
    used = {} if used is None else used
    plan: list[RecoveryAction] = []
    seen = set()

    def add(kind: str, fault: FaultKind):
        if kind in seen:
            return
        step = _ladder_step(kind, request, initial, used, limits)
        if step is not None:
            seen.add(kind)
            plan.append(RecoveryAction(step[0], fault, step[1], step[2], (kind,)))

    if FaultKind.UNCALIBRATED in decision.faults:
        pass                                            # only a calibration run can help
    elif FaultKind.BAD_IMAGE in decision.faults:
        if decision.image_problem is ImageProblem.BLACK:
            add("exposure_up", FaultKind.BAD_IMAGE)
        elif decision.image_problem is ImageProblem.SATURATED:
            add("exposure_down", FaultKind.BAD_IMAGE)
    else:
        for fault in sorted(decision.faults, key=FAULT_PRIORITY.index):
            for kind in _PREFERENCES.get(fault, ()):
                add(kind, fault)
    plan.append(RecoveryAction(RecoveryOperator.REPORT_EXTERNAL, decision.faults[0] if decision.faults
                               else FaultKind.NOT_RECOGNISED, decision.message, request, ("report",)))
    return tuple(plan)


class ErrorHandling(Enum):
    """How much of the error handling runs: none, detection only, detection and recovery."""

    NONE = "none"
    INDICATORS = "indicators"
    FULL = "full"


class StopReason(Enum):
    RELIABLE = "reliable"
    ACCEPTED_UNCHECKED = "accepted without checks"
    REPORTED = "reported to the external error handling"
    BUDGET = "action budget exhausted"
    PERCEPTION_FAILED = "perception raised an error"


@dataclass(frozen=True)
class RecoveryOutcome:
    """Result of one closed-loop episode.

    Attributes
    ----------
    success : bool
        A pose was returned for grasping (for ErrorHandling.NONE: whenever the localisation
        verified one, checked or not).
    stop : StopReason
    T_camera_object : ndarray of shape (4, 4) or None
    decisions : tuple of Decision
        One per image taken (none when the pose was accepted unchecked: no decision was made).
    actions : tuple of RecoveryAction
        The trace, in order (the last one is REPORT_EXTERNAL when the loop gave up).
    n_camera_moves : int
    message : str
    n_images : int
        Images taken (motion stereo's second image not counted).
    """

    success: bool
    stop: StopReason
    T_camera_object: NDArray[np.float64] | None
    decisions: tuple[Decision, ...]
    actions: tuple[RecoveryAction, ...]
    n_camera_moves: int
    message: str
    n_images: int = 0

    @property
    def detected_faults(self) -> tuple[FaultKind, ...]:
        """Faults of the first decision (what detection alone reports)."""
        return self.decisions[0].faults if self.decisions else ()
