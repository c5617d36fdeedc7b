"""The corridor filters and the tracking RBPF on a ROS bag (:mod:`probrob.formats.ros_episodes`).

* corridor: the comparison's ``grid``, ``particle`` and ``kalman`` filters, each reset with
  rng ``seed``; per filter the position error (m) per step and at the end;
* tracking: the multi- and single-view RBPF with the world's codebook of the bag's object
  (``/ground_truth/object``'s child frame) on a ``step_deg`` grid; ADD / ADD-S (mm, the BOP
  toolkit's, over the scenario's model points) per step and at the end.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.formats.pose_error import add, adi
from probrob.formats.ros_episodes import CorridorBag, TrackingBag

__all__ = ["run_bag", "run_episode"]


def run_episode(scenario: Any, estimator: Any, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """States and truths (one row per step) of ``estimator`` on ``scenario``'s episode, as
    the comparison runner runs it (reset with the scenario's prior, update, then step)."""
    obs, info = scenario.reset(seed=seed)
    estimator.reset(getattr(scenario, "prior", None), rng=seed)
    states, truth = [estimator.update(obs).estimate().state], [info["truth"]]
    for _ in range(scenario.n_steps):
        control, obs, info = scenario.step()
        states.append(estimator.step(control, obs).state)
        truth.append(info["truth"])
    return np.array(states), np.array(truth)


def _corridor(bag: CorridorBag, seed: int) -> dict[str, Any]:
    from probrob.experiments.scenarios import corridor_grid, corridor_kalman, corridor_particle

    out: dict[str, Any] = {"scenario": "corridor", "n_steps": bag.n_steps}
    for name, make in (("grid", corridor_grid), ("particle", corridor_particle),
                       ("kalman", corridor_kalman)):
        states, truth = run_episode(bag, make(bag), seed)
        err = np.abs(states[:, 0] - truth[:, 0])
        out[name] = {"position_error_m": err.tolist(), "final_position_error_m": float(err[-1])}
    return out


def _tracking(bag: TrackingBag, world: str, seed: int, n_particles: int,
              step_deg: float) -> dict[str, Any]:
    from probrob.experiments.tracking import TrackingRBPF
    from probrob.sim.tracking import TrackingScenario
    from probrob.tracking import RotationGrid

    sc = TrackingScenario(world, bag.object_name, n_steps=1, grid=RotationGrid(step_deg))
    try:
        sc.reset(seed=0)
        codebook = sc.codebook("pca")
        points = 1000.0 * sc.model_points()
    finally:
        sc.close()
    out: dict[str, Any] = {"scenario": "tracking", "object": bag.object_name,
                           "n_steps": bag.n_steps}
    for name, cameras in (("multi_view", None), ("single_view", (bag.robot_camera,))):
        f = TrackingRBPF(*codebook, cameras=cameras, n_particles=n_particles,
                         crop_size_m=bag.config.crop_size_m)
        states, truth = run_episode(bag, f, seed)
        pairs = [(Rotation.from_rotvec(s[3:6]).as_matrix(), 1000 * s[:3],
                  Rotation.from_rotvec(g[3:6]).as_matrix(), 1000 * g[:3])
                 for s, g in zip(states, truth)]
        a = [add(*p, points) for p in pairs]
        s_ = [adi(*p, points) for p in pairs]
        out[name] = {"add_mm": a, "adds_mm": s_, "add_final_mm": a[-1], "adds_final_mm": s_[-1]}
    return out


def run_bag(path: str | os.PathLike, scenario: str, *, world: str | None = None, seed: int = 0,
            n_particles: int = 20, step_deg: float = 15.0) -> dict[str, Any]:
    """Run ``scenario``'s estimators (``"corridor"`` or ``"tracking"``) on a bag."""
    if scenario == "corridor":
        return _corridor(CorridorBag(path, world=world or "corridor"), seed)
    if scenario == "tracking":
        world = world or "tracking_table"
        return _tracking(TrackingBag(path, world=world), world, seed, n_particles, step_deg)
    raise ValueError(f"scenario: expected 'corridor' or 'tracking', got {scenario!r}")
