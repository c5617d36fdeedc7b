"""``probrob compare localization``: the six methods of Gechter, Thomas & Charpillet side by side.

Four registered scenarios share the estimators and the metrics:

* ``localization`` -- the paper's protocol: the robot patrols the room under the training
  light and every estimator starts from the announced start (``prior`` hook below);
* ``localization-changed-light`` -- the lighting experiment: the episode's images are taken
  under ``[localization.lights.changed]`` while the databases stay under the training light;
* ``localization-kidnap`` -- half-way through the episode the robot is teleported to a
  random other state, told to nobody; ``steps_to_relocalize`` measures the recovery;
* ``localization-global`` -- no announced start: every estimator starts uniform (global
  localization; the neighbourhood methods then begin with the nearest image over the map).

The ``prior`` of a spec applies to all its estimators. The start is published by
:class:`~probrob.sim.localization.scenario.LocalizationScenario` as ``announced_start`` (a public
fact, "the robot leaves its dock here", set at ``reset``), never read from ``info``.

Estimators (all through the :class:`~probrob.core.Estimator` interface, same space model):
``nearest``, ``static``, ``growing``, ``pseudo_mdp``, ``pomdp`` (eq. 3, ``O ~ 1/d``),
``pomdp_2cam`` (the product of both cameras' ``1/d``, the side camera read off the forward
database as the paper does) and, beyond the paper, ``pomdp_softmax`` and
``pomdp_2cam_softmax`` (``O = softmax(-d / tau)``). Every POMDP mixes
``KIDNAP_PROBABILITY`` of a uniform belief into its prediction (a robot that may be
carried anywhere, :class:`~probrob.localization.POMDPLocalizer`). The growing neighbourhood's threshold
and the softmax ``tau`` are fitted on a calibration base (positions shifted within the
cells, ``seed=123``, training light), never on the episodes:
``threshold = quantile(diag(D), 0.9)``, ``tau = fit_temperature(D, arange(n)).scale``.

The space model, T and the calibration distances are cached on disk by :mod:`probrob.sim`;
the factories read them once per scenario object (some 20 ms a run), the recognition rates
(for the scenario facts) are memoised in-process per world fingerprint.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import NoOptions, StepsProfile
from probrob.experiments.registry import ScenarioSpec, register_scenario
from probrob.experiments.snapshots import snapshot

#: The patrol's runs: the world's 60 moves, or 20.
LOCALIZATION_PROFILES = {"full": StepsProfile(), "fast": StepsProfile(n_steps=20)}
GROWING_THRESHOLD_QUANTILE = 0.9
CALIBRATION_SEED = 123
RELOCALIZE_HOLD = 3
#: The paper's PCA-alone recognition rates (Section 6), for the scenario facts.
PAPER_RECOGNITION_RATE = {"training": 0.36, "changed": 0.10}
#: The POMDPs' ``kidnap_probability`` (uniform mass mixed into every prediction) and
#: ``kidnap_on_surprise``: chosen by hand on ``pca_room``'s kidnapping (20 runs, seed 0;
#: eps = 0.01 / 0.05 / 0.1 gave the two-camera 1/d POMDP 6.5 / 5.0 / 4.5 steps to
#: relocalize, 12.8 without), the same for every POMDP and every scenario; mixing only on
#: a surprise gave the softmax POMDPs under the changed light no relief (docs/localization.md).
KIDNAP_PROBABILITY = 0.05
KIDNAP_ON_SURPRISE = False

_MEMO: dict[tuple, Any] = {}
_MODELS: "weakref.WeakKeyDictionary[Any, LocalizationModels]" = weakref.WeakKeyDictionary()


# -- the models the factories share ---------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LocalizationModels:
    """What every estimator of a world is built from (public models only).

    Attributes
    ----------
    state_space : GridStateSpace
    transitions : TransitionModel
    space_model : EigenspaceModel
        The forward camera's database (training light).
    side_heading_offset : int
    growing_threshold : float
        ``quantile(diag(D), 0.9)`` of the calibration distances ``D``.
    softmax_tau : float
        ``fit_temperature(D, arange(n_states)).scale``.
    """

    state_space: Any
    transitions: Any
    space_model: Any
    side_heading_offset: int
    growing_threshold: float
    softmax_tau: float


def _world_key(scenario: Any) -> tuple:
    from probrob.sim.localization import space_model_fingerprint

    fp = space_model_fingerprint(scenario.world, scenario.config.forward_camera)
    return (str(scenario.world_path), fp, str(scenario.cache_dir))


def localization_models(scenario: Any) -> LocalizationModels:
    """The models of ``scenario``'s world, read once per scenario object.

    Kept per scenario object (the simulator caches the databases on disk; reading them
    costs some 20 ms), so that every scenario's factories read its public models through
    the scenario itself: a recorder of what they read, or a replay of it, sees them all.
    """
    from probrob.localization import fit_temperature

    if scenario not in _MODELS:
        D = scenario.calibration_distances("training", seed=CALIBRATION_SEED)
        _MODELS[scenario] = LocalizationModels(
            state_space=scenario.state_space, transitions=scenario.transition_model(),
            space_model=scenario.space_model(), side_heading_offset=int(scenario.side_heading_offset),
            growing_threshold=float(np.quantile(np.diag(D), GROWING_THRESHOLD_QUANTILE)),
            softmax_tau=float(fit_temperature(D, np.arange(D.shape[0])).scale))
    return _MODELS[scenario]


def recognition_rates(scenario: Any) -> dict[str, float]:
    """PCA alone on the test base (the world's ``[localization.test_base]`` seed): the
    fraction of states whose shifted image is nearest to their own database image, under
    the training and the changed light (the paper: about 36 % and 10 %)."""
    key = ("rates", *_world_key(scenario))
    if key not in _MEMO:
        seed = scenario.config.test_base.seed
        out = {}
        for light in ("training", "changed"):
            D = scenario.calibration_distances(light, seed=seed)       # cached projected weights
            out[light] = float(np.mean(np.argmin(D, axis=1) == np.arange(D.shape[0])))
        _MEMO[key] = out
    return _MEMO[key]


# -- estimator factories (module level: joblib and Dask send them to workers) ----------------
def make_nearest(scenario: Any) -> Any:
    from probrob.localization import NearestImageLocalizer

    m = localization_models(scenario)
    return NearestImageLocalizer(m.state_space, m.space_model)


def make_static(scenario: Any) -> Any:
    from probrob.localization import StaticNeighbourhoodLocalizer

    m = localization_models(scenario)
    return StaticNeighbourhoodLocalizer(m.state_space, m.space_model)


def make_growing(scenario: Any) -> Any:
    from probrob.localization import GrowingNeighbourhoodLocalizer

    m = localization_models(scenario)
    return GrowingNeighbourhoodLocalizer(m.state_space, m.space_model, threshold=m.growing_threshold)


def make_pseudo_mdp(scenario: Any) -> Any:
    from probrob.localization import PseudoMDPLocalizer

    m = localization_models(scenario)
    return PseudoMDPLocalizer(m.state_space, m.transitions, m.space_model)


def _pomdp(scenario: Any, two_cameras: bool, softmax: bool) -> Any:
    from probrob.localization import ObservationKernel, POMDPLocalizer, TwoCameraPOMDPLocalizer

    m = localization_models(scenario)
    kernel = ObservationKernel.SOFTMAX if softmax else ObservationKernel.INVERSE
    scale = m.softmax_tau if softmax else None
    if two_cameras:
        return TwoCameraPOMDPLocalizer(m.state_space, m.transitions, m.space_model,
                                       side_heading_offset=m.side_heading_offset,
                                       kernel=kernel, kernel_scale=scale,
                                       kidnap_probability=KIDNAP_PROBABILITY,
                                       kidnap_on_surprise=KIDNAP_ON_SURPRISE)
    return POMDPLocalizer(m.state_space, m.transitions, m.space_model, kernel=kernel,
                          kernel_scale=scale, kidnap_probability=KIDNAP_PROBABILITY,
                          kidnap_on_surprise=KIDNAP_ON_SURPRISE)


def make_pomdp(scenario: Any) -> Any:
    return _pomdp(scenario, two_cameras=False, softmax=False)


def make_pomdp_2cam(scenario: Any) -> Any:
    return _pomdp(scenario, two_cameras=True, softmax=False)


def make_pomdp_softmax(scenario: Any) -> Any:
    return _pomdp(scenario, two_cameras=False, softmax=True)


def make_pomdp_2cam_softmax(scenario: Any) -> Any:
    return _pomdp(scenario, two_cameras=True, softmax=True)


ESTIMATORS = {"nearest": make_nearest, "static": make_static, "growing": make_growing,
              "pseudo_mdp": make_pseudo_mdp, "pomdp": make_pomdp, "pomdp_2cam": make_pomdp_2cam,
              "pomdp_softmax": make_pomdp_softmax, "pomdp_2cam_softmax": make_pomdp_2cam_softmax}


# -- scenarios, prior, facts ----------------------------------------------------------------
def _world(world: str | None) -> str:
    return "pca_room" if world is None else world


def make_localization(world: str | None, options: NoOptions, profile: StepsProfile) -> Any:
    """The patrol under the training light (``world`` default ``pca_room``)."""
    from probrob.sim.localization import LocalizationScenario

    return LocalizationScenario(_world(world), n_steps=profile.n_steps)


def make_changed_light(world: str | None, options: NoOptions, profile: StepsProfile) -> Any:
    """The patrol with the episode's images under the changed light."""
    from probrob.sim.localization import LocalizationScenario

    return LocalizationScenario(_world(world), n_steps=profile.n_steps, light="changed")


def make_kidnap(world: str | None, options: NoOptions, profile: StepsProfile) -> Any:
    """The patrol with an unannounced kidnapping half-way (step ``n_steps // 2``; the
    world file's ``n_steps`` unless the profile sets one)."""
    from probrob.sim.localization import LocalizationScenario, read_localization_config
    from probrob.sim.paths import resolve_world_path
    from probrob.sim.worldfile import read_world_file

    n_steps = profile.n_steps
    if n_steps is None:
        n_steps = read_localization_config(read_world_file(resolve_world_path(_world(world)))).n_steps
    return LocalizationScenario(_world(world), n_steps=n_steps, kidnap_at=max(1, n_steps // 2))


def announced_start(scenario: Any) -> int:
    """The prior hook: the start state the robot was told (``scenario.announced_start``)."""
    start = scenario.announced_start
    if start is None:
        raise ValueError("scenario: expected an announced_start after reset, got None")
    return int(start)


@dataclass(frozen=True, eq=False)
class LocalizationContext:
    """What the metrics need besides the episode: the grid and the (configured) kidnap step."""

    state_space: Any
    kidnap_at: int | None


def localization_context(scenario: Any) -> LocalizationContext:
    return LocalizationContext(scenario.state_space, scenario.kidnap_at)


def describe_localization(scenario: Any) -> dict:
    """Scenario facts: recognition rates, sizes, fitted calibration, the map for figures."""
    m = localization_models(scenario)
    rates = recognition_rates(scenario)
    space = scenario.state_space
    return {"world_name": scenario.world.name, "n_states": int(space.n_states),
            "n_cells": int(space.n_states // space.n_orientations),
            "light": scenario.light, "kidnap_at": scenario.kidnap_at,
            "recognition_rate_training": rates["training"],
            "recognition_rate_changed": rates["changed"],
            "paper_recognition_rate_training": PAPER_RECOGNITION_RATE["training"],
            "paper_recognition_rate_changed": PAPER_RECOGNITION_RATE["changed"],
            "growing_threshold": m.growing_threshold, "softmax_tau": m.softmax_tau,
            "calibration_seed": CALIBRATION_SEED,
            "x_range": [0.0, float(space.cols * space.cell_size)],
            "map": scenario.map_description()}


def cell_snapshot(belief: Any) -> dict:
    """The generic snapshot plus ``cell_mass``: the belief summed over the 8 headings of
    each free cell, in cell order (state ``s`` lies in cell ``s // 8``), shape (n_cells,)."""
    out = snapshot(belief)
    if belief is not None:
        p = np.asarray(belief.p, dtype=np.float64)
        out["cell_mass"] = p.reshape(-1, 8).sum(axis=1).tolist()
    return out


# -- metrics -------------------------------------------------------------------------------
def position_error_m(episode: EpisodeResult) -> np.ndarray:
    """Distance from the estimated cell centre to the true position, metres, per step."""
    d = episode.states[:, :2] - episode.truth[:, :2]
    return np.sqrt(np.sum(d * d, axis=1))


def localization_metrics(episode: EpisodeResult, context: LocalizationContext) -> dict[str, float]:
    """The paper's scores (:func:`probrob.localization.episode_scores`) over the n_steps + 1
    times of the episode, the mean position error and, when kidnapped, the recovery.

    Returns
    -------
    dict
        ``bad_estimation_rate``, ``bad_position_rate``, ``bad_estimations`` (count),
        ``recalibrations``, ``efficiency`` (``recalibrations / bad_estimations``, NaN with no
        bad estimation), ``teleports``, ``mean_position_error_m``; with a kidnapping also
        ``relocalized`` (1.0 if right ``RELOCALIZE_HOLD`` steps in a row after it) and
        ``steps_to_relocalize`` (censored at the steps left when never relocalized).
    """
    from probrob.localization import episode_scores, steps_to_relocalize
    from probrob.localization.states import nearest_states

    space = context.state_space
    est = nearest_states(space, episode.states)
    tru = nearest_states(space, episode.truth)
    s = episode_scores(space, est, tru)
    out = {"bad_estimation_rate": s.bad_estimation_rate, "bad_position_rate": s.bad_position_rate,
           "bad_estimations": float(np.sum(est != tru)), "recalibrations": float(s.recalibrations),
           "efficiency": s.efficiency, "teleports": float(s.teleports),
           "mean_position_error_m": float(np.mean(position_error_m(episode)))}
    k = context.kidnap_at
    if k is not None and k <= episode.n_steps:
        steps = steps_to_relocalize(est, tru, k, hold=RELOCALIZE_HOLD)
        out["relocalized"] = float(steps is not None)
        out["steps_to_relocalize"] = float(episode.n_steps - k + 1 if steps is None else steps)
    return out


# -- table ---------------------------------------------------------------------------------
def _values(doc: dict, name: str, metric: str) -> np.ndarray:
    entry = doc["estimators"][name]["metrics"].get(metric)
    runs = [] if entry is None else entry["runs"]
    return np.array([np.nan if v is None else v for v in runs], dtype=np.float64)


def _mean_std(v: np.ndarray) -> str:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "n/a"
    std = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return "0" if not v.any() else f"{v.mean():#.3g} ± " + f"{std:#.2g}".rstrip(".")


def localization_table(doc: dict) -> str:
    """Markdown, one row per method (docs/localization.md's layout): bad estimation rate,
    wrong cell rate, recalibrations and teleports per run, efficiency pooled over the runs
    (``sum recalibrations / sum bad estimations``), position error (m), means ± standard
    deviations over the runs; with a kidnapping also the runs relocalized and the steps to
    relocalize."""
    names = list(doc["estimators"])
    kidnap = any("steps_to_relocalize" in doc["estimators"][n]["metrics"] for n in names)
    cols = ["bad estimation rate", "wrong cell rate", "recalibrations per run", "efficiency",
            "teleports per run", "position error (m)"]
    cols += ["relocalized", "steps to relocalize"] if kidnap else []
    rows = ["| method | " + " | ".join(cols) + " |", "| --- |" + " ---: |" * len(cols)]
    for n in names:
        bad, recal = _values(doc, n, "bad_estimations"), _values(doc, n, "recalibrations")
        eff = np.nansum(recal) / np.nansum(bad) if np.nansum(bad) > 0 else np.nan
        cells = [_mean_std(_values(doc, n, k)) for k in ("bad_estimation_rate", "bad_position_rate",
                                                         "recalibrations")]
        cells += ["n/a" if not np.isfinite(eff) else f"{eff:.2f}",
                  _mean_std(_values(doc, n, "teleports")),
                  _mean_std(_values(doc, n, "mean_position_error_m"))]
        if kidnap:
            ok = _values(doc, n, "relocalized")
            cells += [f"{int(np.nansum(ok))} of {ok.size}",
                      _mean_std(_values(doc, n, "steps_to_relocalize"))]
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    info = doc.get("scenario_info") or {}
    if "recognition_rate_training" in info:
        rows += ["", f"PCA alone on the test base of {info.get('world_name', 'the world')}: "
                 f"{100 * info['recognition_rate_training']:.1f} % under the training light, "
                 f"{100 * info['recognition_rate_changed']:.1f} % under the changed light "
                 "(the paper: near 36 % and 10 %)."]
    return "\n".join(rows) + "\n"


# -- registration ---------------------------------------------------------------------------
_COMMON = dict(estimators=ESTIMATORS, default_estimators=tuple(ESTIMATORS),
               metrics=localization_metrics, metrics_context=localization_context,
               default_world="pca_room", default_runs=10,
               figures="probrob.viz.localization:localization_figures",
               error=position_error_m, error_label="position error (m)",
               describe=describe_localization, snapshot=cell_snapshot,
               table="probrob.experiments.localization:localization_table",
               profiles=LOCALIZATION_PROFILES)
_METHODS = "nearest image, static/growing neighbourhood, pseudo-MDP, POMDP 1/2 cameras (+softmax)"

LOCALIZATION = register_scenario(ScenarioSpec(
    name="localization", make_scenario=make_localization, prior=announced_start,
    description=f"Gechter et al.'s PCA room, known (announced) start, training light: {_METHODS}",
    **_COMMON))
LOCALIZATION_CHANGED_LIGHT = register_scenario(ScenarioSpec(
    name="localization-changed-light", make_scenario=make_changed_light, prior=announced_start,
    description="as localization, the episode's images under the changed light "
                "(databases under the training light)", **_COMMON))
LOCALIZATION_KIDNAP = register_scenario(ScenarioSpec(
    name="localization-kidnap", make_scenario=make_kidnap, prior=announced_start,
    description="as localization, the robot kidnapped at step n_steps // 2, unannounced "
                "(steps_to_relocalize)", **_COMMON))
LOCALIZATION_GLOBAL = register_scenario(ScenarioSpec(
    name="localization-global", make_scenario=make_localization, prior=None,
    description="as localization, no announced start: every estimator starts uniform "
                "(global localization)", **_COMMON))
