"""``probrob compare recovery_nbv``: next-best-view against a fixed camera move and no move.

Beyond the paper: Blessing, Lanser and Zierl's controlled camera move ("Vision-based
handling with a mobile robot", sec. "Error-Handling") as a next-best-view choice on the
belief of the RBPF tracker (Naik et al., "Multi-view object pose distribution tracking for
pre-grasp planning on mobile robots"). Each run:

1. one object of ``worlds/tracking_table.toml`` (run ``i`` tracks ``objects[i % 8]``, so 16
   runs see every object twice; symmetric ones are where a good view matters) and an
   approach of :class:`~probrob.sim.tracking.scenario.TrackingScenario`, tracked by the single-view
   RBPF (the robot camera, the one the robot can move; :class:`TrackingRBPF`);
2. at the end of the approach the strategies, each a :class:`~probrob.core.policy.Policy`
   on the filter's belief over the candidate moves of
   :func:`~probrob.sim.tracking.nbv.orbit_candidates` about the *estimated* object,
   propose a move: ``nbv`` (:class:`~probrob.tracking.nbv.NextBestView`, the lowest
   expected entropy, its noise model calibrated on the object's codebook renders; it
   scores every candidate, and its scores give every strategy's expected reduction),
   ``fixed`` (an orbit of 30 degrees, :data:`~probrob.tracking.nbv.FIXED_MOVE`,
   :class:`~probrob.tracking.nbv.FixedMovePolicy`), ``none`` (stay and look again,
   :class:`~probrob.tracking.nbv.StayPolicy`) and two more baselines, ``closer``
   (straight towards the object to 3/4 of the distance,
   :data:`~probrob.tracking.nbv.CLOSER_MOVE`: is nbv more than "go closer"?) and
   ``random`` (a seeded random candidate move, :class:`~probrob.tracking.nbv.RandomMovePolicy`);
3. the strategies branch from the same filter (copies, same generator state): each
   executes its move (:func:`~probrob.sim.tracking.nbv.execute_move`, same noise seed) and
   the filter copy takes one step, ``predict`` with the move's control and ``update`` with
   the new view.

Metrics per strategy and run (entropies in nats, see :mod:`probrob.tracking.entropy`):
``entropy_{before,after}_nats`` (total), ``orientation_entropy_{before,after}_nats``,
``translation_entropy_{before,after}_nats``, ``expected_reduction_nats`` (the planner's
``H(b) - E[H | v]`` for the strategy's move), its two parts
``expected_{orientation,translation}_entropy_after_nats``, ``realised_reduction_nats``,
``translation_error_{before,after}_mm``, ``orientation_error_{before,after}_deg``,
``adds_{before,after}_mm`` (ADD-S), ``true_bin_in_top_l`` (1 if the true orientation's bin
is among the L heaviest of the marginal after the move, L = the filter's
``n_best_orientations``),
``object_index``, ``move_index``, ``move_azimuth_deg``, ``move_elevation_deg``,
``move_distance_scale``, ``object_seen_after``.

Timing per strategy: ``step_ms_median`` (the filter step after the move) and, for ``nbv``,
``plan_ms_median`` (scoring every candidate).

Measured (full settings, 16 runs each at seeds 0 and 1, 32 runs, 2 of each object per seed):
realised reduction nbv 2.83 nats (expected 2.64), random move 2.12, fixed orbit 1.57, closer
0.14, none 0.13; nbv minus fixed 1.26 +- 0.29 (standard error; nbv larger in 27 of 32 runs),
minus random 0.71 +- 0.27 (23 of 32). Median translation error after the move 9.8 / 11.5 /
13.2 / 15.4 / 20.5 mm (nbv / random / fixed / closer / none; 25.5 before), ADD-S 8.1 / 10.2
/ 9.9 / 12.5 / 14.9 mm, true bin in the top 20: 78 / 69 / 66 / 56 / 56 %. The planner
over-predicts what a second look from (nearly) the same viewpoint adds (none: expected
1.5, realised 0.1 nats): its predicted codes carry fresh noise, while the real second
image repeats the first one's errors.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.experiments.options import option
from probrob.experiments.registry import ScenarioSpec, register_scenario
from probrob.experiments.runner import scenario_seed, summarise_runs, versions
from probrob.experiments.tracking import TrackingOptions, TrackingRBPF, add_metrics, pose_errors

__all__ = ["STRATEGIES", "NbvProfile", "NBV_PROFILES", "compare_nbv", "run_nbv_episode",
           "nbv_table", "RECOVERY_NBV"]

STRATEGIES = ("nbv", "fixed", "none", "closer", "random")


@dataclass(frozen=True)
class NbvProfile:
    """The scenario's, the filter's and the planner's sizes of a next-best-view comparison."""

    n_steps: int = option(4, "steps of the approach before the move")
    step_deg: float = option(10.0, "rotation grid spacing (deg) of the codebook")
    n_particles: int = option(100, "particles of the filter")
    n_hypotheses: int = option(32, "pose hypotheses the planner scores each move with")
    azimuths_deg: tuple[float, ...] = option((-60.0, -30.0, 0.0, 30.0, 60.0),
                                             "candidate orbits about the object (deg)")
    elevations_deg: tuple[float, ...] = option((0.0, 25.0), "candidate elevations (deg)")
    distance_scales: tuple[float, ...] = option((1.0, 0.75), "candidate distances (x the current)")
    objects: tuple[str, ...] = option((), "the object pool when the option objects is empty "
                                          "(empty: the world's)")


NBV_PROFILES = {"full": NbvProfile(),
                "fast": NbvProfile(n_steps=2, step_deg=15.0, n_particles=20, n_hypotheses=8,
                                   azimuths_deg=(-30.0, 0.0, 30.0), objects=("duck", "cube"))}


def _child(ss: np.random.SeedSequence, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, *key))


#: (world file, its mtime, object, grid) -> (codebook, encoder), per process: the scenario's
#: codebook() refits the PCA encoder on every call (seconds), though the codebook is cached.
_MODELS: dict[tuple, tuple] = {}


def _models(sc: Any) -> tuple:
    path = Path(sc.world_path)
    key = (str(path), path.stat().st_mtime_ns, sc.object_name, sc.grid.key)
    if key not in _MODELS:
        if len(_MODELS) >= 8:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = sc.codebook()
    return _MODELS[key]


def _world_config(world_name: str) -> Any:
    """The ``[tracking]`` table of ``world_name`` (its objects, its robot camera)."""
    from probrob.sim.paths import resolve_world_path
    from probrob.sim.tracking import read_tracking_config
    from probrob.sim.worldfile import read_world_file

    return read_tracking_config(read_world_file(resolve_world_path(world_name)))


def _entropy_keys(prefix: str, H: Any) -> dict[str, float]:
    return {f"entropy_{prefix}_nats": H.total, f"orientation_entropy_{prefix}_nats": H.orientation,
            f"translation_entropy_{prefix}_nats": H.translation}


def _top_l(belief: Any, rotvec: np.ndarray, L: int) -> float:
    p = belief.marginal_histogram()
    k = belief.bin_of(Rotation.from_rotvec(rotvec))
    return float(np.sum(p > p[k]) < L)                  # fewer than L bins heavier than truth


def run_nbv_episode(run: int, run_seed: np.random.SeedSequence, world: str | None,
                    options: TrackingOptions, profile: NbvProfile,
                    strategies: tuple = STRATEGIES) -> dict[str, Any]:
    """One run of the comparison (module docstring); returns per-strategy metrics and times.

    BLAS runs single-threaded here: the PCA encoder's fit (refitted by the scenario's
    ``codebook()``) sums in a thread-count dependent order, and joblib's workers get fewer
    BLAS threads than the main process, so the same seed would give embeddings that differ
    by ~4e-6 with ``jobs=2`` and ``jobs=1`` (enough to flip a decision downstream).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return _run_nbv_episode(run, run_seed, world, options, profile, strategies)


class LiveViews:
    """The simulator side of one run: the approach, the models, the candidate moves' views.

    :func:`score_nbv` asks it for everything the world gives (a recording of the run,
    :mod:`probrob.recordings.nbv`, answers the same questions from files): ``first_observation``,
    ``prior``, :meth:`approach` (the steps' ``(control, observation)``; ``last_info`` after
    it), :meth:`models`, :meth:`calibrate`, :meth:`candidates`, :meth:`execute` and
    :meth:`model_points`, and the facts ``objects`` (the world's), ``object_name``,
    ``object_index``, ``robot_camera``, ``crop_size_m`` and ``min_object_pixels``.
    """

    def __init__(self, run: int, run_seed: np.random.SeedSequence, world: str | None,
                 options: TrackingOptions, profile: NbvProfile):
        from probrob.sim.tracking import TrackingScenario
        from probrob.tracking import RotationGrid

        world_name = world or "tracking_table"
        config = _world_config(world_name)
        pool = options.objects or profile.objects or config.objects
        self.objects = tuple(config.objects)
        self.object_name = pool[run % len(pool)]
        self.object_index = config.objects.index(self.object_name)
        self.robot_camera = config.robot_camera
        self.sc = TrackingScenario(world_name, self.object_name, n_steps=profile.n_steps,
                                   grid=RotationGrid(profile.step_deg),
                                   cameras=(self.robot_camera,))  # only the camera the robot moves
        self.first_observation, self.last_info = self.sc.reset(seed=scenario_seed(run_seed))
        self.prior = self.sc.prior
        self.crop_size_m = self.sc.config.crop_size_m
        self.min_object_pixels = self.sc.config.min_object_pixels

    def models(self) -> tuple:
        return _models(self.sc)

    def approach(self) -> Iterator[tuple[Any, Any]]:
        for _ in range(self.sc.n_steps):
            control, obs, self.last_info = self.sc.step()
            yield control, obs

    def calibrate(self, encoder: Any, codebook: Any, rng: Any) -> dict:
        from probrob.sim.tracking.nbv import calibrate_observation_model

        return calibrate_observation_model(self.sc, encoder, codebook=codebook, rng=rng)

    def candidates(self, T_w_cr: np.ndarray, translation_mean: Any, profile: NbvProfile) -> list:
        from probrob.sim.tracking.nbv import object_estimate_world, orbit_candidates

        return orbit_candidates(T_w_cr, object_estimate_world(T_w_cr, translation_mean),
                                azimuths_deg=profile.azimuths_deg,
                                elevations_deg=profile.elevations_deg,
                                distance_scales=profile.distance_scales)

    def execute(self, index: int, candidate: Any, seed: Any) -> Any:
        """Candidate ``index``'s move (``candidate``) from the end of the approach."""
        from probrob.sim.tracking.nbv import execute_move

        return execute_move(self.sc, self.last_info, candidate, seed=seed)

    def model_points(self) -> np.ndarray:
        return self.sc.model_points()

    def close(self) -> None:
        self.sc.close()


def _run_nbv_episode(run: int, run_seed: np.random.SeedSequence, world: str | None,
                     options: TrackingOptions, profile: NbvProfile, strategies: tuple) -> dict[str, Any]:
    views = LiveViews(run, run_seed, world, options, profile)
    try:
        return score_nbv(run, run_seed, views, profile, strategies)
    finally:
        views.close()


def score_nbv(run: int, run_seed: np.random.SeedSequence, views: Any, profile: NbvProfile,
              strategies: tuple) -> dict[str, Any]:
    """One run on ``views`` (:class:`LiveViews` or a recording's): per-strategy metrics."""
    from probrob.tracking.entropy import belief_entropy
    from probrob.tracking.nbv import (CLOSER_MOVE, FIXED_MOVE, FixedMovePolicy, NextBestView,
                                      RandomMovePolicy, StayPolicy, clone_filter)

    s = profile
    robot = views.robot_camera
    codebook, encoder = views.models()
    rbpf = TrackingRBPF(codebook, encoder, cameras=(robot,), n_particles=s.n_particles,
                        crop_size_m=views.crop_size_m)
    rbpf.reset(views.prior, rng=_child(run_seed, 1))
    rbpf.update(views.first_observation)
    for control, obs in views.approach():
        rbpf.step(control, obs)
    info = views.last_info
    before = belief_entropy(rbpf.belief_)
    est0 = rbpf.estimate().state[:6]
    t0, r0 = pose_errors(est0[None], info["truth"][None])
    cal = views.calibrate(encoder, codebook, rng=_child(run_seed, 2))
    T_w_cr = info["T_world_camera_odometry"]
    candidates = views.candidates(T_w_cr, rbpf.belief_.translation_mean(), s)
    policies = {
        "nbv": NextBestView(rbpf, candidates, s.n_hypotheses,
                            embedding_noise_std=cal["embedding_noise_std"],
                            crop_offset_scale=cal["crop_offset_scale"],
                            crop_zoom_scale=cal["crop_zoom_scale"]).reset(rng=_child(run_seed, 3)),
        "fixed": FixedMovePolicy(candidates, FIXED_MOVE).reset(),
        "none": StayPolicy(candidates).reset(),
        "closer": FixedMovePolicy(candidates, CLOSER_MOVE).reset(),
        "random": RandomMovePolicy(candidates).reset(rng=_child(run_seed, 5))}
    start = time.perf_counter()
    planned = policies["nbv"].propose(rbpf.belief_)           # scores every candidate
    plan_ms = 1e3 * (time.perf_counter() - start)
    decision = planned.decision
    points = views.model_points()
    adds0 = add_metrics(est0, info["truth"], points)[1]
    out: dict[str, Any] = {"run": run, "object": views.object_name, "object_index": views.object_index,
                           "calibration": cal, "candidates": [c.name for c in candidates],
                           "strategies": {}}
    for name in strategies:
        f = clone_filter(rbpf)
        choice = planned if name == "nbv" else policies[name].propose(f.belief_)
        k = choice.index
        move = views.execute(k, choice.candidate, seed=_child(run_seed, 4))
        start = time.perf_counter()
        f.predict(move.control).update(move.observation)
        step_ms = 1e3 * (time.perf_counter() - start)
        after = belief_entropy(f.belief_)
        state = f.estimate().state[:6]
        t1, r1 = pose_errors(state[None], move.truth[None])
        m = {"object_index": float(out["object_index"]), **_entropy_keys("before", before),
             **_entropy_keys("after", after),
             "expected_reduction_nats": decision.expected_reduction(k),
             "expected_orientation_entropy_after_nats": decision.scores[k].expected.orientation,
             "expected_translation_entropy_after_nats": decision.scores[k].expected.translation,
             "realised_reduction_nats": before.total - after.total,
             "translation_error_before_mm": float(t0[0]),
             "orientation_error_before_deg": float(r0[0]),
             "translation_error_after_mm": float(t1[0]),
             "orientation_error_after_deg": float(r1[0]),
             "adds_before_mm": adds0,
             "adds_after_mm": add_metrics(state, move.truth, points)[1],
             "true_bin_in_top_l": _top_l(f.belief_, move.truth[3:6], f.n_best_orientations),
             "object_seen_after": float(move.object_pixels[robot] >= views.min_object_pixels),
             "move_index": float(k),
             **{f"move_{key}": float(v) for key, v in (candidates[k].params or {}).items()}}
        m = {key: float(v) for key, v in m.items()}
        out["strategies"][name] = {"metrics": m, "step_ms": step_ms,
                                   "plan_ms": plan_ms if name == "nbv" else 0.0}
    return out


def compare_nbv(spec: ScenarioSpec, *, runs: int, seed: int, jobs: int, world: str | None,
                options: TrackingOptions, profile: NbvProfile,
                estimators: Mapping[str, Any] | None = None, progress: bool = False,
                max_frames: int = 0) -> dict[str, Any]:
    """The ``run`` hook of ``recovery_nbv``: ``runs`` episodes, every strategy on each.

    ``options.objects`` (else ``profile.objects``, else the world's) is the object pool;
    ``max_frames`` is unused (no belief animation).

    Returns
    -------
    dict
        A results document: ``scenario``, ``world``, ``seed``, ``runs``, ``n_steps``,
        ``versions``, ``run_seeds``, ``scenario_info`` (objects, candidates, calibrations,
        settings) and ``estimators`` (per strategy ``metrics`` of
        :func:`~probrob.experiments.runner.summarise_runs` and ``timing``).
    """
    from joblib import delayed

    from probrob.experiments.runner import _execute

    names = tuple(estimators) if estimators else STRATEGIES
    unknown = [n for n in names if n not in STRATEGIES]
    if unknown:
        raise ValueError(f"estimators: unknown strategies {unknown}; known: {list(STRATEGIES)}")
    known = _world_config(world or spec.default_world).objects
    for name in options.objects or profile.objects:
        if name not in known:
            raise ValueError(f"objects: expected names from {known}, got {name!r}")
    run_seeds = np.random.SeedSequence(int(seed)).spawn(int(runs))
    tasks = [delayed(run_nbv_episode)(i, ss, world, options, profile, names)
             for i, ss in enumerate(run_seeds)]
    results = _execute(tasks, int(jobs), progress, f"{spec.name}: {runs} runs")
    from probrob.sim.paths import resolve_world_path

    world_name = world or spec.default_world
    return nbv_document(spec, results, names, seed=int(seed),
                        world_path=str(resolve_world_path(world_name)),
                        objects=list(_world_config(world_name).objects), profile=profile)


def nbv_document(spec: ScenarioSpec, results: list[dict], names: tuple, *, seed: int,
                 world_path: str, objects: list[str], profile: NbvProfile) -> dict[str, Any]:
    """The results document of the per-run records of :func:`score_nbv` (run 0 first)."""
    runs = len(results)
    run_seeds = np.random.SeedSequence(seed).spawn(runs)
    doc: dict[str, Any] = {
        "scenario": spec.name, "world": world_path, "seed": seed, "runs": runs,
        "n_steps": profile.n_steps + 1,
        "versions": versions(), "run_seeds": [scenario_seed(ss) for ss in run_seeds],
        "scenario_info": {"objects": objects,
                          "run_objects": [r["object"] for r in results],
                          "candidates": results[0]["candidates"],
                          "calibration": [r["calibration"] for r in results],
                          "settings": {k: (list(v) if isinstance(v, tuple) else v)
                                       for k, v in asdict(profile).items() if k != "objects"}},
        "estimators": {}}
    for name in names:
        per_run = [r["strategies"][name] for r in results]
        keys = list(dict.fromkeys(k for p in per_run for k in p["metrics"]))
        doc["estimators"][name] = {
            "metrics": {k: summarise_runs([p["metrics"].get(k, math.nan) for p in per_run])
                        for k in keys},
            "timing": {"step_ms_median": float(np.median([p["step_ms"] for p in per_run])),
                       "plan_ms_median": float(np.median([p["plan_ms"] for p in per_run]))}}
    return doc


# -- table ---------------------------------------------------------------------------------
_COLUMNS = (("entropy_before_nats", "H before"), ("entropy_after_nats", "H after"),
            ("orientation_entropy_after_nats", "H_R after"),
            ("translation_entropy_after_nats", "H_T after"),
            ("expected_reduction_nats", "expected dH"), ("realised_reduction_nats", "realised dH"),
            ("translation_error_after_mm", "t err (mm)"),
            ("orientation_error_after_deg", "R err (deg)"), ("adds_after_mm", "ADD-S (mm)"),
            ("true_bin_in_top_l", "true bin in top-L"))


def nbv_table(doc: dict, *, digits: int = 3) -> str:
    """Markdown: per strategy the run means (all runs, then per object) of the main metrics,
    and how often nbv's realised reduction beats the fixed move's and no move's."""
    def fmt(v: float) -> str:
        return "n/a" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"

    ests = list(doc["estimators"])
    names = (doc.get("scenario_info") or {}).get("objects") or []
    rows = ["| object | strategy | runs | " + " | ".join(c for _, c in _COLUMNS) + " |",
            "|---|---|---:|" + "---:|" * len(_COLUMNS)]
    first = doc["estimators"][ests[0]]["metrics"]["object_index"]["runs"]
    groups = {"all": list(range(len(first)))}
    for i, o in enumerate(first):
        groups.setdefault(names[int(o)] if int(o) < len(names) else str(int(o)), []).append(i)
    for obj in ["all"] + sorted(k for k in groups if k != "all"):
        idx = groups[obj]
        for est in ests:
            m = doc["estimators"][est]["metrics"]
            vals = [fmt(float(np.mean([m[k]["runs"][i] for i in idx]))) if k in m else "n/a"
                    for k, _ in _COLUMNS]
            rows.append(f"| {obj} | {est} | {len(idx)} | " + " | ".join(vals) + " |")
    if "nbv" in ests:
        nbv = doc["estimators"]["nbv"]["metrics"]["realised_reduction_nats"]["runs"]
        for other in (e for e in ests if e != "nbv"):
            o = doc["estimators"][other]["metrics"]["realised_reduction_nats"]["runs"]
            wins = sum(a > b for a, b in zip(nbv, o))
            rows.append("")
            rows.append(f"nbv's realised reduction exceeds {other}'s in {wins} of {len(nbv)} runs.")
    return "\n".join(rows) + "\n"


def _not_by_runner(*args: Any) -> Any:
    raise ValueError("recovery_nbv: runs through its run hook (compare_nbv), not the "
                     "episode runner")


RECOVERY_NBV = register_scenario(ScenarioSpec(
    name="recovery_nbv",
    description="Next-best-view camera move from the RBPF belief's expected entropy, against "
                "a fixed move and no move (beyond Blessing, Lanser and Zierl's controlled move)",
    make_scenario=_not_by_runner,
    estimators={name: name for name in STRATEGIES},
    default_estimators=STRATEGIES,
    metrics=_not_by_runner,
    default_world="tracking_table",
    default_runs=16,
    table="probrob.experiments.nbv:nbv_table",
    figures="probrob.viz.nbv:nbv_figures",
    run="probrob.experiments.nbv:compare_nbv",
    options=TrackingOptions,
    profiles=NBV_PROFILES,
))
