"""Side-by-side comparison of estimators on the same recorded episodes.

For every run ``i`` the runner

1. builds the scenario and records ONE episode (``reset`` with the run's scenario seed,
   then ``n_steps`` calls of ``step``), keeping controls, observations and ``info["truth"]``;
2. makes every selected estimator from the live scenario (its public models) and, if the
   spec has a ``prior`` hook, the prior from the live scenario too (public facts only, such
   as an announced start), closes the scenario, and feeds each estimator the same recorded
   controls and observations: ``reset(prior, rng=...)``, ``update(first_observation)``, then
   ``step(control, observation)``;
3. reduces each (estimator, episode) pair to the scenario's metrics and to compact traces.

Seeds: run ``i`` owns child ``i`` of ``SeedSequence(seed)``. The scenario seed is that
child's sub-sequence ``(0,)``; an estimator's seed is ``(1, crc32(name))``, so it depends
neither on which other estimators run nor on their order. Estimators never see ``info``.

Runs go through joblib (``jobs``); with ``dask_scheduler`` they go to a Dask cluster
through ``joblib.parallel_config(backend="dask")``. Results do not depend on either.
"""

from __future__ import annotations

import os
import platform
import time
import zlib
from importlib import metadata
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from probrob.core.scenario import SCENARIO_MEMBERS
from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import FAST_PROFILE, check_world, options_json, profile_name
from probrob.experiments.parallel import dask_backend, execute
from probrob.experiments.checkpoint import RunStore, using_store
from probrob.experiments.registry import ScenarioSpec, get_scenario
from probrob.experiments.snapshots import snapshot, snapshot_steps

SIGNIFICANT_DIGITS = 6  # traces are stored with this many significant digits
_VERSION_PACKAGES = ("probrob", "numpy", "scipy", "pybullet", "filterpy")


# -- seeds -----------------------------------------------------------------------------
def _child(ss: np.random.SeedSequence, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, *key))


def scenario_seed(run_seed: np.random.SeedSequence) -> int:
    """The integer passed to ``scenario.reset(seed=...)`` in the run owning ``run_seed``."""
    return int(_child(run_seed, 0).generate_state(1, dtype=np.uint32)[0])


def estimator_seed(run_seed: np.random.SeedSequence, name: str) -> np.random.SeedSequence:
    """The seed passed to ``estimator.reset(rng=...)``: a function of the run and the name only."""
    return _child(run_seed, 1, zlib.crc32(name.encode("utf-8")))


def versions() -> dict[str, str]:
    """Versions of probrob and of the packages results depend on (no imports)."""
    out = {}
    for pkg in _VERSION_PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    out["python"] = platform.python_version()
    return out


# -- one run ---------------------------------------------------------------------------
def _truth(info: Any, where: str) -> np.ndarray:
    if not isinstance(info, Mapping) or "truth" not in info:
        raise ValueError(f"scenario: {where} returned an info without 'truth'")
    return np.asarray(info["truth"], dtype=np.float64).reshape(-1)


def record_episode(scenario: Any, seed: int) -> dict[str, Any]:
    """Reset ``scenario`` with ``seed`` and record one episode.

    Returns
    -------
    dict
        ``first_observation``, ``controls`` (list of n_steps), ``observations`` (list of
        n_steps) and ``truth`` (ndarray of shape (n_steps + 1, truth_dim)).
    """
    obs0, info0 = scenario.reset(seed=seed)
    truths = [_truth(info0, "reset()")]
    controls, observations = [], []
    for _ in range(int(scenario.n_steps)):
        control, obs, info = scenario.step()
        controls.append(control)
        observations.append(obs)
        truths.append(_truth(info, "step()"))
    return {"first_observation": obs0, "controls": controls, "observations": observations,
            "truth": np.vstack(truths)}


def _log_prob(estimate: Any, truth: np.ndarray) -> float:
    belief = estimate.belief
    if belief is not None and truth.size > belief.dim:
        truth = truth[: belief.dim]
    return float(estimate.log_prob(truth))


def run_estimator(estimator: Any, episode: Mapping[str, Any], rng: Any,
                  frames: Sequence[int] = (), *, prior: Any = None,
                  snapshot_fn: Callable[[Any], dict] | None = None) -> dict[str, Any]:
    """Feed a recorded ``episode`` to ``estimator``; return its per-step record.

    ``prior`` is passed to ``estimator.reset``; ``snapshot_fn`` (default :func:`snapshot`)
    makes the belief snapshots of the steps in ``frames``.

    Returns
    -------
    dict
        ``states`` (n_steps + 1, state_dim), ``spreads`` and ``log_probs`` (n_steps + 1,),
        ``step_seconds`` (n_steps,) and ``snapshots`` (one :func:`snapshot` per step in
        ``frames``).
    """
    truth = episode["truth"]
    frames = set(frames)
    snapshot_fn = snapshot if snapshot_fn is None else snapshot_fn
    states, spreads, log_probs, seconds, snaps = [], [], [], [], []

    def keep(t: int, est: Any) -> None:
        states.append(np.asarray(est.state, dtype=np.float64).reshape(-1))
        spreads.append(float(est.spread))
        log_probs.append(_log_prob(est, truth[t]))
        if t in frames:
            snaps.append({"step": t, **snapshot_fn(est.belief)})

    estimator.reset(prior, rng=rng)
    estimator.update(episode["first_observation"])
    keep(0, estimator.estimate())
    for t, (control, obs) in enumerate(zip(episode["controls"], episode["observations"]), 1):
        start = time.perf_counter()
        est = estimator.step(control, obs)
        seconds.append(time.perf_counter() - start)
        keep(t, est)
    return {"states": np.vstack(states), "spreads": np.asarray(spreads),
            "log_probs": np.asarray(log_probs), "step_seconds": np.asarray(seconds),
            "snapshots": snaps}


def _check_scenario(spec: ScenarioSpec, scenario: Any) -> None:
    """The scenario contract (:class:`probrob.core.scenario.Scenario`), before the episode."""
    # hasattr, not isinstance(scenario, Scenario): from Python 3.12 a runtime protocol check
    # looks attributes up statically, so a __getattr__ that raises would pass it
    missing = [m for m in SCENARIO_MEMBERS if not hasattr(scenario, m)]
    if missing:
        raise ValueError(f"scenario: make_scenario of {spec.name!r} returned a "
                         f"{type(scenario).__name__} without {', '.join(missing)} "
                         "(see probrob.core.scenario.Scenario)")


#: What the runner uses of an estimator (the Estimator contract; duck types are welcome).
ESTIMATOR_MEMBERS = ("reset", "update", "step", "estimate", "angular_dims")


def _made(name: str, estimator: Any) -> Any:
    """``estimator`` as a factory made it, checked before any run uses it."""
    missing = [m for m in ESTIMATOR_MEMBERS if not hasattr(estimator, m)]
    if missing:
        raise ValueError(f"estimators: the factory of {name!r} returned a {type(estimator).__name__} "
                         f"without {', '.join(missing)}; expected an Estimator "
                         "(probrob.core.Estimator or an object with its methods)")
    return estimator


def run_episode(spec: ScenarioSpec, run: int, run_seed: np.random.SeedSequence,
                factories: Mapping[str, Callable[[Any], Any]], world: str | None = None,
                options: Any = None, profile: Any = None, max_frames: int = 60) -> dict[str, Any]:
    """One run of a comparison: record an episode, run every estimator on it, reduce.

    ``options`` is the spec's options (its defaults if None), ``profile`` one of its
    profiles (``"full"``'s if None): the objects ``make_scenario`` receives. Belief
    snapshots (at most ``max_frames``) are kept for run 0 only.
    """
    with live_scenario(spec, run_seed, world, options, profile) as (seed, scenario):
        prepared = prepare_episode(spec, run, seed, scenario, factories)
    return score_episode(spec, run, run_seed, prepared, max_frames)


@contextmanager
def live_scenario(spec: ScenarioSpec, run_seed: np.random.SeedSequence, world: str | None = None,
                  options: Any = None, profile: Any = None) -> Iterator[tuple[int, Any]]:
    """``(scenario seed, scenario)`` of the run owning ``run_seed``: built, checked, closed after."""
    options = spec.resolve_options(options)
    profile = spec.resolve_profile() if profile is None else profile
    scenario = spec.make_scenario(world, options, profile)
    try:
        _check_scenario(spec, scenario)
        if spec.begin_run is not None:     # run i is child i of SeedSequence(seed): its last key
            spec.begin_run(scenario, int(run_seed.spawn_key[-1]) if run_seed.spawn_key else 0)
        yield scenario_seed(run_seed), scenario
    finally:
        scenario.close()


def prepare_episode(spec: ScenarioSpec, run: int, seed: int, scenario: Any,
                    factories: Mapping[str, Callable[[Any], Any]]) -> dict[str, Any]:
    """What :func:`score_episode` needs of one live episode, made while the scenario is open.

    Returns
    -------
    dict
        ``seed``, ``episode`` (:func:`record_episode`), ``estimators`` (name -> estimator
        made from the scenario), ``prior``, ``context`` (the spec's hooks on the scenario),
        ``info`` (``describe``, run 0 only) and ``world_path``. A replay of a recorded
        episode makes the same dict from its files.
    """
    episode = record_episode(scenario, seed)
    estimators = {name: _made(name, make(scenario)) for name, make in factories.items()}
    prior = spec.prior(scenario) if spec.prior is not None else None
    context = spec.metrics_context(scenario) if spec.metrics_context is not None else None
    info = spec.describe(scenario) if (spec.describe is not None and run == 0) else None
    world_path = scenario.world_path
    return {"seed": seed, "episode": episode, "estimators": estimators, "prior": prior,
            "context": context, "info": info,
            "world_path": None if world_path is None else str(world_path)}


def score_episode(spec: ScenarioSpec, run: int, run_seed: np.random.SeedSequence,
                  prepared: Mapping[str, Any], max_frames: int = 60) -> dict[str, Any]:
    """Run every estimator of ``prepared`` (:func:`prepare_episode`) on its episode; reduce."""
    episode, prior, context = prepared["episode"], prepared["prior"], prepared["context"]
    n_steps = episode["truth"].shape[0] - 1
    frames = snapshot_steps(n_steps, max_frames) if run == 0 else []
    out: dict[str, Any] = {"run": run, "scenario_seed": prepared["seed"], "n_steps": n_steps,
                           "truth": episode["truth"], "scenario_info": prepared["info"],
                           "world_path": prepared["world_path"], "frames": frames,
                           "estimators": {}}
    for name, est in prepared["estimators"].items():
        rec = run_estimator(est, episode, estimator_seed(run_seed, name), frames, prior=prior,
                            snapshot_fn=spec.snapshot)
        result = EpisodeResult(scenario=spec.name, estimator=name, run=run, truth=episode["truth"],
                               states=rec["states"], spreads=rec["spreads"],
                               log_probs=rec["log_probs"], step_seconds=rec["step_seconds"],
                               angular_dims=tuple(est.angular_dims))
        raw = spec.metrics(result) if spec.metrics_context is None else spec.metrics(result, context)
        metrics = {k: float(v) for k, v in raw.items()}
        out["estimators"][name] = {
            "metrics": metrics, "error": np.asarray(spec.error(result), dtype=np.float64),
            "spreads": rec["spreads"], "states": rec["states"] if run == 0 else None,
            "step_seconds": rec["step_seconds"], "snapshots": rec["snapshots"]}
    return out


# -- the comparison ---------------------------------------------------------------------
def _compact(a: Any) -> Any:
    """Nested lists of floats with SIGNIFICANT_DIGITS significant digits (NaN kept)."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 0:
        return float(f"{float(arr):.{SIGNIFICANT_DIGITS}g}")
    return [_compact(x) for x in arr] if arr.ndim > 1 else \
        [float(f"{v:.{SIGNIFICANT_DIGITS}g}") for v in arr.tolist()]


def _compact_snapshot(snap: dict) -> dict:
    return {k: _compact(v) if isinstance(v, (list, float)) else v for k, v in snap.items()}


def _summary(values: list[float]) -> dict[str, Any]:
    v = np.asarray(values, dtype=np.float64)
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
            "median": float(np.median(v)), "runs": [float(x) for x in v]}


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}: expected an int >= {minimum}, got {value!r}")
    return int(value)


def _config_keys(options: Any, profile: str) -> dict[str, Any]:
    """What the document records of the configuration: ``fast``, ``profile``, ``options``."""
    return {"fast": profile == FAST_PROFILE, "profile": profile, "options": options_json(options)}


def compare(scenario: str | ScenarioSpec, estimators: Sequence[str] | str | Mapping | None = None,
            runs: int | None = None, seed: int = 0, jobs: int = 1,
            dask_scheduler: str | None = None, world: str | None = None,
            options: Mapping[str, Any] | Any = None, profile: str | None = None,
            fast: bool = False, progress: bool = False, max_frames: int = 60,
            runs_dir: str | os.PathLike | None = None, resume: bool = False) -> dict[str, Any]:
    """Run estimators side by side on the same episodes; return the results document.

    Parameters
    ----------
    scenario : str or ScenarioSpec
        A registered scenario name (see :func:`list_scenarios`) or a spec.
    estimators : sequence of str or callable, comma-separated str, mapping or None
        Names from the spec (built in or from plug-ins), references to factories of your
        own (``"module:factory"``, ``"path/file.py:factory"``, ``"NAME=module:factory"``;
        see :mod:`probrob.experiments.references`), callables ``(scenario) -> Estimator``,
        or a mapping ``name -> factory``; ``None`` runs the spec's defaults. See
        :meth:`ScenarioSpec.resolve_estimators`.
    runs : int, optional
        Number of episodes (the spec's ``default_runs`` if ``None``).
    seed : int, default 0
        Root of every random draw of the comparison.
    jobs : int, default 1
        joblib ``n_jobs`` (``-1``: all cores). Results do not depend on it.
    dask_scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); the runs go to its workers
        through ``joblib.parallel_config(backend="dask")``. joblib runs them locally when
        the cluster has a single worker thread in all (it then sees ``n_jobs == 1``).
    world : str, optional
        One world file (or name); the spec's default if ``None``. Lists and
        ``NAME:...`` suffixes are refused
        (:func:`~probrob.experiments.options.check_world`): they are options.
    options : mapping or options instance, optional
        The scenario's options (``probrob list`` shows them), e.g.
        ``{"objects": ("duck", "mug")}``; values may also be text as on the command line
        (``"duck,mug"``). See :meth:`ScenarioSpec.resolve_options`.
    profile : str, optional
        One of the spec's ``profiles`` (``"full"`` unless ``fast``).
    fast : bool, default False
        An alias of ``profile="fast"`` (short episodes: tests, the notebooks' quick mode).
    progress : bool, default False
        Show a tqdm progress bar over the runs on stderr (a widget in a notebook).
    max_frames : int, default 60
        Belief snapshots kept for run 0 (the animation's frames).
    runs_dir : path, optional
        Save every finished run into this folder as it finishes
        (:mod:`probrob.experiments.checkpoint`; ``probrob compare --out DIR`` uses
        ``DIR/runs``). Without ``resume``, runs saved there before are deleted first.
    resume : bool, default False
        Load the runs an interrupted comparison saved in ``runs_dir`` and run only the
        others; the document equals an uninterrupted one's (:func:`metrics_equal`). A
        folder of another comparison (any of scenario, estimators, seed, runs, world,
        options, profile, max_frames or package versions different) is a ``ValueError``
        naming what differs.

    Returns
    -------
    dict
        The results document (see :mod:`probrob.experiments.results`): ``scenario``,
        ``world``, ``seed``, ``runs``, ``n_steps``, ``fast`` (whether the profile was
        ``"fast"``), ``profile``, ``options`` (as JSON), ``versions``, ``run_seeds``,
        ``scenario_info``, ``estimators`` (per name ``metrics`` and ``timing``) and
        ``traces``. Compare two documents with :func:`metrics_equal`, which ignores timing.
        A spec with a ``run`` hook returns the hook's document (see :func:`run_custom`):
        the same keys, ``traces`` optional.
    """
    spec = get_scenario(scenario)
    factories = spec.resolve_estimators(estimators)
    runs = spec.default_runs if runs is None else _check_int("runs", runs, 1)
    seed = _check_int("seed", seed, 0)
    max_frames = _check_int("max_frames", max_frames, 1)
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs == 0:
        raise ValueError(f"jobs: expected a non-zero int (-1 for all cores), got {jobs!r}")
    profile = profile_name(profile, fast)
    chosen = spec.resolve_profile(profile)
    options = spec.resolve_options(options)
    check_world(spec.name, spec.options, world)
    if not isinstance(resume, bool) or (resume and runs_dir is None):
        raise ValueError(f"resume: expected True with a runs_dir (or False), got {resume!r}")
    store = None
    if runs_dir is not None:
        store = RunStore(runs_dir, {"scenario": spec.name, "estimators": list(factories), "seed": seed,
                                    "runs": runs, "world": None if world is None else str(world), **_config_keys(options, profile),
                                    "max_frames": max_frames, "versions": versions()}, resume=resume)
    with using_store(store):
        return _compare(spec, factories, runs, seed, int(jobs), dask_scheduler, world, options,
                        profile, chosen, progress, max_frames)


def _compare(spec: ScenarioSpec, factories: Mapping[str, Any], runs: int, seed: int, jobs: int,
             dask_scheduler: str | None, world: str | None, options: Any, profile: str,
             chosen: Any, progress: bool, max_frames: int) -> dict[str, Any]:
    custom = spec.resolve_run()
    if custom is not None:
        doc = run_custom(spec, custom, factories, runs=runs, seed=seed, jobs=int(jobs),
                         dask_scheduler=dask_scheduler, world=world, options=options,
                         profile=chosen, progress=progress, max_frames=max_frames)
        doc.update(_config_keys(options, profile))
        return doc
    from joblib import delayed

    run_seeds = np.random.SeedSequence(seed).spawn(runs)
    tasks = [delayed(run_episode)(spec, i, ss, factories, world, options, chosen, max_frames)
             for i, ss in enumerate(run_seeds)]
    desc = f"{spec.name}: {runs} runs"
    if dask_scheduler:
        with dask_backend(dask_scheduler):
            results = execute(tasks, -1, progress, desc, local_pool=False)
    else:
        results = execute(tasks, jobs, progress, desc)
    return build_document(spec, results, seed=seed, world=world, options=options, profile=profile)


#: Keys every document of a custom ``run`` hook must carry (``traces`` is optional; the
#: runner adds ``fast``, ``profile`` and ``options``).
CUSTOM_DOC_KEYS = ("scenario", "world", "seed", "runs", "versions", "estimators")


def run_custom(spec: ScenarioSpec, fn: Callable[..., dict], selected: Mapping[str, Any], *,
               runs: int, seed: int, jobs: int, dask_scheduler: str | None, world: str | None,
               options: Any, profile: Any, progress: bool, max_frames: int) -> dict[str, Any]:
    """Call a spec's ``run`` hook and check the document it returns.

    The hook is called as ``fn(spec, runs=, seed=, jobs=, world=, options=, profile=,
    estimators=, progress=, max_frames=)``: ``options`` and ``profile`` the objects,
    ``estimators`` the selected strategies (``name -> value``). With ``dask_scheduler``
    the call runs inside ``joblib.parallel_config(backend="dask")`` with ``jobs=-1``, so
    the hook's own ``joblib.Parallel`` sends its tasks to the cluster. A hook that runs its
    tasks through :func:`probrob.experiments.parallel.execute` gets saved runs, resuming
    and a clean stop on a signal as :func:`compare`'s own runs do.

    Raises
    ------
    ValueError
        If the hook returns something other than a dict with :data:`CUSTOM_DOC_KEYS` and
        ``estimators`` of the form ``{name: {"metrics": ...}}``.
    """
    kwargs: dict[str, Any] = {"runs": runs, "seed": seed, "jobs": jobs, "world": world,
                              "options": options, "profile": profile,
                              "estimators": dict(selected), "progress": progress,
                              "max_frames": max_frames}
    if dask_scheduler:
        kwargs["jobs"] = -1
        with dask_backend(dask_scheduler):
            doc = fn(spec, **kwargs)
    else:
        doc = fn(spec, **kwargs)
    if not isinstance(doc, dict):
        raise ValueError(f"run: the hook of scenario {spec.name!r} returned {type(doc).__name__}, "
                         "expected a results document (dict)")
    missing = [k for k in CUSTOM_DOC_KEYS if k not in doc]
    if missing:
        raise ValueError(f"run: the document of scenario {spec.name!r} lacks {missing}")
    if not isinstance(doc["estimators"], Mapping) or not all(
            isinstance(e, Mapping) and "metrics" in e for e in doc["estimators"].values()):
        raise ValueError(f"run: the document of scenario {spec.name!r} needs estimators: "
                         "{name: {'metrics': ..., 'timing': ...}}")
    return doc


def summarise_runs(values: Sequence[float]) -> dict[str, Any]:
    """``{mean, std, median, runs}`` of per-run values, as in every comparison document.

    For the documents of custom ``run`` hooks (NaN entries count in the mean as NaN, like
    :func:`compare`'s own summaries).
    """
    return _summary(list(values))


def build_document(spec: ScenarioSpec, results: list[dict], *, seed: int, world: str | None,
                   options: Any, profile: str) -> dict[str, Any]:
    """Reduce the per-run records of :func:`run_episode` to the results document
    (``options`` the spec's options object, ``profile`` the profile's name)."""
    n_steps = {r["n_steps"] for r in results}
    if len(n_steps) != 1:
        raise ValueError(f"scenario: {spec.name!r} gave episodes of different lengths {sorted(n_steps)}")
    first = results[0]
    names = list(first["estimators"])
    doc: dict[str, Any] = {
        "scenario": spec.name,
        "world": first["world_path"] or (world if world is not None else spec.default_world),
        "seed": seed, "runs": len(results), "n_steps": n_steps.pop(), **_config_keys(options, profile),
        "versions": versions(),
        "run_seeds": [r["scenario_seed"] for r in results],
        "scenario_info": first["scenario_info"],
        "estimators": {},
    }
    for name in names:
        per_run = [r["estimators"][name]["metrics"] for r in results]
        keys = list(dict.fromkeys(k for m in per_run for k in m))
        ms = 1e3 * np.concatenate([r["estimators"][name]["step_seconds"] for r in results])
        doc["estimators"][name] = {
            "metrics": {k: _summary([m.get(k, float("nan")) for m in per_run]) for k in keys},
            "timing": {"step_ms_median": float(np.median(ms)) if ms.size else float("nan"),
                       "step_ms_p90": float(np.percentile(ms, 90)) if ms.size else float("nan")},
        }
    doc["traces"] = {
        "steps": list(range(doc["n_steps"] + 1)),
        "error_label": spec.error_label,
        "truth": [_compact(r["truth"]) for r in results],
        "error": {n: [_compact(r["estimators"][n]["error"]) for r in results] for n in names},
        "spread": {n: [_compact(r["estimators"][n]["spreads"]) for r in results] for n in names},
        "estimate_run0": {n: _compact(first["estimators"][n]["states"]) for n in names},
        "snapshot_steps": first["frames"],
        "snapshots": {n: [_compact_snapshot(s) for s in first["estimators"][n]["snapshots"]]
                      for n in names},
    }
    return doc
