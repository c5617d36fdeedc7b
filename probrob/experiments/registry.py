"""The scenario registry: which scenarios ``probrob compare`` knows and what runs on them.

A :class:`ScenarioSpec` bundles everything a comparison needs: how to build the scenario
from a world file, the estimators that can run on it (factories taking the scenario, so
that they read the public models it carries, never its ground truth), and the metric
function applied to every (estimator, episode) pair.

The built-in specs live in :mod:`probrob.experiments.scenarios` and the capability modules
of :data:`BUILTIN_SCENARIO_MODULES`, imported the first time the registry is read, so
``import probrob.experiments`` stays free of pybullet.

Plug-ins (see :mod:`probrob.core.plugins`) are read once, after the built-ins:

* group ``probrob.scenarios``: entry name = the scenario's name, value = a
  :class:`ScenarioSpec` or a callable returning one;
* group ``probrob.estimators.<scenario>``: entry name = the estimator's name, value = a
  factory ``(scenario) -> Estimator``. They join that scenario's ``estimators`` (after its
  own) when the scenario is first looked up. One group per scenario keeps both the
  scenario and the estimator's name in the package metadata, with no name syntax to parse:
  a plug-in can add to a scenario of another plug-in the same way.

A plug-in that fails to import, gives the wrong type or takes a name already in use is
left out with a one-line :class:`~probrob.core.errors.PluginError` (:func:`plugin_errors`);
looking that name up raises it. :func:`scenario_origin` and :func:`estimator_origins` say
where each entry comes from (``"built in"`` or ``"<distribution> <version>"``).

A spec declares its configuration (:mod:`probrob.experiments.options`): ``options``, the
dataclass type of what a user may choose, and ``profiles``, the named sizes of a run
(``"full"``, ``"fast"``, ...). ``make_scenario(world, options, profile)`` receives both.

Example
-------
>>> from dataclasses import dataclass
>>> from probrob.experiments import ScenarioSpec, option, register_scenario
>>> @dataclass(frozen=True)
... class WalkProfile:
...     n_steps: int = option(25, "steps per episode")
>>> def make_walk(world, options, profile):
...     return WalkScenario(world or "worlds/walk.toml", n_steps=profile.n_steps)  # doctest: +SKIP
>>> spec = ScenarioSpec(name="my_walk", description="...", make_scenario=make_walk,
...                     estimators={"kf": make_kf}, default_estimators=("kf",),
...                     metrics=walk_metrics, default_world="worlds/walk.toml",
...                     default_runs=10, profiles={"full": WalkProfile(),
...                                                "fast": WalkProfile(n_steps=5)})  # doctest: +SKIP
>>> register_scenario(spec)                                                 # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from probrob.core import plugins
from probrob.core.errors import PluginError
from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import (DEFAULT_PROFILE, NoOptions, NoProfile, check_options_type,
                                         check_profiles, convert_options)
from probrob.experiments.references import is_reference, parse_reference

#: Modules whose import registers the built-in scenarios (add capability modules here).
BUILTIN_SCENARIO_MODULES: tuple[str, ...] = ("probrob.experiments.scenarios",
                                             "probrob.experiments.localization",
                                             "probrob.experiments.cooperative",
                                             "probrob.experiments.arm",
                                             "probrob.experiments.tracking",
                                             "probrob.experiments.recovery",
                                             "probrob.experiments.nbv")

_REGISTRY: dict[str, "ScenarioSpec"] = {}
_ORIGINS: dict[str, str] = {}
_LOADING_ORIGIN: str | None = None      # the origin of the registrations under way
_BUILTINS_LOADED = False
_SCENARIO_ERRORS: dict[str, PluginError] = {}      # entry name -> error
_ESTIMATOR_PLUGINS: dict[str, tuple[list[plugins.Entry], dict[str, PluginError]]] = {}
_EXTENDED: dict[str, tuple["ScenarioSpec", "ScenarioSpec"]] = {}   # name -> (registered, with plug-ins)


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
    make_scenario : callable ``(world: str | None, options, profile) -> Scenario``
        Builds a fresh scenario (called once per run, in the worker). ``world`` ``None``
        means the spec's default world; ``options`` is an instance of ``options`` and
        ``profile`` one of ``profiles``' values (the objects, not their names).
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
    begin_run : callable ``(scenario, run: int) -> None`` or None
        Called on the live scenario with the run's index (0, 1, ...) before its episode is
        recorded, for a scenario that must cover a set of cases evenly over the runs (the
        tracking scenario tracks object ``run % 8``); the run's seed draws the rest.
    snapshot : callable ``(belief) -> dict`` or None
        Replaces :func:`probrob.experiments.snapshots.snapshot` for this scenario's belief
        snapshots (JSON-able; keep the generic keys so the generic figures still draw).
    run : str, callable or None
        A custom comparison for scenarios that are not a passive estimator fed recorded
        episodes (error-handling levels that act on the world, next-best-view strategies).
        ``"module:function"`` or a callable called as ``run(spec, *, runs, seed, jobs,
        world, options, profile, estimators, progress, max_frames) -> doc`` (``options``
        and ``profile`` the objects, ``estimators`` the selected entries of
        ``estimators``, a dict ``name -> value``, in order). :func:`~probrob.experiments.compare`
        checks its arguments as usual and then calls it instead of the episode runner; the
        document it returns carries the keys of a comparison document (``scenario``,
        ``world``, ``seed``, ``runs``, ``versions``, ``estimators`` with ``metrics`` and
        ``timing``; ``traces`` may be left out), and the runner adds ``options``,
        ``profile`` and ``fast``. With a ``run`` hook, ``make_scenario`` and ``metrics``
        are not called by the runner and the values of ``estimators`` need not be
        factories (they are the strategies the hook knows).
    options : type, default NoOptions
        The frozen dataclass of the scenario's options, every field made with
        :func:`~probrob.experiments.options.option` (a default and its help), of type
        str, int, float, bool, an Enum or ``tuple[T, ...]`` of those
        (``probrob compare -o KEY=VALUE`` converts text by the field's type).
    profiles : mapping of str to profile
        Instances of one frozen dataclass holding every size that differs between a quick
        and a full run, by name: at least ``"full"`` (the default) and ``"fast"``
        (``--fast``). Default: :class:`~probrob.experiments.options.NoProfile` for both.
    """

    name: str
    description: str
    make_scenario: Callable[[str | None, Any, Any], Any]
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
    begin_run: Callable[[Any, int], None] | None = None
    snapshot: Callable[[Any], dict] | None = None
    table: str | Callable[[dict], str] | None = None
    run: str | Callable[..., dict] | None = None
    options: type = NoOptions
    profiles: Mapping[str, Any] = field(default_factory=lambda: {"full": NoProfile(),
                                                                 "fast": NoProfile()})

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
        check_options_type(self.options)
        object.__setattr__(self, "profiles", check_profiles(self.profiles))
        object.__setattr__(self, "estimators", dict(self.estimators))
        object.__setattr__(self, "default_estimators", tuple(self.default_estimators))

    def resolve_options(self, values: Any = None) -> Any:
        """The scenario's options from ``values`` (None, a mapping or an ``options`` instance).

        See :func:`~probrob.experiments.options.convert_options`; a bad name or value is a
        ValueError naming the option, the expected type and the known options.
        """
        return convert_options(self.name, self.options, values)

    def resolve_profile(self, name: str = DEFAULT_PROFILE) -> Any:
        """The profile named ``name`` (one of ``profiles``).

        Raises
        ------
        ValueError
            An unknown name; the message lists the scenario's profiles.
        """
        if not isinstance(name, str) or name not in self.profiles:
            raise ValueError(f"profile: scenario {self.name!r} has no profile {name!r}; "
                             f"known: {', '.join(self.profiles)}")
        return self.profiles[name]

    def resolve_estimators(self, names: Any = None) -> dict[str, Callable[[Any], Any]]:
        """Factories for ``names`` (a list, a comma-separated string or a mapping).

        Each name is one of ``estimators``, a reference ``[NAME=]module:factory`` or
        ``[NAME=]path/file.py:factory`` (:mod:`probrob.experiments.references`; the table
        calls it ``NAME``, or the factory's name), or, from Python, a callable ``(scenario)
        -> Estimator`` (named by its ``__name__``). A mapping of ``name -> factory`` (or
        ``name -> "module:factory"``) is taken as is, so researchers can run their own
        estimator without registering it; for a scenario with a ``run`` hook its values are
        whatever that hook takes (a recovery Policy, say), and the hook checks them.

        Raises
        ------
        ValueError
            An unknown name (:class:`~probrob.core.errors.PluginError` for a broken plug-in
            of that name), a bad reference, or two choices under one name.
        """
        if names is None:
            names = self.default_estimators
        if isinstance(names, Mapping):
            out = {str(n): (parse_reference(f)[1] if isinstance(f, str) else f)
                   for n, f in names.items()}
            if not out or (self.run is None and not all(callable(f) for f in out.values())):
                raise ValueError("estimators: expected a non-empty mapping of name -> factory")
            return out
        if isinstance(names, str) or callable(names):
            names = names.split(",") if isinstance(names, str) else [names]
        items = [n.strip() if isinstance(n, str) else n for n in names]
        items = [n for n in items if n != ""]
        if not items:
            raise ValueError("estimators: expected at least one estimator name")
        chosen = [self._choice(item) for item in items]
        unknown = [name for name, factory in chosen if factory is None]
        if unknown:
            broken = _ESTIMATOR_PLUGINS.get(self.name, ([], {}))[1]
            if unknown[0] in broken:
                raise broken[unknown[0]]
            raise ValueError(f"estimators: unknown estimator {', '.join(map(repr, unknown))} for "
                             f"scenario {self.name!r}; known: {', '.join(sorted(self.estimators))}")
        out: dict[str, Callable[[Any], Any]] = {}
        for name, factory in chosen:
            if name in out and out[name] is not factory:
                raise ValueError(f"estimators: two estimators named {name!r}; choose a name with "
                                 "NAME=module:factory")
            out[name] = factory
        return out

    def _choice(self, item: Any) -> tuple[str, Callable[[Any], Any] | None]:
        """``(name, factory)`` of one estimator choice (factory None: an unknown name)."""
        if callable(item):
            name = getattr(item, "__name__", None)
            if not isinstance(name, str) or not name.isidentifier():
                raise ValueError(f"estimators: {item!r} has no name; pass a mapping name -> factory")
        elif isinstance(item, str) and is_reference(item):
            name, item = parse_reference(item)
        elif isinstance(item, str):
            return item, self.estimators.get(item)
        else:
            raise ValueError(f"estimators: expected names, 'module:factory' strings or callables, "
                             f"got {type(item).__name__}")
        if name in self.estimators:
            raise ValueError(f"estimators: {name!r} is already an estimator of scenario "
                             f"{self.name!r}; choose another name with NAME=module:factory")
        return name, item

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
    """Import the built-in scenario modules, then the ``probrob.scenarios`` plug-ins (once)."""
    global _BUILTINS_LOADED, _LOADING_ORIGIN
    if _BUILTINS_LOADED:
        return
    _BUILTINS_LOADED = True
    _LOADING_ORIGIN = plugins.BUILTIN
    try:
        for module in BUILTIN_SCENARIO_MODULES:
            importlib.import_module(module)
    finally:
        _LOADING_ORIGIN = None
    taken = {name: _ORIGINS[name] for name in _REGISTRY}
    entries, errors = plugins.load_group(plugins.SCENARIO_GROUP, _check_plugin_spec, taken)
    for entry in entries:
        _REGISTRY[entry.name] = entry.value
        _ORIGINS[entry.name] = entry.origin
    _SCENARIO_ERRORS.update({err.name: err for err in errors})


def _check_plugin_spec(name: str, value: Any) -> "ScenarioSpec":
    spec = value if isinstance(value, ScenarioSpec) or not callable(value) else value()
    if not isinstance(spec, ScenarioSpec):
        raise ValueError(f"expected a ScenarioSpec or a callable returning one, got {type(spec).__name__}")
    if spec.name != name:
        raise ValueError(f"the entry point's name must be the scenario's name, got scenario {spec.name!r}")
    return spec


def _check_factory(name: str, value: Any) -> Callable[[Any], Any]:
    if not callable(value):
        raise ValueError(f"expected a factory (scenario) -> Estimator, got {type(value).__name__}")
    return value


def _estimator_plugins(name: str, own: Mapping[str, Any]) -> tuple[list[plugins.Entry], dict[str, PluginError]]:
    """The loaded entries and errors of group ``probrob.estimators.<name>`` (read once)."""
    if name not in _ESTIMATOR_PLUGINS:
        taken = {est: _ORIGINS.get(name, plugins.BUILTIN) for est in own}
        entries, errors = plugins.load_group(plugins.estimator_group(name), _check_factory, taken)
        _ESTIMATOR_PLUGINS[name] = (entries, {err.name: err for err in errors})
    return _ESTIMATOR_PLUGINS[name]


def _with_plugin_estimators(spec: "ScenarioSpec") -> "ScenarioSpec":
    """``spec`` with the estimators of its plug-in group after its own (cached per spec)."""
    base, extended = _EXTENDED.get(spec.name, (None, None))
    if base is spec:
        return extended
    entries, _ = _estimator_plugins(spec.name, spec.estimators)
    extended = spec
    if entries:
        extended = dataclasses.replace(spec, estimators={**spec.estimators,
                                                         **{e.name: e.value for e in entries}})
    _EXTENDED[spec.name] = (spec, extended)
    return extended


def register_scenario(spec: ScenarioSpec, *, replace: bool = False) -> ScenarioSpec:
    """Add ``spec`` to the registry (``replace=True`` to overwrite a name).

    Its origin (:func:`scenario_origin`) is ``"built in"`` for the built-in modules and
    ``"registered by <module>"`` (the module of ``make_scenario``) otherwise.
    """
    if not isinstance(spec, ScenarioSpec):
        raise ValueError(f"spec: expected a ScenarioSpec, got {type(spec).__name__}")
    if spec.name in _REGISTRY and not replace and _REGISTRY[spec.name] is not spec:
        raise ValueError(f"spec: a scenario named {spec.name!r} is already registered "
                         "(pass replace=True)")
    _REGISTRY[spec.name] = spec
    _ORIGINS[spec.name] = _LOADING_ORIGIN or \
        f"registered by {getattr(spec.make_scenario, '__module__', None) or 'Python code'}"
    return spec


def unregister_scenario(name: str) -> None:
    """Remove ``name`` from the registry (no error if it is absent)."""
    _REGISTRY.pop(name, None)
    _ORIGINS.pop(name, None)
    _EXTENDED.pop(name, None)


def get_scenario(name: str | ScenarioSpec) -> ScenarioSpec:
    """The spec registered under ``name``, with its plug-in estimators (a spec is returned as is).

    Raises
    ------
    ValueError
        If no scenario of that name is registered; the message lists the known names.
        :class:`~probrob.core.errors.PluginError` if ``name`` is a broken plug-in.
    """
    if isinstance(name, ScenarioSpec):
        return name
    _load_builtins()
    try:
        spec = _REGISTRY[name]
    except (KeyError, TypeError):
        if isinstance(name, str) and name in _SCENARIO_ERRORS:
            raise _SCENARIO_ERRORS[name] from None
        known = ", ".join(sorted(_REGISTRY)) or "(none)"
        raise ValueError(f"scenario: unknown scenario {name!r}; known: {known}") from None
    return _with_plugin_estimators(spec)


def list_scenarios() -> list[ScenarioSpec]:
    """All registered specs (with their plug-in estimators), sorted by name."""
    _load_builtins()
    return [_with_plugin_estimators(_REGISTRY[k]) for k in sorted(_REGISTRY)]


def scenario_origin(name: str) -> str:
    """Where scenario ``name`` comes from: ``"built in"``, ``"<distribution> <version>"``, ..."""
    get_scenario(name)
    return _ORIGINS[name]


def estimator_origins(name: str) -> dict[str, str]:
    """``estimator -> origin`` for every estimator of scenario ``name``, in the spec's order."""
    spec = get_scenario(name)
    entries, _ = _estimator_plugins(name, _EXTENDED[name][0].estimators)
    from_plugins = {e.name: e.origin for e in entries}
    return {est: from_plugins.get(est, _ORIGINS[name]) for est in spec.estimators}


def plugin_errors() -> list[PluginError]:
    """The errors of every broken scenario and estimator plug-in.

    Reads every ``probrob.estimators.*`` group, including those naming no scenario (each
    of their entries is then an error).
    """
    for spec in list_scenarios():
        _estimator_plugins(spec.name, _EXTENDED[spec.name][0].estimators)
    errors = list(_SCENARIO_ERRORS.values())
    for group in plugins.groups_with_prefix(plugins.ESTIMATOR_GROUP_PREFIX):
        scenario = group[len(plugins.ESTIMATOR_GROUP_PREFIX):]
        if scenario in _REGISTRY:
            errors += list(_ESTIMATOR_PLUGINS[scenario][1].values())
        else:
            errors += [plugins.plugin_error(ep, f"no scenario named {scenario!r}")
                       for ep in plugins.entry_points(group)]
    return errors
