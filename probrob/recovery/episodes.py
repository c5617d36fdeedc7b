"""Episodes with injected faults under the three levels of error handling, and their summary.

For every fault combination and every :class:`~probrob.recovery.planner.ErrorHandling`
level the same scene (same seed) is run through the closed loop of the
:class:`~probrob.recovery.estimator.RecoveryEstimator` and the level's policy
(:func:`~probrob.recovery.loop.run_closed_loop`, :func:`~probrob.recovery.policies.policy_for`).
Per episode: whether the first decision flagged any fault (detected), whether it flagged
the fault expected for the injection (identified), whether a pose was returned for grasping
and within the gripper's tolerance (success, ADD-S <= ``tolerance_mm``), the number of
actions and camera moves, and the final pose error. :func:`summarise` turns the records into
a JSON-ready dict with the issue's metrics: detection rate and false alarms per fault type,
success rate, actions, camera moves, final pose error.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from probrob.core.policy import Policy
from probrob.core.seeding import RNGLike, as_generator
from probrob.recovery.estimator import RecoveryEstimator
from probrob.recovery.loop import run_closed_loop
from probrob.recovery.planner import ErrorHandling, RecoveryLimits, RecoveryOperator
from probrob.recovery.policies import policy_for
from probrob.recovery.pose import pose_error
from probrob.recovery.recognition import ViewModel
from probrob.recovery.synthetic import EXPECTED_FAULT, InjectedFault, SyntheticPerception, make_scene

__all__ = ["EpisodeRecord", "run_episode", "run_pair_episode", "run_episodes", "summarise", "synthetic_factory", "DEFAULT_FAULT_SETS"]

#: none, each fault alone and two combinations
DEFAULT_FAULT_SETS = ((),) + tuple((f,) for f in InjectedFault) + (
    (InjectedFault.REFLECTION, InjectedFault.BLUR), (InjectedFault.LOW_LIGHT, InjectedFault.OCCLUSION))


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode's measures (see the module docstring); errors are NaN without a pose.

    ``flagged`` are the faults of the first decision (empty for ErrorHandling.NONE);
    ``n_images`` the images taken (motion stereo's second image not counted).
    """

    faults: tuple[str, ...]
    mode: str
    flagged: tuple[str, ...]
    detected: bool
    identified: bool
    returned_pose: bool
    success: bool
    n_actions: int
    n_camera_moves: int
    adds_mm: float
    translation_mm: float
    rotation_deg: float
    stop: str
    n_images: int = 0


def synthetic_factory(view_model: ViewModel, faults, seed: int):
    """The default perception factory: ``(SyntheticPerception, initial request)`` of a scene.

    A factory takes ``(view_model, faults, seed)`` and returns a perception (which must
    expose the true ``T_camera_object`` of its last image as ``truth``, for scoring only)
    and the initial :class:`~probrob.recovery.planner.PerceptionRequest`. The simulation
    layer passes its own to run the same episodes in the PyBullet world.
    """
    scene = make_scene(view_model, faults, rng=seed)
    return SyntheticPerception(scene), scene.initial_request()


def run_episode(view_model: ViewModel, faults, mode: ErrorHandling, *, seed: int, tolerance_mm: float = 5.0,
                limits: RecoveryLimits = RecoveryLimits(), perception_factory=synthetic_factory) -> EpisodeRecord:
    """One episode (scene from ``seed``) of a level of error handling: the recovery
    estimator on ``view_model`` with the level's policy (:func:`run_pair_episode`)."""
    return run_pair_episode(RecoveryEstimator(view_model), policy_for(mode, limits), faults, seed=seed,
                            level=mode.value, tolerance_mm=tolerance_mm, perception_factory=perception_factory)


def run_pair_episode(estimator: RecoveryEstimator, policy: Policy, faults, *, seed: int, level: str,
                     tolerance_mm: float = 5.0, perception_factory=synthetic_factory) -> EpisodeRecord:
    """One episode (scene from ``seed``, through ``perception_factory``) of an estimator and
    a policy in the closed loop (:func:`~probrob.recovery.loop.run_closed_loop`), scored
    against the perception's truth; ``level`` names the pair in the record.

    A perception owns no resources (a simulated world belongs to its factory).
    """
    if not isinstance(estimator, RecoveryEstimator):
        raise ValueError(f"estimator: expected a RecoveryEstimator, got {type(estimator).__name__}")
    view_model = estimator.view_model
    faults = tuple(InjectedFault(f) for f in faults)
    perception, request = perception_factory(view_model, faults, seed)
    out = run_closed_loop(estimator, policy, perception, request, rng=seed)
    truth = None if perception.truth is None else np.array(perception.truth)
    flagged = set(out.detected_faults)
    detected = bool(flagged)
    identified = all(EXPECTED_FAULT[f] in flagged for f in faults) if faults else not detected
    nan = float("nan")
    if out.T_camera_object is not None:
        e = pose_error(out.T_camera_object, truth, view_model.model)
        adds, tr, rot = e.adds_mm, e.translation_mm, e.rotation_deg
    else:
        adds = tr = rot = nan
    success = out.T_camera_object is not None and adds <= tolerance_mm
    n_actions = sum(a.operator is not RecoveryOperator.REPORT_EXTERNAL for a in out.actions)
    return EpisodeRecord(tuple(f.value for f in faults), str(level),
                         tuple(f.value for f in out.detected_faults), detected, identified,
                         out.T_camera_object is not None, bool(success), n_actions, out.n_camera_moves,
                         float(adds), float(tr), float(rot), out.stop.value, out.n_images)


def run_episodes(view_model: ViewModel, fault_sets=DEFAULT_FAULT_SETS, *, runs: int = 5,
                 modes=tuple(ErrorHandling), rng: RNGLike = None, tolerance_mm: float = 5.0,
                 perception_factory=synthetic_factory, progress=None) -> list[EpisodeRecord]:
    """``runs`` scenes per fault set, each under every mode (the same scene for all modes).

    ``progress`` is an optional callable called once per episode (e.g. a tqdm update).
    """
    gen = as_generator(rng)
    records = []
    for faults in fault_sets:
        for _ in range(int(runs)):
            seed = int(gen.integers(2 ** 31))
            for mode in modes:
                records.append(run_episode(view_model, faults, mode, seed=seed, tolerance_mm=tolerance_mm,
                                           perception_factory=perception_factory))
                if progress is not None:
                    progress()
    return records


def _mean(values) -> float:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    return float(v.mean()) if len(v) else float("nan")


def summarise(records: list[EpisodeRecord]) -> dict:
    """Per fault set and mode: rates and means, JSON-ready.

    ``{"faults": {"reflection": {"full": {"detection_rate": ..., "identification_rate": ...,
    "success_rate": ..., "mean_actions": ..., "mean_camera_moves": ..., "mean_adds_mm": ...,
    "mean_translation_error_mm": ..., "mean_rotation_error_deg": ..., "episodes": n}}}},
    "false_alarm_rate": rate on fault-free episodes, "detection_rate": over all faulty
    episodes, "recovery_rate": success rate of faulty episodes under full error handling}``.
    """
    out: dict = {"faults": {}}
    keys = sorted({(r.faults, r.mode) for r in records})
    for faults, mode in keys:
        rs = [r for r in records if r.faults == faults and r.mode == mode]
        name = "+".join(faults) or "none"
        out["faults"].setdefault(name, {})[mode] = {
            "episodes": len(rs),
            "detection_rate": _mean([r.detected for r in rs]),
            "identification_rate": _mean([r.identified for r in rs]),
            "success_rate": _mean([r.success for r in rs]),
            "mean_actions": _mean([r.n_actions for r in rs]),
            "mean_camera_moves": _mean([r.n_camera_moves for r in rs]),
            "mean_adds_mm": _mean([r.adds_mm for r in rs]),
            "mean_translation_error_mm": _mean([r.translation_mm for r in rs]),
            "mean_rotation_error_deg": _mean([r.rotation_deg for r in rs]),
        }
    checked = [r for r in records if r.mode != ErrorHandling.NONE.value]
    clean = [r for r in checked if not r.faults]
    faulty = [r for r in checked if r.faults]
    full = [r for r in records if r.faults and r.mode == ErrorHandling.FULL.value]
    out["false_alarm_rate"] = _mean([r.detected for r in clean])
    out["detection_rate"] = _mean([r.detected for r in faulty])
    out["recovery_rate"] = _mean([r.success for r in full])
    out["records"] = [asdict(r) for r in records]
    return out
