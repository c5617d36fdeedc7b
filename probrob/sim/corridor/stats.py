"""Measuring the corridor door detector against ground truth (for the ``[corridor.detector_model]``).

Run ``python -m probrob.sim.corridor.stats [world] [n_poses] [seed]`` to print the numbers
that belong in the world file's ``[corridor.detector_model]`` table.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from probrob.core.seeding import child_seeds
from probrob.sim.corridor.scenario import CorridorScenario


@dataclass(frozen=True)
class DetectorStats:
    """Detector performance over rendered poses drawn uniformly in the drivable range.

    Attributes
    ----------
    n_poses, n_on_door, n_off_door : int
        Poses rendered; of them with the optical axis on a door / not on a door.
    p_hit : float
        Fraction of on-door poses reported ``door_visible``.
    p_false_alarm : float
        Fraction of off-door poses reported ``door_visible``.
    n_whole, p_offset_reported : int, float
        On-door poses with the whole door in view (``|offset| + w/2 < view_half_width_m``),
        and the fraction of those with an offset reported.
    n_offsets : int
        Offsets reported (on any pose).
    offset_bias_m, offset_std_m, offset_max_abs_m : float
        Mean, standard deviation and largest absolute value of reported minus true offset.
    render_ms_median : float
        Median wall time of one placement + render + detection, milliseconds (this machine).
    """

    n_poses: int
    n_on_door: int
    n_off_door: int
    p_hit: float
    p_false_alarm: float
    n_whole: int
    p_offset_reported: float
    n_offsets: int
    offset_bias_m: float
    offset_std_m: float
    offset_max_abs_m: float
    render_ms_median: float


def measure_detector(scenario: CorridorScenario, n_poses: int = 300, seed: int = 0) -> DetectorStats:
    """Render ``n_poses`` random poses of ``scenario`` and compare the detector with the truth.

    The camera's noise generator is reset from ``seed``; poses are uniform in the drivable
    range.
    """
    if n_poses < 1:
        raise ValueError(f"n_poses: expected a positive number of poses, got {n_poses}")
    pose_seed, camera_seed = child_seeds(seed, 2)
    xs = np.random.default_rng(pose_seed).uniform(*scenario.drivable, size=n_poses)
    scenario.camera.reset(camera_seed)
    doors = scenario.corridor_map.doors
    half_door = scenario.corridor_map.door_width / 2
    half_view = scenario.detector_model.view_half_width_m
    on, seen, whole, whole_reported, errors, times = [], [], 0, 0, [], []
    for x in xs:
        start = time.perf_counter()
        obs, _ = scenario.observe_at(x)
        times.append(time.perf_counter() - start)
        nearest = doors[np.argmin(np.abs(doors - x))]
        true_offset = nearest - x
        on_door = abs(true_offset) < half_door
        on.append(on_door)
        seen.append(obs.door_visible)
        if on_door and abs(true_offset) + half_door < half_view:
            whole += 1
            whole_reported += obs.offset is not None
        if obs.offset is not None:
            errors.append(obs.offset - true_offset)
    on_arr, seen_arr, err = np.array(on), np.array(seen), np.array(errors)
    return DetectorStats(
        n_poses=n_poses, n_on_door=int(on_arr.sum()), n_off_door=int((~on_arr).sum()),
        p_hit=float(seen_arr[on_arr].mean()) if on_arr.any() else float("nan"),
        p_false_alarm=float(seen_arr[~on_arr].mean()) if (~on_arr).any() else float("nan"),
        n_whole=whole, p_offset_reported=whole_reported / whole if whole else float("nan"),
        n_offsets=len(err), offset_bias_m=float(err.mean()) if len(err) else float("nan"),
        offset_std_m=float(err.std(ddof=1)) if len(err) > 1 else float("nan"),
        offset_max_abs_m=float(np.abs(err).max()) if len(err) else float("nan"),
        render_ms_median=float(np.median(times) * 1e3))


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    world = args[0] if args else "corridor"
    n_poses = int(args[1]) if len(args) > 1 else 300
    seed = int(args[2]) if len(args) > 2 else 0
    with CorridorScenario(world) as scenario:
        stats = measure_detector(scenario, n_poses, seed)
    for key, value in stats.__dict__.items():
        print(f"{key} = {value:.6g}" if isinstance(value, float) else f"{key} = {value}")


if __name__ == "__main__":
    main()
