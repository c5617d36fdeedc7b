"""Episodes drawn from the corridor's own models, without rendering.

For unit tests and for the first cells of the notebook: the same motion and detector
models the filters assume, so a filter that is right must localize here. The PyBullet
scenario (:class:`probrob.sim.corridor.scenario.CorridorScenario`) renders real images instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probrob.core.seeding import RNGLike, as_generator
from probrob.corridor.models import CorridorMap, DetectorModel, DoorObservation, OdometryNoise


@dataclass(frozen=True)
class SyntheticEpisode:
    """``controls[t]`` and ``observations[t + 1]`` belong to step t; ``observations[0]`` is the start."""

    controls: tuple[np.ndarray, ...]
    observations: tuple[DoorObservation, ...]
    truths: np.ndarray


def sample_door_observation(x: float, corridor_map: CorridorMap, detector: DetectorModel,
                            rng: np.random.Generator) -> DoorObservation:
    """Draw z ~ p(z | x) from the detector model."""
    rel = corridor_map.doors - x
    j = int(np.argmin(np.abs(rel)))
    on_door = abs(rel[j]) < 0.5 * corridor_map.door_width
    visible = rng.random() < (detector.p_hit if on_door else detector.p_false_alarm)
    offset = None
    if visible and on_door and abs(rel[j]) + 0.5 * corridor_map.door_width < detector.view_half_width_m:
        offset = float(rel[j] + detector.offset_std_m * rng.standard_normal())
    return DoorObservation(bool(visible), offset)


def simulate_episode(corridor_map: CorridorMap, odometry_noise: OdometryNoise, detector: DetectorModel,
                     n_steps: int = 60, step_m: float = 0.25, start: float | None = None,
                     rng: RNGLike = None) -> SyntheticEpisode:
    """Drive back and forth along the corridor, turning at the ends."""
    gen = as_generator(rng)
    length = corridor_map.length
    x = gen.uniform(0.5, length - 0.5) if start is None else float(start)
    direction = 1.0
    truths = [x]
    controls, observations = [], [sample_door_observation(x, corridor_map, detector, gen)]
    for _ in range(n_steps):
        if not 0.5 <= x + direction * step_m <= length - 0.5:
            direction = -direction
        u = direction * step_m
        sd = np.sqrt(odometry_noise.variance(u))
        x = float(np.clip(x + u + sd * gen.standard_normal(), 0.0, length))
        controls.append(np.array([u]))
        observations.append(sample_door_observation(x, corridor_map, detector, gen))
        truths.append(x)
    return SyntheticEpisode(tuple(controls), tuple(observations), np.array(truths))
