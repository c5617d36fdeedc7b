"""The scenario registry: which scenarios ``probrob compare`` knows and what runs on them.

A :class:`ScenarioSpec` bundles everything a comparison needs: how to build the scenario
from a world file, the estimators that can run on it (factories taking the scenario, so
that they read the public models it carries, never its ground truth), and the metric
function applied to every (estimator, episode) pair.

The built-in specs live in :mod:`probrob.experiments.scenarios`, imported the first time
the registry is read, so ``import probrob.experiments`` stays free of pybullet.

Example
-------
>>> from probrob.experiments import ScenarioSpec, register_scenario
>>> spec = ScenarioSpec(name="my_walk", description="...", make_scenario=make_walk,
...                     estimators={"kf": make_kf}, default_estimators=("kf",),
...                     metrics=walk_metrics, default_world="worlds/walk.toml",
...                     default_runs=10)                                    # doctest: +SKIP
>>> register_scenario(spec)                                                 # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from probrob.experiments.episode import EpisodeResult

#: Modules whose import registers the built-in scenarios (add capability modules here).
BUILTIN_SCENARIO_MODULES: tuple[str, ...] = ("probrob.experiments.scenarios",
                                             "probrob.experiments.localization",
                                             "probrob.experiments.cooperative",
                                             "probrob.experiments.arm",
                                             "probrob.experiments.tracking",
                                             "probrob.experiments.recovery",
                                             "probrob.experiments.nbv")

_REGISTRY: dict[str, "ScenarioSpec"] = {}
_BUILTINS_LOADED = False


def default_error(episode: EpisodeResult) -> np.ndarray:
    """Per-step error used for the error-over-time traces: ``episode.errors()``."""
    return episode.errors()


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario and what a comparison runs on it.

    Parameters
    ----------
    name : str
        Registry key (``probrob compare NAME``).
    description : str
        One line for ``probrob list``.
    make_scenario : callable ``(world_path: str | None, fast: bool) -> Scenario``
        Builds a fresh scenario (called once per run, in the worker). ``None`` means the
        spec's default world; ``fast`` asks for a short episode (tests, CI notebooks).
    estimators : mapping of str to callable ``(scenario) -> Estimator``
        Factories; each receives the scenario (for its public models: map, noise models)
        and returns a new, un-reset estimator.
    default_estimators : tuple of str
        Run when the user names none.
    metrics : callable ``(EpisodeResult) -> dict[str, float]``
        Per-run metrics; the document holds their mean, std, median and per-run values.
    default_world : str
        World file used when none is given (recorded in the document).
    default_runs : int
        Number of episodes when the user gives none.
    table : str, callable ``(doc) -> str`` or None
        The Markdown table the CLI prints and writes as ``table.md`` (the paper's layout);
        :func:`~probrob.experiments.tables.metrics_table` when None. A string names a
        function as ``"module:function"``.
    figures : str, callable ``(doc, out_dir) -> list[Path]`` or None
        Extra, scenario-specific figures drawn from the results document. Prefer a string
        ``"probrob.viz.module:function"``: :func:`probrob.viz.write_report` imports it, so
        this layer never imports the plotting layer.
    error : callable ``(EpisodeResult) -> ndarray of shape (n_steps + 1,)``
        Per-step error for the error-over-time traces (Euclidean by default).
    error_label : str
        Axis label of that error.
    describe : callable ``(scenario) -> dict`` or None
        JSON-able public facts of the scenario (map extent, landmarks) for the figures;
        stored as ``doc["scenario_info"]``.
    prior : callable ``(scenario) -> prior`` or None
        What every estimator of this scenario is reset with, ``reset(prior, rng=...)``:
        evaluated by the runner on the live scenario after recording, like the factories,
        so it reads only public facts (a start the robot was told, never ``info``). ``None``
        (the default) resets with ``prior=None``. It applies to all estimators of the spec:
        register a second spec for another kind of start.
    metrics_context : callable ``(scenario) -> object`` or None
        Public facts the metrics need beyond the episode (a state space, the kidnapping
        step), evaluated on the live scenario after recording; when given, ``metrics`` is
        called as ``metrics(result, context)``.
    snapshot : callable ``(belief) -> dict`` or None
        Replaces :func:`probrob.experiments.snapshots.snapshot` for this scenario's belief
        snapshots (JSON-able; keep the generic keys so the generic figures still draw).
    run : str, callable or None
        A custom comparison for scenarios that are not a passive estimator fed recorded
        episodes (error-handling levels that act on the world, next-best-view strategies).
        ``"module:function"`` or a callable ``run(spec, *, runs, seed, jobs, world, fast)
        -> doc``; it is also given ``estimators`` (the selected entries of ``estimators``,
        a dict ``name -> value``, in order), ``progress`` and ``max_frames`` when its
        signature accepts them (or ``**kwargs``). :func:`~probrob.experiments.compare`
        checks its arguments as usual and then calls it instead of the episode runner; the
        document it returns carries the keys of a comparison document (``scenario``,
        ``world``, ``seed``, ``runs``, ``fast``, ``versions``, ``estimators`` with
        ``metrics`` and ``timing``; ``traces`` may be left out). With a ``run`` hook,
        ``make_scenario`` and ``metrics`` are not called by the runner and the values of
        ``estimators`` need not be factories (they are the strategies the hook knows).
    """

    name: str
    description: str
    make_scenario: Callable[[str | None, bool], Any]
    estimators: Mapping[str, Callable[[Any], Any]]
    default_estimators: tuple[str, ...]
    metrics: Callable[[EpisodeResult], dict[str, float]]
    default_world: str
    default_runs: int
    figures: str | Callable | None = None
    error: Callable[[EpisodeResult], np.ndarray] = field(default=default_error)
    error_label: str = "error"
    describe: Callable[[Any], dict] | None = None
    prior: Callable[[Any], Any] | None = None
    metrics_context: Callable[[Any], Any] | None = None
    snapshot: Callable[[Any], dict] | None = None
    table: str | Callable[[dict], str] | None = None
    run: str | Callable[..., dict] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        if not self.estimators:
            raise ValueError("estimators: expected at least one estimator factory")
        unknown = [e for e in self.default_estimators if e not in self.estimators]
        if unknown:
            raise ValueError(f"default_estimators: {unknown} are not in estimators "
                             f"{sorted(self.estimators)}")
        if not (isinstance(self.default_runs, int) and self.default_runs > 0):
            raise ValueError(f"default_runs: expected a positive int, got {self.default_runs!r}")
        if self.run is not None and not callable(self.run) and not (
                isinstance(self.run, str) and ":" in self.run):
            raise ValueError(f"run: expected None, a callable or 'module:function', got {self.run!r}")
        object.__setattr__(self, "estimators", dict(self.estimators))
        object.__setattr__(self, "default_estimators", tuple(self.default_estimators))

    def resolve_estimators(self, names: Any = None) -> dict[str, Callable[[Any], Any]]:
        """Factories for ``names`` (a list of names, a comma-separated string or a mapping).

        A mapping of ``name -> factory`` is taken as is, so researchers can run their own
        estimator without registering it. Raises ``ValueError`` for an unknown name.
        """
        if names is None:
            names = self.default_estimators
        if isinstance(names, Mapping):
            out = dict(names)
            if not out or not all(callable(f) for f in out.values()):
                raise ValueError("estimators: expected a non-empty mapping of name -> factory")
            return out
        if isinstance(names, str):
            names = [n for n in names.split(",")]
        names = [str(n).strip() for n in names]
        names = [n for n in names if n]
        if not names:
            raise ValueError("estimators: expected at least one estimator name")
        unknown = [n for n in names if n not in self.estimators]
        if unknown:
            raise ValueError(f"estimators: unknown estimator {', '.join(map(repr, unknown))} for "
                             f"scenario {self.name!r}; known: {', '.join(sorted(self.estimators))}")
        return {n: self.estimators[n] for n in dict.fromkeys(names)}

    def resolve_run(self) -> Callable[..., dict] | None:
        """The ``run`` hook as a callable (a ``"module:function"`` string is imported), or None.

        Raises
        ------
        ValueError
            If the named module has no such function.
        """
        if self.run is None or callable(self.run):
            return self.run
        module, _, name = self.run.partition(":")
        fn = getattr(importlib.import_module(module), name, None)
        if not callable(fn):
            raise ValueError(f"run: module {module!r} has no function {name!r}")
        return fn


def _load_builtins() -> None:
    global _BUILTINS_LOADED
    if _BUILTINS_LOADED:
        return
    _BUILTINS_LOADED = True
    for module in BUILTIN_SCENARIO_MODULES:
        importlib.import_module(module)


def register_scenario(spec: ScenarioSpec, *, replace: bool = False) -> ScenarioSpec:
    """Add ``spec`` to the registry (``replace=True`` to overwrite a name)."""
    if not isinstance(spec, ScenarioSpec):
        raise ValueError(f"spec: expected a ScenarioSpec, got {type(spec).__name__}")
    if spec.name in _REGISTRY and not replace and _REGISTRY[spec.name] is not spec:
        raise ValueError(f"spec: a scenario named {spec.name!r} is already registered "
                         "(pass replace=True)")
    _REGISTRY[spec.name] = spec
    return spec


def unregister_scenario(name: str) -> None:
    """Remove ``name`` from the registry (no error if it is absent)."""
    _REGISTRY.pop(name, None)


def get_scenario(name: str | ScenarioSpec) -> ScenarioSpec:
    """The spec registered under ``name`` (a spec is returned as is).

    Raises
    ------
    ValueError
        If no scenario of that name is registered; the message lists the known names.
    """
    if isinstance(name, ScenarioSpec):
        return name
    _load_builtins()
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(_REGISTRY)) or "(none)"
        raise ValueError(f"scenario: unknown scenario {name!r}; known: {known}") from None


def list_scenarios() -> list[ScenarioSpec]:
    """All registered specs, sorted by name."""
    _load_builtins()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]
