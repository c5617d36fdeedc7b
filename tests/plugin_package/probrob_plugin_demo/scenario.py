"""The plug-in's scenario: the corridor lecture in its own world, ``short_corridor``.

The world file ships in :mod:`probrob_plugin_demo.worlds` and is found by name through the
plug-in's ``probrob.worlds`` entry point, like ``--world short_corridor``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from probrob.corridor import GridBayesFilter
from probrob.experiments import EpisodeResult, NoOptions, ScenarioSpec, StepsProfile

#: The world's episodes, or 12 steps.
PROFILES = {"full": StepsProfile(), "fast": StepsProfile(n_steps=12)}


def make_short_corridor(world: str | None, options: NoOptions, profile: StepsProfile) -> Any:
    from probrob.sim.corridor import CorridorScenario   # pybullet: only in the worker that runs it

    return CorridorScenario("short_corridor" if world is None else world, n_steps=profile.n_steps)


def make_grid(scenario: Any) -> GridBayesFilter:
    return GridBayesFilter(scenario.corridor_map, scenario.odometry_noise, scenario.detector_model,
                           resolution=0.05)


def position_metrics(episode: EpisodeResult) -> dict[str, float]:
    err = np.abs(episode.states[:, 0] - episode.truth[:, 0])
    return {"final_position_error_m": float(err[-1]),
            "rms_position_error_m": float(np.sqrt(np.mean(err ** 2)))}


SHORT_CORRIDOR = ScenarioSpec(
    name="short_corridor",
    description="12 m corridor with three doors (probrob-plugin-demo): grid filter",
    make_scenario=make_short_corridor,
    estimators={"grid": make_grid},
    default_estimators=("grid",),
    metrics=position_metrics,
    default_world="short_corridor",
    default_runs=4,
    profiles=PROFILES,
)
