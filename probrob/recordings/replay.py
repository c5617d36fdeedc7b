"""``probrob compare SCENARIO --episodes DIR``: the estimators on recorded episodes.

Episode ``i`` of a recording made with ``record(scenario, runs=N, seed=S)`` is scored as
run ``i`` of ``compare(scenario, runs=N, seed=S)``: the same estimator seeds, the same
prior, metrics context and scenario facts, the estimators made by the same factories from
a :class:`~probrob.recordings.models.ReplayScenario`. The results document is therefore
the live one, metric for metric (:func:`~probrob.experiments.metrics_equal`), and the
simulator is never imported.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from probrob.experiments.registry import ScenarioSpec, get_scenario
from probrob.experiments.runner import _made, build_document, scenario_seed, score_episode
from probrob.recordings.codec import RecordingError
from probrob.recordings.layout import MANIFEST, read_episode, read_manifest
from probrob.recordings.models import ReplayScenario
from probrob.recordings.record import check_recordable, check_strategies


class Recording:
    """A recording folder: its manifest, read and checked (the episodes are read on demand).

    Attributes
    ----------
    root : Path
    manifest : dict
        ``recording.json``: ``scenario``, ``seed``, ``runs``, ``profile``, ``options``,
        ``world``, ``estimators`` (whose models were recorded), ``episodes``.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.manifest = read_manifest(self.root)

    def __len__(self) -> int:
        return self.manifest["runs"]

    def run_seed(self, run: int) -> np.random.SeedSequence:
        """The run's seed sequence, as :func:`~probrob.experiments.compare` spawns it."""
        return np.random.SeedSequence(self.manifest["seed"]).spawn(self.manifest["runs"])[run]

    def episode(self, run: int) -> dict[str, Any]:
        """Episode ``run``, read whole and checked (:func:`~probrob.recordings.layout.read_episode`)."""
        name = self.manifest["episodes"][run]
        ep = read_episode(self.root, name)
        expected = scenario_seed(self.run_seed(run))
        if ep["run"] != run or ep["scenario_seed"] != expected:
            raise RecordingError(f"{self.root / name / 'episode.json'}: field scenario_seed: "
                                 f"run {run} of seed {self.manifest['seed']} has scenario seed "
                                 f"{expected}, the file says run {ep['run']} seed {ep['scenario_seed']}")
        return ep

    def scenario(self, run: int) -> ReplayScenario:
        """What the estimator factories of episode ``run`` read (its public models)."""
        models = self.episode(run)["models"]
        return ReplayScenario(self.manifest["scenario"], models["values"], models["calls"])


def prepare_recorded(spec: ScenarioSpec, recording: Recording, run: int,
                     factories: Mapping[str, Any]) -> dict[str, Any]:
    """The dict :func:`~probrob.experiments.runner.prepare_episode` makes live, from files."""
    ep = recording.episode(run)
    models = ep["models"]
    scenario = ReplayScenario(spec.name, models["values"], models["calls"])
    estimators = {name: _made(name, make(scenario)) for name, make in factories.items()}
    return {"seed": ep["scenario_seed"], "episode": ep["episode"], "estimators": estimators,
            "prior": ep["prior"], "context": ep["context"],
            "info": ep["describe"] if run == 0 else None, "world_path": ep["world_path"]}


def replay_run(spec: ScenarioSpec, root: Path, run: int, factories: Mapping[str, Any],
               max_frames: int) -> dict[str, Any]:
    """Run ``run`` of a comparison on the recording in ``root`` (a joblib task)."""
    recording = Recording(root)
    prepared = prepare_recorded(spec, recording, run, factories)
    return score_episode(spec, run, recording.run_seed(run), prepared, max_frames)


def compare_recorded(scenario: str | ScenarioSpec, episodes: str | Path,
                     estimators: Sequence[str] | str | Mapping | None = None, jobs: int = 1,
                     progress: bool = False, max_frames: int = 60) -> dict[str, Any]:
    """Run estimators on the recorded episodes in ``episodes``; return the results document.

    The document is the one :func:`~probrob.experiments.compare` returns for the recording's
    scenario, seed, runs, world, options and profile: equal metrics
    (:func:`~probrob.experiments.metrics_equal`).

    Raises
    ------
    RecordingError
        The folder is not a recording of ``scenario``, or a file or field is missing or
        malformed (named).
    ValueError
        An unknown estimator, or one whose factory reads a model the recording lacks.
    """
    from joblib import delayed

    from probrob.experiments.runner import _check_int, _execute

    spec = get_scenario(scenario)
    nbv = check_recordable(spec, "compare --episodes")
    recording = Recording(episodes)
    m = recording.manifest
    if m["scenario"] != spec.name:
        raise RecordingError(f"{recording.root / MANIFEST}: field scenario: the recording is of "
                             f"{m['scenario']!r}, not {spec.name!r}")
    max_frames = _check_int("max_frames", max_frames, 1)
    options = spec.resolve_options(m["options"])
    profile = spec.resolve_profile(m["profile"])
    if nbv:
        return _compare_nbv(spec, recording, check_strategies(spec, estimators), options, profile,
                            jobs, progress)
    factories = spec.resolve_estimators(estimators)
    tasks = [delayed(replay_run)(spec, recording.root, i, factories, max_frames)
             for i in range(len(recording))]
    results = _execute(tasks, int(jobs), progress, f"{spec.name}: {len(tasks)} recorded runs")
    return build_document(spec, results, seed=m["seed"], world=m.get("world"), options=options,
                          profile=m["profile"])


def _compare_nbv(spec: ScenarioSpec, recording: Recording, names: list[str], options: Any,
                 profile: Any, jobs: int, progress: bool) -> dict[str, Any]:
    """The ``recovery_nbv`` document of a recording (:mod:`probrob.recordings.nbv`)."""
    from joblib import delayed

    from probrob.experiments.nbv import nbv_document
    from probrob.experiments.runner import _config_keys, _execute

    m = recording.manifest
    facts = m.get("facts")
    if not isinstance(facts, dict) or not {"world_path", "objects"} <= set(facts):
        raise RecordingError(f"{recording.root / MANIFEST}: field facts: a recovery_nbv recording "
                             "needs world_path and objects")
    tasks = [delayed(_replay_nbv_run)(recording.root, i, profile, tuple(names))
             for i in range(len(recording))]
    results = _execute(tasks, int(jobs), progress, f"{spec.name}: {len(tasks)} recorded runs")
    doc = nbv_document(spec, results, tuple(names), seed=m["seed"], world_path=facts["world_path"],
                       objects=list(facts["objects"]), profile=profile)
    doc.update(_config_keys(options, m["profile"]))
    return doc


def _replay_nbv_run(root: Path, run: int, profile: Any, strategies: tuple) -> dict[str, Any]:
    from probrob.recordings.nbv import replay_nbv_run

    recording = Recording(root)
    label = str(recording.root / recording.manifest["episodes"][run] / "episode.json")
    return replay_nbv_run(recording.episode(run), label, run, recording.run_seed(run), profile,
                          strategies)
