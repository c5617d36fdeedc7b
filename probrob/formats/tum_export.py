"""probrob episodes written as TUM RGB-D sequences: the arm cell's flange camera, and each
robot's views of the cooperative data sets.

One folder per camera, in the layout of :mod:`probrob.formats.tum` (``rgb.txt``,
``depth.txt``, ``groundtruth.txt``, ``rgb/``, ``depth/`` and probrob's ``camera.json``).
Colour and depth share each frame's timestamp. Depth is written as the benchmark stores
it, ``round(5000 z)`` in a 16-bit PNG (0.2 mm steps, 0 where there is none), so a
sequence read back differs from the live frames by that rounding.

* Arm cell: timestamps are the motion's sample times (s); the ground truth is
  ``T_base_camera`` (world = the robot base frame, the SLAM's world); ``camera.json`` also
  holds the ChArUco board and ``T_base_board`` (the tracker's anchor).
* Cooperative: one sequence per robot (``robot_<i>``), one frame per snapshot at
  timestamp = the snapshot's index (s; the snapshots are not timed), the ground truth
  ``T_world_camera`` in the data set's world frame (data sets do not share one: a
  sequence through several data sets is for the images, its ground truth per data set;
  ``camera.json``'s ``K`` is the first frame's, ``K_per_frame`` lists every frame's when
  the data sets' cameras differ).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from probrob.formats.tum import (DEPTH_SCALE, Trajectory, write_depth_png, write_file_list,
                                 write_rgb_png, write_trajectory)

__all__ = ["write_sequence", "export_arm_sequence", "export_cooperative_sequences"]


def write_sequence(out: str | os.PathLike, timestamps: Sequence[float], rgbs: Sequence[Any],
                   depths: Sequence[Any], K: ArrayLike, poses: ArrayLike | None = None, *,
                   camera_extra: dict | None = None, source: str = "probrob") -> Path:
    """Write one TUM sequence folder (created; files in it are replaced).

    Parameters
    ----------
    timestamps : sequence of float, increasing (s)
    rgbs : sequence of (h, w, 3) uint8 images
    depths : sequence of (h, w) metric depth images
    K : array_like of shape (3, 3)
    poses : array_like of shape (n, 4, 4), optional
        T_world_camera of each frame (``groundtruth.txt``).
    camera_extra : dict, optional
        More keys of ``camera.json`` (JSON-able).
    """
    t = np.asarray(timestamps, dtype=np.float64)
    if not (len(rgbs) == len(depths) == t.size) or t.size == 0:
        raise ValueError(f"rgbs / depths: expected one image each per timestamp ({t.size})")
    if np.any(np.diff(t) <= 0):
        raise ValueError("timestamps: expected increasing times")
    root = Path(out)
    (root / "rgb").mkdir(parents=True, exist_ok=True)
    (root / "depth").mkdir(parents=True, exist_ok=True)
    names = [f"{s:.6f}.png" for s in t]
    for name, rgb, depth in zip(names, rgbs, depths):
        write_rgb_png(root / "rgb" / name, rgb)
        write_depth_png(root / "depth" / name, depth)
    write_file_list(root / "rgb.txt", [(s, f"rgb/{n}") for s, n in zip(t, names)],
                    f"color images\nwritten by {source}\ntimestamp filename")
    write_file_list(root / "depth.txt", [(s, f"depth/{n}") for s, n in zip(t, names)],
                    f"depth maps (16-bit PNG, {DEPTH_SCALE:g} per metre)\nwritten by {source}\n"
                    f"timestamp filename")
    if poses is not None:
        write_trajectory(root / "groundtruth.txt", Trajectory(t, np.asarray(poses)),
                         header=f"ground truth trajectory\nwritten by {source}\n"
                                f"timestamp tx ty tz qx qy qz qw")
    h, w = np.asarray(rgbs[0]).shape[:2]
    camera = {"K": np.asarray(K, dtype=float).tolist(), "width": int(w), "height": int(h),
              "depth_scale": DEPTH_SCALE, **(camera_extra or {})}
    (root / "camera.json").write_text(json.dumps(camera, indent=1) + "\n", encoding="utf-8")
    return root


def export_arm_sequence(out: str | os.PathLike, *, world: str = "arm_cell",
                        trajectory: str = "move_lin", n_steps: int | None = None,
                        stride: int = 1, seed: int = 0, camera: str | None = None) -> Path:
    """One episode of :class:`~probrob.sim.arm.ArmCellScenario` as a TUM sequence.

    Returns
    -------
    Path
        ``out``.
    """
    from probrob.sim.arm import ArmCellScenario

    scenario = ArmCellScenario(world, trajectory, n_steps, stride=stride, camera=camera)
    try:
        frame, info = scenario.reset(seed=seed)
        frames, infos = [frame], [info]
        for _ in range(scenario.n_steps):
            _, frame, info = scenario.step()
            frames.append(frame)
            infos.append(info)
        b = scenario.board
        extra = {"source": f"probrob arm_cell {trajectory} seed {seed}",
                 "board": {"squares_x": b.squares_x, "squares_y": b.squares_y,
                           "square_length": b.square_length, "marker_length": b.marker_length,
                           "dictionary": b.dictionary},
                 "T_base_board": np.asarray(scenario.T_base_board).tolist(),
                 "T_flange_camera": np.asarray(scenario.T_flange_camera).tolist()}
        return write_sequence(out, [i["t"] for i in infos], [f.rgb for f in frames],
                              [f.depth for f in frames], scenario.K,
                              np.array([i["T_base_camera"] for i in infos]), camera_extra=extra,
                              source="probrob (arm_cell)")
    finally:
        scenario.close()


def export_cooperative_sequences(out: str | os.PathLike, *, worlds: Any = None, seed: int = 0,
                                 n_snapshots: int | None = None,
                                 max_robots: int | None = None) -> list[Path]:
    """Every robot's views of one cooperative episode, one TUM sequence per robot
    (``out/robot_<i>``; a robot absent from a data set has no frame there).

    Returns
    -------
    list of Path
        The sequence folders, robot 0 first.
    """
    from probrob.sim.cooperative import DEFAULT_DATASETS, CooperativeScenario

    scenario = CooperativeScenario(DEFAULT_DATASETS if worlds is None else worlds,
                                   n_snapshots=n_snapshots, max_robots=max_robots)
    try:
        obs, info = scenario.reset(seed=seed)
        steps = [(obs, info)]
        for _ in range(scenario.n_steps):
            _, obs, info = scenario.step()
            steps.append((obs, info))
    finally:
        scenario.close()
    folders = []
    for i in range(scenario.n_robots):
        k = [s for s, (o, _) in enumerate(steps) if o.n_robots > i]
        if not k:
            continue
        K = steps[k[0]][0].K[i]
        extra = {"source": f"probrob cooperative robot {i} seed {seed}",
                 "datasets": [steps[s][1]["dataset"] for s in k]}
        if any(not np.array_equal(steps[s][0].K[i], K) for s in k):   # data sets' cameras
            extra["K_per_frame"] = [np.asarray(steps[s][0].K[i]).tolist() for s in k]
        folders.append(write_sequence(
            Path(out) / f"robot_{i}", [float(s) for s in k], [steps[s][0].rgb[i] for s in k],
            [steps[s][0].depth[i] for s in k], K,
            np.array([steps[s][1]["T_world_camera"][i] for s in k]), camera_extra=extra,
            source=f"probrob (cooperative, robot {i})"))
    return folders
