"""The scenario protocol (Gymnasium conventions), free of pybullet.

A scenario produces one episode at a time::

    observation, info = scenario.reset(seed=seed)
    for t in range(scenario.n_steps):
        control, observation, info = scenario.step()

Ground truth lives only in ``info["truth"]`` (an ndarray of the estimator's state shape);
the runner keeps ``info`` away from the estimators. Same world file and seed give the same
episode, bit for bit. ``observation`` may be ``None`` (no measurement this step).

Attributes every scenario declares: ``name``, ``n_steps`` (steps of an episode) and
``world_path`` (the world file the episode comes from, recorded in the results document,
or ``None`` for a scenario without one).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Scenario(Protocol):
    name: str
    n_steps: int
    world_path: str | None

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> tuple[Any, dict]: ...

    def step(self) -> tuple[Any, Any, dict]: ...

    def close(self) -> None: ...


#: The members of :class:`Scenario`, for messages naming what a scenario lacks.
SCENARIO_MEMBERS = ("name", "n_steps", "world_path", "reset", "step", "close")
