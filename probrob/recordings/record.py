"""``probrob record``: a comparison's episodes written to files instead of scored.

Run ``i`` of ``record(scenario, runs=N, seed=S)`` is the episode run ``i`` of
``compare(scenario, runs=N, seed=S)`` feeds its estimators (the same scenario seed), and
what the selected estimators' factories, the spec's ``prior``, ``metrics_context`` and
``describe`` read off the scenario after it, as :func:`~probrob.experiments.runner.run_episode`
calls them. :func:`probrob.recordings.compare_recorded` scores them later without the
simulator, with the same metrics. ``recovery_nbv`` is recorded by
:mod:`probrob.recordings.nbv`; the other scenarios with a ``run`` hook are refused.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from probrob.experiments.options import options_json, profile_name
from probrob.experiments.registry import ScenarioSpec, get_scenario
from probrob.experiments.runner import live_scenario, record_episode, versions
from probrob.recordings.codec import NotRecordable
from probrob.recordings.layout import FORMAT, MANIFEST, VERSION, write_episode, write_json_file
from probrob.recordings.models import ModelRecorder, recorded_reads


def check_recordable(spec: ScenarioSpec, verb: str) -> bool:
    """Whether ``spec`` is the next-best-view comparison (recorded by
    :mod:`probrob.recordings.nbv`); any other scenario compared by a ``run`` hook acts on its
    world, and no recording replays it (ValueError)."""
    from probrob.recordings.nbv import RUN_HOOK

    if spec.run == RUN_HOOK:
        return True
    if spec.run is not None:
        raise ValueError(f"{verb}: scenario {spec.name!r} is closed-loop: what it observes depends "
                         "on what its strategies do (it is compared by its own run hook), so a "
                         "recording of one episode cannot stand in for it")
    return False


def check_strategies(spec: ScenarioSpec, names: Any) -> list[str]:
    """The next-best-view strategies chosen (its own names only)."""
    from probrob.experiments.nbv import STRATEGIES

    chosen = list(spec.resolve_estimators(names))
    unknown = [n for n in chosen if n not in STRATEGIES]
    if unknown:
        raise ValueError(f"estimators: unknown strategies {unknown}; known: {list(STRATEGIES)}")
    return chosen


def record_run(spec: ScenarioSpec, run: int, run_seed: np.random.SeedSequence,
               factories: Mapping[str, Any], world: str | None, options: Any, profile: Any,
               out: Path) -> dict[str, Any]:
    """Record run ``run`` into ``out`` (see the module docstring); return its summary."""
    start = time.perf_counter()
    with live_scenario(spec, run_seed, world, options, profile) as (seed, scenario):
        episode = record_episode(scenario, seed)
        recorder = ModelRecorder(scenario)
        for name, make in factories.items():
            try:
                make(recorder)
            except NotRecordable as exc:
                raise ValueError(f"record: estimator {name!r}: {exc}") from None
        prior = spec.prior(scenario) if spec.prior is not None else None
        context = spec.metrics_context(scenario) if spec.metrics_context is not None else None
        describe = spec.describe(scenario) if spec.describe is not None else None
        world_path = None if scenario.world_path is None else str(scenario.world_path)
    try:
        written = write_episode(out, run, seed, world_path, episode, recorded_reads(recorder), prior, context,
                                describe, list(factories))
    except NotRecordable as exc:
        raise ValueError(f"record: scenario {spec.name!r}: {exc}") from None
    written["seconds"] = time.perf_counter() - start
    return written


def record(scenario: str | ScenarioSpec, out: str | Path, runs: int | None = None, seed: int = 0,
           estimators: Sequence[str] | str | None = None, world: str | None = None,
           options: Any = None, profile: str | None = None, fast: bool = False, jobs: int = 1,
           progress: bool = False, overwrite: bool = False) -> dict[str, Any]:
    """Write the episodes of ``compare(scenario, runs=, seed=, ...)`` to the folder ``out``.

    Parameters
    ----------
    scenario : str or ScenarioSpec
        A registered scenario: not a closed-loop one (those with a ``run`` hook) but
        ``recovery_nbv``, whose runs are recorded with every candidate move's view
        (:mod:`probrob.recordings.nbv`).
    out : path-like
        A new or empty folder (``overwrite=True`` replaces a recording there).
    runs, seed, world, options, profile, fast, jobs, progress
        As :func:`probrob.experiments.compare`.
    estimators : names, optional
        Whose public models to record (the spec's defaults if None): the replay can make
        these, and any other estimator whose factory reads only what they read.

    Returns
    -------
    dict
        The manifest written as ``out/recording.json``, plus ``seconds`` (per episode).

    Raises
    ------
    ValueError
        A closed-loop scenario, a non-empty ``out``, bad arguments (as ``compare``), or
        a model a recording cannot hold (named).
    """
    from joblib import delayed

    from probrob.experiments.runner import _check_int, _execute

    spec = get_scenario(scenario)
    nbv = check_recordable(spec, "record")
    factories = check_strategies(spec, estimators) if nbv else spec.resolve_estimators(estimators)
    runs = spec.default_runs if runs is None else _check_int("runs", runs, 1)
    seed = _check_int("seed", seed, 0)
    name = profile_name(profile, fast)
    chosen, options = spec.resolve_profile(name), spec.resolve_options(options)
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        if not overwrite or not (out / MANIFEST).is_file():
            raise ValueError(f"out: {out} is not empty (give a new folder"
                             + (", or overwrite a recording)" if overwrite else ")"))
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    run_seeds = np.random.SeedSequence(seed).spawn(runs)
    if nbv:
        from probrob.recordings.nbv import record_nbv_run

        tasks = [delayed(record_nbv_run)(spec, i, ss, world, options, chosen, factories, out)
                 for i, ss in enumerate(run_seeds)]
    else:
        tasks = [delayed(record_run)(spec, i, ss, factories, world, options, chosen, out)
                 for i, ss in enumerate(run_seeds)]
    written = _execute(tasks, int(jobs), progress, f"record {spec.name}: {runs} runs")
    manifest = {"format": FORMAT, "version": VERSION, "scenario": spec.name, "seed": seed,
                "runs": runs, "profile": name, "fast": name == "fast",
                "options": options_json(options), "world": world,
                "estimators": list(factories), "versions": versions(),
                "episodes": [w["folder"] for w in written]}
    if nbv:
        manifest["facts"] = {"world_path": written[0]["world_path"], "objects": written[0]["objects"]}
    write_json_file(out / MANIFEST, manifest)
    return {**manifest, "seconds": [w["seconds"] for w in written]}
