"""``probrob compare recovery``: no error handling, indicators only and full recovery.

Blessing, Lanser, Zierl, "Vision-based handling with a mobile robot": a camera in the
gripper localises a polyhedral workpiece; fault indicators check the image and the result,
a decision says whether the pose is reliable enough to grasp, and a recovery planner turns
the detected faults into actions (next hypothesis, preprocessing, interpretation, camera
settings, camera moves, reporting) run in a closed loop (:mod:`probrob.recovery.planner`).

Every level acts on the world, so the spec has a ``run`` hook
(:func:`run_recovery_comparison`) that runs estimator-and-policy pairs in the closed loop
(:func:`~probrob.recovery.loop.run_closed_loop`: ``estimator.update(image)``,
``policy.propose(estimator.belief_)``, the action carried out by the perception,
``estimator.predict(executed action)``). For every fault set
(:data:`~probrob.recovery.episodes.DEFAULT_FAULT_SETS`: none, each injected fault alone and
two combinations) and every run ``i`` one scene with seed ``seed + i`` is built, and each
selected level runs on that same scene (the same seed: paired episodes). The estimator is
the same for every level, :class:`~probrob.recovery.estimator.RecoveryEstimator` on the
world's workpiece; the "estimators" of the spec are the levels' policies:

* ``none`` -- :class:`~probrob.recovery.policies.AcceptUnchecked`: never acts, the first
  verified pose is taken unchecked;
* ``indicators`` -- :class:`~probrob.recovery.policies.ReportFaults`: detection only, a
  fault is reported;
* ``full`` -- :class:`~probrob.recovery.policies.RecoveryPlanner`: detection and recovery.

Worlds: ``synthetic`` (the fault-injecting :class:`~probrob.recovery.synthetic.SyntheticPerception`,
the wedge; ``--option workpiece=box`` etc. for another workpiece of
:data:`~probrob.recovery.models.WORKPIECES`, :class:`RecoveryOptions`) or a world file of the simulation layer
(``worlds/recovery_cell.toml``, its perception factory, when :mod:`probrob.sim.recovery`
provides one).

Metrics per level (``doc["estimators"][level]["metrics"]``, each ``{mean, std, median,
runs}`` over the episodes it is defined on): ``detection_rate`` (faulty episodes whose
first decision flagged a fault), ``identification_rate`` (flagged every fault expected
for the injection), ``false_alarm_rate`` (clean episodes flagged), ``success_rate`` (a pose
returned within the gripper's tolerance, ADD-S <= ``TOLERANCE_MM``, all episodes),
``recovery_rate`` (success on faulty episodes), ``clean_success_rate``,
``wrong_pose_rate`` (a pose returned outside the tolerance: the silent failure error
handling is for), ``n_recovery_actions``, ``n_camera_moves``, ``n_images`` and, over the
episodes that returned a pose, ``translation_error_mm``, ``rotation_error_deg``,
``adds_mm``. Per fault set the same in ``per_fault``. The calibration stage
(:func:`~probrob.recovery.evaluation.calibration_chain`: internal parameters from circle-grid
views after known arm moves, hand-eye by the five OpenCV methods) is ``doc["calibration"]``;
``doc["targets"]`` holds the issue's targets against the ``full`` level; ``doc["episodes"]``
every episode (for the figures and paired checks).

Profile ``fast`` (:data:`RECOVERY_PROFILES`): at most 2 episodes per fault set, one
calibration run from 8 views (about a minute on the synthetic world; the PyBullet world
renders an image in seconds, so its fast run takes minutes and the default world stays
``synthetic``); ``full``: 5 calibration runs from 12 views.

Measured (2-core VM shared with other jobs), ``probrob compare recovery --runs 20 --seed 0
--jobs 2`` (scene seeds 0..19; the pure layer was tuned on seeds 1000..1019 only):
full error handling detects 99 % of the injected faults, raises no false alarm on the 20
clean scenes and recovers 98 % of the faulty episodes (no error handling: 49 %, a wrong
pose returned in 6 % of all episodes; full: 2 %); on commit c061120 the same, with 59 %
success without error handling (wrong poses 4 %).

On the PyBullet cell (2-core AMD EPYC VM, idle), ``probrob compare recovery --world
worlds/recovery_cell.toml --runs 30 --seed 0 --jobs 2`` on commit c061120 (18 min 51 s):
detection 100 % (240 / 240), no false alarm on the 30 clean scenes, recovery 99 %
(238 / 240; no error handling 43 %), a wrong pose returned in 2.2 % of all episodes
without error handling and 0.7 % with full error handling (docs/recovery.md).
"""

from __future__ import annotations

import functools
import importlib
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from probrob.experiments.options import option
from probrob.experiments.references import EstimatorReference
from probrob.experiments.registry import ScenarioSpec, register_scenario
from probrob.experiments.parallel import execute
from probrob.experiments.runner import summarise_runs, versions
from probrob.experiments.tables import _fmt
from probrob.core.policy import Policy
from probrob.recovery.episodes import DEFAULT_FAULT_SETS, run_pair_episode, synthetic_factory
from probrob.recovery.estimator import RecoveryEstimator
from probrob.recovery.evaluation import calibration_chain
from probrob.recovery.models import WORKPIECES
from probrob.recovery.policies import AcceptUnchecked, RecoveryPlanner, ReportFaults
from probrob.recovery.recognition import build_view_model
from probrob.recovery.synthetic import InjectedFault

__all__ = ["as_policy", "LEVELS", "SYNTHETIC_WORLD", "DEFAULT_WORLD", "TOLERANCE_MM", "TARGETS", "RecoveryOptions",
           "RecoveryProfile", "RECOVERY_PROFILES", "fault_set_name", "resolve_world", "run_scene",
           "run_calibration", "run_recovery_comparison", "recovery_table", "RECOVERY"]

#: the levels of error handling, the spec's "estimators": policies on the recovery estimator
LEVELS = {"none": AcceptUnchecked(), "indicators": ReportFaults(), "full": RecoveryPlanner()}
SYNTHETIC_WORLD = "synthetic"
#: the PyBullet world of the simulation layer (used when ``--world`` names it)
DEFAULT_WORLD = SYNTHETIC_WORLD
#: the gripper's tolerance: ADD-S of the returned pose (mm)
TOLERANCE_MM = 5.0
#: the issue's targets: (metric, comparison, value), against the full level
TARGETS = (("detection_rate", ">=", 0.95), ("recovery_rate", ">=", 0.90), ("false_alarm_rate", "<=", 0.05))


@dataclass(frozen=True)
class RecoveryOptions:
    """What ``probrob compare recovery`` handles."""

    workpiece: str = option("wedge", "the workpiece of the synthetic world "
                                     f"({', '.join(WORKPIECES)})")

    def __post_init__(self) -> None:
        if self.workpiece not in WORKPIECES:
            raise ValueError(f"workpiece: unknown workpiece {self.workpiece!r}; known: "
                             f"{', '.join(WORKPIECES)}")


@dataclass(frozen=True)
class RecoveryProfile:
    """The size of a recovery comparison."""

    max_episodes: int | None = option(None, "episodes per fault set at most (None: --runs)")
    calibration_runs: int = option(5, "runs of the calibration stage")
    calibration_views: int = option(12, "circle-grid views per calibration run")


RECOVERY_PROFILES = {"full": RecoveryProfile(),
                     "fast": RecoveryProfile(max_episodes=2, calibration_runs=1, calibration_views=8)}


def fault_set_name(faults: Sequence[Any]) -> str:
    """``"reflection+blur"``, ``"none"`` for the clean set."""
    return "+".join(InjectedFault(f).value for f in faults) or "none"


# -- worlds -----------------------------------------------------------------------------------
def resolve_world(world: str | None, options: RecoveryOptions = RecoveryOptions()) -> dict[str, Any]:
    """What ``--world`` names: ``{"kind": "synthetic", "workpiece": options.workpiece}`` or a
    world file (whose workpiece is its own: ``options`` must keep the default workpiece).

    Raises
    ------
    ValueError
        For a workpiece other than the default with a world file.
    FileNotFoundError
        For a world file that does not exist.
    """
    world = DEFAULT_WORLD if world is None else str(world)
    if world == SYNTHETIC_WORLD:
        return {"kind": "synthetic", "workpiece": options.workpiece, "name": world}
    if options.workpiece != RecoveryOptions().workpiece:
        raise ValueError(f"option workpiece: applies to the {SYNTHETIC_WORLD!r} world only; the world "
                         f"{world!r} has its own workpiece")
    path = Path(world)
    looks_like_path = bool(path.suffix) or len(path.parts) > 1
    if looks_like_path and not path.is_file():
        raise FileNotFoundError(f"world: no such world file {world} (or use '{SYNTHETIC_WORLD}')")
    return {"kind": "sim", "path": str(path), "name": world}     # a file or a packaged world name


@functools.lru_cache(maxsize=8)
def _view_model(workpiece: str):
    return build_view_model(WORKPIECES[workpiece]())


def _sim_module():
    """:mod:`probrob.sim.recovery` (imported here: it loads pybullet)."""
    try:
        return importlib.import_module("probrob.sim.recovery")
    except ImportError as exc:
        raise ValueError(f"world: the PyBullet recovery world is not available ({exc}); "
                         f"use --world {SYNTHETIC_WORLD}") from None


def _sim_factory(path: str) -> tuple[Any, Callable]:
    """(view_model, perception_factory) of a simulation world file: its
    :class:`~probrob.sim.recovery.perception.SimPerceptionFactory` and its workpiece."""
    factory = _sim_module().make_perception_factory(path)
    return _view_model(factory.workpiece), factory


def _factory(world: dict[str, Any]) -> tuple[Any, Callable]:
    if world["kind"] == "synthetic":
        return _view_model(world["workpiece"]), synthetic_factory
    return _sim_factory(world["path"])


# -- one scene, all levels ------------------------------------------------------------------------
def as_policy(name: str, value: Any) -> Policy:
    """``value`` as the recovery policy named ``name``.

    A :class:`~probrob.core.policy.Policy` is taken as it is; anything else must be a
    factory taking no arguments that makes one: a Policy subclass, a function, or an
    ``-e module:factory`` / ``-e file.py:factory`` reference of the command line
    (:class:`~probrob.experiments.references.EstimatorReference`, imported here).

    Raises
    ------
    ValueError
        If ``value`` is neither, or its factory does not return a Policy.
    """
    if isinstance(value, Policy):
        return value
    factory = value.load() if isinstance(value, EstimatorReference) else value
    made = factory() if callable(factory) and not isinstance(factory, Policy) else factory
    if not isinstance(made, Policy):
        raise ValueError(f"estimators: {name!r} is a {type(value).__name__} giving "
                         f"{type(made).__name__}; expected a Policy or a factory () -> Policy "
                         f"(known levels: {', '.join(LEVELS)})")
    return made


def run_scene(world: dict[str, Any], faults: Sequence[str], scene_seed: int, levels: Mapping[str, Policy],
              tolerance_mm: float = TOLERANCE_MM) -> dict[str, Any]:
    """One scene under every level in ``levels`` (name -> policy; the same seed): the
    recovery estimator on the world's workpiece with each policy, a JSON-able episode record."""
    view_model, factory = _factory(world)
    out: dict[str, Any] = {"faults": list(faults), "fault_set": fault_set_name(faults),
                           "scene_seed": int(scene_seed), "levels": {}}
    for name, policy in levels.items():
        start = time.perf_counter()
        rec = run_pair_episode(RecoveryEstimator(view_model), policy.clone(), faults, seed=int(scene_seed),
                               level=name, tolerance_mm=tolerance_mm, perception_factory=factory)
        d = asdict(rec)
        d["episode_ms"] = 1e3 * (time.perf_counter() - start)
        for key in ("faults", "mode"):
            d.pop(key)
        d["flagged"] = list(d["flagged"])
        out["levels"][name] = d
    return out


def run_calibration(world: dict[str, Any], seed: int, n_views: int) -> dict[str, Any]:
    """One calibration stage: intrinsics and hand-eye (every method) errors against the truth."""
    if world["kind"] == "sim":
        return _sim_module().calibration_scores(world["path"], n_views=n_views, rng=seed)
    res = calibration_chain(n_views, rng=np.random.SeedSequence([int(seed), 31]))
    i = res.intrinsics
    return {"intrinsics": {"focal_error_px": i.focal_error_px, "principal_point_error_px": i.principal_point_error_px,
                           "mapping_error_px": i.mapping_error_px, "max_mapping_error_px": i.max_mapping_error_px,
                           "reprojection_rms_px": res.rms_px, "n_views_used": res.n_views_used},
            "hand_eye": {m.name.lower(): {"rotation_error_deg": s.rotation_error_deg,
                                          "translation_error_mm": s.translation_error_mm}
                         for m, s in res.hand_eye.items()}}


# -- the comparison ---------------------------------------------------------------------------------
def _rate(values) -> list[float]:
    return [float(bool(v)) for v in values]


def _level_metrics(eps: list[dict], name: str) -> dict[str, list[float]]:
    recs = [(e, e["levels"][name]) for e in eps]
    clean = [r for e, r in recs if not e["faults"]]
    faulty = [r for e, r in recs if e["faults"]]
    posed = [r for _, r in recs if r["returned_pose"]]
    return {
        "detection_rate": _rate(r["detected"] for r in faulty),
        "identification_rate": _rate(r["identified"] for r in faulty),
        "false_alarm_rate": _rate(r["detected"] for r in clean),
        "success_rate": _rate(r["success"] for _, r in recs),
        "recovery_rate": _rate(r["success"] for r in faulty),
        "clean_success_rate": _rate(r["success"] for r in clean),
        "wrong_pose_rate": _rate(r["returned_pose"] and not r["success"] for _, r in recs),
        "n_recovery_actions": [float(r["n_actions"]) for _, r in recs],
        "n_camera_moves": [float(r["n_camera_moves"]) for _, r in recs],
        "n_images": [float(r["n_images"]) for _, r in recs],
        "translation_error_mm": [r["translation_mm"] for r in posed],
        "rotation_error_deg": [r["rotation_deg"] for r in posed],
        "adds_mm": [r["adds_mm"] for r in posed],
    }


def _summaries(values: Mapping[str, list[float]]) -> dict[str, dict]:
    return {k: summarise_runs(v) for k, v in values.items() if len(v)}


def _per_fault(eps: list[dict], name: str) -> dict[str, dict]:
    out = {}
    for fs in dict.fromkeys(e["fault_set"] for e in eps):
        rs = [e["levels"][name] for e in eps if e["fault_set"] == fs]
        posed = [r for r in rs if r["returned_pose"]]
        med = (lambda key: float(np.median([r[key] for r in posed])) if posed else float("nan"))
        out[fs] = {"episodes": len(rs),
                   "detection_rate": float(np.mean([r["detected"] for r in rs])),
                   "identification_rate": float(np.mean([r["identified"] for r in rs])),
                   "success_rate": float(np.mean([r["success"] for r in rs])),
                   "wrong_pose_rate": float(np.mean([r["returned_pose"] and not r["success"] for r in rs])),
                   "mean_actions": float(np.mean([r["n_actions"] for r in rs])),
                   "mean_camera_moves": float(np.mean([r["n_camera_moves"] for r in rs])),
                   "median_adds_mm": med("adds_mm"), "median_translation_error_mm": med("translation_mm"),
                   "median_rotation_error_deg": med("rotation_deg")}
    return out


def _targets(doc: dict) -> dict[str, dict]:
    full = doc["estimators"].get("full")
    out = {}
    for metric, op, value in TARGETS:
        m = None if full is None else full["metrics"].get(metric)
        got = float("nan") if m is None else m["mean"]
        met = bool(np.isfinite(got) and (got >= value if op == ">=" else got <= value))
        out[metric] = {"target": f"{op} {value:g}", "full": got, "met": met}
    return out


def _calibration_summary(cals: list[dict]) -> dict[str, Any]:
    if not cals:
        return {}
    intr = {k: summarise_runs([c["intrinsics"][k] for c in cals]) for k in cals[0]["intrinsics"]}
    he = {m: {k: summarise_runs([c["hand_eye"][m][k] for c in cals]) for k in cals[0]["hand_eye"][m]}
          for m in cals[0]["hand_eye"]}
    return {"runs": len(cals), "intrinsics": intr, "hand_eye": he}


def run_recovery_comparison(spec: ScenarioSpec, *, runs: int, seed: int, jobs: int, world: str | None,
                            options: RecoveryOptions, profile: RecoveryProfile,
                            estimators: Mapping[str, Any] | None = None, progress: bool = False,
                            max_frames: int = 0, fault_sets: Sequence[Sequence[Any]] | None = None,
                            calibration: bool = True) -> dict[str, Any]:
    """The ``run`` hook of the recovery spec (see the module docstring); returns the document.

    Parameters
    ----------
    spec : ScenarioSpec
    runs : int
        Episodes per fault set (capped at ``profile.max_episodes``).
    seed : int
        Scene seeds are ``seed + i``, ``i < runs``, the same for every fault set and level.
    jobs : int
        joblib ``n_jobs`` over the scenes (each scene runs every level).
    world : str or None
        ``"synthetic"`` (default) or a simulation world file.
    options : RecoveryOptions
        The synthetic world's workpiece.
    profile : RecoveryProfile
        Episodes at most, calibration runs and views.
    estimators : mapping of level name -> Policy, optional
        The selected levels (all three of :data:`LEVELS` by default); any policy proposing
        recovery actions from the :class:`~probrob.recovery.estimator.RecoveryBelief` runs.
    progress : bool
    max_frames : int
        Unused (no belief animation).
    fault_sets : sequence of fault tuples, optional
        Instead of :data:`DEFAULT_FAULT_SETS`.
    calibration : bool, default True
        Also run the calibration stage.
    """
    from joblib import delayed

    where = resolve_world(world, options)
    levels = {name: as_policy(name, value)
              for name, value in (LEVELS if estimators is None else estimators).items()}
    if not levels:
        raise ValueError(f"estimators: expected a mapping of level name -> Policy (known: {', '.join(LEVELS)}), "
                         "got none")
    names = list(levels)
    n_eps = int(runs) if profile.max_episodes is None else min(int(runs), profile.max_episodes)
    sets = DEFAULT_FAULT_SETS if fault_sets is None else tuple(tuple(f) for f in fault_sets)
    sets = [[InjectedFault(f).value for f in fs] for fs in sets]
    tasks = [delayed(run_scene)(where, fs, seed + i, levels) for fs in sets for i in range(n_eps)]
    n_cal = profile.calibration_runs if calibration else 0
    tasks += [delayed(run_calibration)(where, seed + i, profile.calibration_views) for i in range(n_cal)]
    results = execute(tasks, int(jobs), progress, f"{spec.name}: {len(tasks)} tasks")
    eps, cals = results[:len(results) - n_cal], results[len(results) - n_cal:]
    doc: dict[str, Any] = {
        "scenario": spec.name, "world": where["name"], "seed": int(seed), "runs": n_eps,
        "versions": versions(), "episodes_per_fault_set": n_eps, "tolerance_mm": TOLERANCE_MM,
        "fault_sets": [fault_set_name(fs) for fs in sets],
        "scene_seeds": [seed + i for i in range(n_eps)],
        "estimators": {},
    }
    for name in names:
        ms = np.array([e["levels"][name]["episode_ms"] for e in eps])
        per_image = np.array([e["levels"][name]["episode_ms"] / max(e["levels"][name]["n_images"], 1) for e in eps])
        doc["estimators"][name] = {
            "metrics": _summaries(_level_metrics(eps, name)),
            "per_fault": _per_fault(eps, name),
            "timing": {"step_ms_median": float(np.median(per_image)), "episode_ms_median": float(np.median(ms)),
                       "episode_ms_p90": float(np.percentile(ms, 90))},
        }
    doc["targets"] = _targets(doc)
    doc["calibration"] = _calibration_summary(cals)
    for e in eps:
        for r in e["levels"].values():
            r.pop("episode_ms")
    doc["episodes"] = eps
    return doc


# -- the table ---------------------------------------------------------------------------------------
def _pct(v: Any) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:.0f} %"


def recovery_table(doc: dict) -> str:
    """Per fault set: detection, success per level, actions, camera moves and pose error of
    the full loop; then the levels overall, the targets and the calibration stage."""
    levels = list(doc["estimators"])
    rows = []
    head = ["faults", "detected", "identified", *[f"success {n}" for n in levels],
            *[f"wrong pose {n}" for n in levels], "actions", "camera moves", "ADD-S mm (median)"]
    rows += [head, ["---"] + ["---:"] * (len(head) - 1)]
    checked = next((n for n in ("full", "indicators") if n in levels), levels[-1])
    for fs in doc.get("fault_sets", []):
        pf = {n: doc["estimators"][n]["per_fault"].get(fs, {}) for n in levels}
        c = pf[checked]
        rows.append([fs, _pct(c.get("detection_rate")), _pct(c.get("identification_rate")),
                     *[_pct(pf[n].get("success_rate")) for n in levels],
                     *[_pct(pf[n].get("wrong_pose_rate")) for n in levels],
                     _fmt(c.get("mean_actions"), 2), _fmt(c.get("mean_camera_moves"), 2),
                     _fmt(c.get("median_adds_mm"), 2)])
    text = "".join("| " + " | ".join(r) + " |\n" for r in rows)
    text += f"\n(detected, identified, actions, camera moves, ADD-S: level '{checked}'; " \
            f"success = ADD-S <= {doc.get('tolerance_mm', TOLERANCE_MM):g} mm)\n\n"
    keys = ["detection_rate", "false_alarm_rate", "success_rate", "recovery_rate", "wrong_pose_rate",
            "n_recovery_actions", "n_camera_moves", "translation_error_mm", "rotation_error_deg"]
    head = ["level", *keys, "ms / image (median)"]
    rows = [head, ["---"] + ["---:"] * (len(head) - 1)]
    for n in levels:
        m = doc["estimators"][n]["metrics"]
        cells = [n]
        for k in keys:
            s = m.get(k)
            cells.append("n/a" if s is None else
                         _pct(s["mean"]) if k.endswith("_rate") else _fmt(s["mean"], 3) if "error" not in k
                         else f"{_fmt(s['median'], 3)} (median)")
        cells.append(_fmt(doc["estimators"][n].get("timing", {}).get("step_ms_median"), 3))
        rows.append(cells)
    text += "".join("| " + " | ".join(r) + " |\n" for r in rows)
    targets = doc.get("targets") or {}
    if targets:
        text += "\ntargets (full): " + "; ".join(
            f"{k} {_pct(t['full'])} ({t['target']}: {'met' if t['met'] else 'NOT met'})" for k, t in targets.items()) + "\n"
    cal = doc.get("calibration") or {}
    if cal:
        i = cal["intrinsics"]
        text += (f"\ncalibration ({cal['runs']} runs): focal {_fmt(i['focal_error_px']['mean'])} px, principal point "
                 f"{_fmt(i['principal_point_error_px']['mean'])} px, mapping {_fmt(i['mapping_error_px']['mean'])} px "
                 f"(max {_fmt(i['max_mapping_error_px']['mean'])}), reprojection rms "
                 f"{_fmt(i['reprojection_rms_px']['mean'])} px\n\n")
        rows = [["hand-eye method", "rotation error deg", "translation error mm"], ["---", "---:", "---:"]]
        for m, s in cal["hand_eye"].items():
            rows.append([m, f"{_fmt(s['rotation_error_deg']['mean'])} ± {_fmt(s['rotation_error_deg']['std'], 2)}",
                         f"{_fmt(s['translation_error_mm']['mean'])} ± {_fmt(s['translation_error_mm']['std'], 2)}"])
        text += "".join("| " + " | ".join(r) + " |\n" for r in rows)
    return text


def _no_scenario(world: str | None, options: Any, profile: Any) -> Any:
    raise ValueError("scenario: 'recovery' runs closed-loop episodes through its own comparison "
                     "(probrob.experiments.compare('recovery')), not a recorded Scenario")


def _no_metrics(result: Any) -> dict[str, float]:
    raise ValueError("scenario: 'recovery' computes its metrics in run_recovery_comparison")


RECOVERY = register_scenario(ScenarioSpec(
    name="recovery",
    description="Vision fault detection and recovery (Blessing/Lanser/Zierl): no error handling, "
                "indicators only and full recovery on the same fault-injected episodes",
    make_scenario=_no_scenario,
    estimators=dict(LEVELS),
    default_estimators=tuple(LEVELS),
    metrics=_no_metrics,
    default_world=DEFAULT_WORLD,
    default_runs=20,
    run="probrob.experiments.recovery:run_recovery_comparison",
    table="probrob.experiments.recovery:recovery_table",
    figures="probrob.viz.recovery:recovery_figures",
    options=RecoveryOptions,
    profiles=RECOVERY_PROFILES,
))
