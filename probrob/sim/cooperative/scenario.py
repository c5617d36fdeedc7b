"""Cooperative RGB-D pose estimation scenario (Wang, Sekercioglu & Drummond 2015).

A team of static robots, each with a Kinect-like RGB-D camera, takes one view per robot
(a *snapshot*); the estimators get only the images, the depth and the calibrated
intrinsics (:class:`~probrob.cooperative.estimator.TeamObservation`) and estimate every
robot's pose in robot 0's camera frame. An episode runs through one or more *data sets*
(world files ``worlds/coop_*.toml``, like the paper's five indoor data sets with their
different sensing ranges), ``n_snapshots`` snapshots each, the robots moved a little
between snapshots::

    scenario = CooperativeScenario(("coop_room", "coop_lab"))
    observation, info = scenario.reset(seed=3)        # data set 0, snapshot 0
    for t in range(scenario.n_steps):
        control, observation, info = scenario.step()   # TeamMotion.MOVED: the next snapshot
    info["truth"], info["T_world_camera"]              # never given to the estimators

Each world file has a ``[cooperative]`` table (see ``worlds/coop_room.toml``)::

    robots = ["r0", "r1", "r2"]         # robot i of the team; robots[0] is the reference
    cameras = ["r0_rgbd", ...]          # each robot's RGB-D camera (a base-mounted camera)
    min_range_m = 0.5                   # no depth closer than this or farther than
    max_range_m = 8.0                   # max_range_m (depth 0 = no return)
    depth_noise_scale = 1.0             # Kinect axial noise sigma_z(z) times this
    hole_fraction = 0.01                # random pixels without depth
    depth_quantization = 0.00285        # disparity steps: 1/z in multiples of this (1/m)
    n_snapshots = 1                     # snapshots per episode
    jitter_m = 0.05                     # each snapshot moves each robot by U(-j, j) in x, y
    jitter_deg = 4.0                    # and turns it by U(-j, j) degrees

Depth: the TinyRenderer's metric depth plus
:func:`~probrob.cooperative.synthetic.add_depth_noise` (sigma_z(z) = 0.0012 +
0.0019 (z - 0.4)^2 m, Nguyen et al. 2012), quantized in disparity as a Kinect's is
(:func:`quantize_depth`: steps of c z^2, c = 2.85e-3 /m gives 7 cm at 5 m, Khoshelham &
Elberink 2012), with dropouts, then masked to the range.

A camera with a ``[cameras.sensor]`` table (the ``coop_*_realistic`` worlds) renders
through the Kinect v2 model of :mod:`probrob.sim.rgbd_sensor` instead (set the table's
``depth_noise_scale``, ``hole_fraction`` and ``depth_quantization`` to 0 there), and the
estimators get its calibrated K, with this run's intrinsics error.

Seeding: ``reset(seed)`` gives each (data set, snapshot) its own child seed, split into
the robot jitter and the depth noise, so the same worlds and seed give the same frames,
bit for bit, whatever else was rendered; each data set's sensor models draw their
calibration and noise from one more child seed per data set.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from probrob.cooperative.estimator import TeamMotion, TeamObservation, team_state_layout
from probrob.cooperative.synthetic import add_depth_noise, punch_holes
from probrob.core.se3 import invert, pose_to_vector
from probrob.core.seeding import child_seeds
from probrob.sim.paths import resolve_world_path
from probrob.sim.scenario import ScenarioBase, check_count, setting
from probrob.sim.schema import world_error
from probrob.sim.transforms import pose_matrix
from probrob.sim.world import World
from probrob.sim.worldfile import WorldSpec, read_world_file

__all__ = ["CooperativeConfig", "CooperativeScenario", "read_cooperative_config",
           "DEFAULT_DATASETS", "quantize_depth", "sensing_range"]

#: The five data sets of ``probrob compare cooperative``, in the paper's order of ranges.
DEFAULT_DATASETS = ("coop_room", "coop_lab", "coop_corridor", "coop_clutter", "coop_far")

@dataclass(frozen=True, kw_only=True)
class CooperativeConfig:
    """The checked ``[cooperative]`` table of one data set (fields as in the module doc).

    ``name`` and ``path`` are the world's; ``robots`` and ``cameras`` default to every robot
    of the world and their ``<robot>_rgbd`` cameras.
    """

    name: str
    path: str
    robots: tuple[str, ...] | None = setting("str_list", None)
    cameras: tuple[str, ...] | None = setting("str_list", None)
    min_range_m: float = setting("float", 0.5, minimum=0.0)
    max_range_m: float = setting("float", 8.0, minimum=0.0)
    depth_noise_scale: float = setting("float", 1.0, minimum=0.0)
    hole_fraction: float = setting("float", 0.01, minimum=0.0)
    depth_quantization: float = setting("float", 0.0, minimum=0.0)
    n_snapshots: int = setting("int", 1, minimum=1)
    jitter_m: float = setting("float", 0.05, minimum=0.0)
    jitter_deg: float = setting("float", 4.0, minimum=0.0)

    @property
    def n_robots(self) -> int:
        return len(self.robots)


def read_cooperative_config(spec: WorldSpec) -> CooperativeConfig:
    """Check ``spec``'s ``[cooperative]`` table against its robots and cameras.

    Raises
    ------
    probrob.core.errors.WorldError
        Naming the file and the key.
    """
    return CooperativeScenario.read_config(spec)


def quantize_depth(depth: np.ndarray, step: float) -> np.ndarray:
    """Depth quantized in disparity:  z_q = 1 / (c round(1 / (c z)))  (0 stays 0).

    A Kinect measures disparity, proportional to 1/z, in fixed steps, so the depth levels
    are c z^2 apart; ``step`` = c in 1/m (0: no quantization).
    """
    z = np.array(depth, dtype=np.float64)
    if step > 0:
        ok = np.isfinite(z) & (z > 0)
        z[ok] = 1.0 / (step * np.maximum(np.rint(1.0 / (step * z[ok])), 1.0))
    return z


def sensing_range(depths: Sequence[np.ndarray]) -> tuple[float, float]:
    """(max, mean) depth in metres over the valid (> 0, finite) pixels of all robots' views.

    The paper's "sensing range" of a data set, from the observations only.
    """
    z = np.concatenate([np.asarray(d, dtype=np.float64).ravel() for d in depths])
    z = z[np.isfinite(z) & (z > 0)]
    return (float(z.max()), float(z.mean())) if z.size else (float("nan"), float("nan"))


class CooperativeScenario(ScenarioBase):
    """Snapshots of robot teams in one or more data sets (world files with ``[cooperative]``).

    Parameters
    ----------
    worlds : str, path-like or sequence of them, default :data:`DEFAULT_DATASETS`
        The data sets, in episode order (names ``worlds/<name>.toml`` or paths).
    n_snapshots : int, optional
        Snapshots per data set (default: each world's ``n_snapshots``).
    max_robots : int, optional
        Use only the first ``max_robots`` robots of each data set (a faster episode).
    gui : bool, default False

    Attributes
    ----------
    name : str
        ``"cooperative"``.
    configs : tuple of CooperativeConfig
    n_robots : int
        The largest team: the size of the state (smaller teams leave robots absent).
    n_steps : int
        Snapshots in all minus one (``reset`` gives the first).
    world_path : str
        The world files, comma-separated.
    steps : tuple of (int, int)
        (data set index, snapshot) of every step 0..n_steps.
    """

    name = table = "cooperative"
    config_class = CooperativeConfig

    def __init__(self, worlds: Any = DEFAULT_DATASETS, *, n_snapshots: int | None = None,
                 max_robots: int | None = None, gui: bool = False) -> None:
        n_snapshots = check_count("n_snapshots", n_snapshots, 1, optional=True)
        max_robots = check_count("max_robots", max_robots, 2, optional=True)
        if isinstance(worlds, (str, os.PathLike)):
            worlds = [worlds]
        worlds = list(worlds)
        if not worlds:
            raise ValueError("worlds: expected at least one data set")
        self.specs = tuple(read_world_file(resolve_world_path(w)) for w in worlds)
        self.configs = tuple(self.read_config(s) for s in self.specs)
        self.max_robots = max_robots
        self.gui = gui
        self.team_sizes = tuple(c.n_robots if max_robots is None else min(c.n_robots, max_robots)
                                for c in self.configs)
        self.n_robots = max(self.team_sizes)
        self.steps = tuple((k, s) for k, c in enumerate(self.configs)
                           for s in range(c.n_snapshots if n_snapshots is None else n_snapshots))
        self.n_steps = len(self.steps) - 1
        self.world_path = ",".join(str(s.path) for s in self.specs)
        self._episode: list[tuple[TeamObservation, dict]] | None = None

    @classmethod
    def read_config(cls, spec: WorldSpec, **extra: Any) -> CooperativeConfig:
        """The ``[cooperative]`` table of one data set, checked against its robots and cameras."""
        config = super().read_config(spec, name=spec.name, path=str(spec.path), **extra)
        robot_names = [r.name for r in spec.robots]
        cams = {c.name: c for c in spec.cameras}
        robots = tuple(config.robots or robot_names)
        cameras = tuple(config.cameras or [f"{r}_rgbd" for r in robots])
        if len(robots) < 2 or len(set(robots)) != len(robots):
            raise world_error(spec.path, "cooperative.robots", f"expected two or more distinct robot "
                              f"names, got {list(robots)}")
        if len(cameras) != len(robots):
            raise world_error(spec.path, "cooperative.cameras", f"expected one camera per robot "
                              f"({len(robots)}), got {len(cameras)}")
        for r, c in zip(robots, cameras):
            if r not in robot_names:
                raise world_error(spec.path, "cooperative.robots", f"no robot named {r!r} "
                                  f"(robots: {robot_names})")
            if c not in cams or cams[c].mount != "base" or cams[c].robot != r:
                raise world_error(spec.path, "cooperative.cameras", f"expected {c!r} to be a camera "
                                  f"mounted on the base of robot {r!r}")
        if not config.min_range_m < config.max_range_m:
            raise world_error(spec.path, "cooperative.max_range_m", "expected min_range_m < max_range_m")
        if config.hole_fraction > 1:
            raise world_error(spec.path, "cooperative.hole_fraction", "expected a fraction in [0, 1]")
        return dataclasses.replace(config, robots=robots, cameras=cameras)

    # -- public facts (from the observations, never the truth) ----------------------------
    def describe(self) -> dict:
        """JSON-able facts of the last episode: data sets, team sizes, sensing ranges per step."""
        self._check_open()
        self._check_reset("describe")
        steps = []
        for (k, s), (obs, _) in zip(self.steps, self._episode):
            hi, mean = sensing_range(obs.depth)
            steps.append({"dataset": self.configs[k].name, "snapshot": s,
                          "n_robots": obs.n_robots, "range_max_m": hi, "range_mean_m": mean})
        return {"n_robots": self.n_robots, "datasets": [c.name for c in self.configs],
                "steps": steps}

    # -- the episode -------------------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None
              ) -> tuple[TeamObservation, dict]:
        """Render every snapshot of the episode; return the first."""
        seeds = self._begin_episode(seed, len(self.steps) + len(self.configs))
        episode = []
        for k, config in enumerate(self.configs):
            world = World(self.specs[k], gui=self.gui)
            try:
                self._reset_sensors(world, config, seeds[len(self.steps) + k])
                for t, (kk, s) in enumerate(self.steps):
                    if kk == k:
                        episode.append(self._snapshot(world, config, self.team_sizes[k],
                                                      seeds[t], k, s))
            finally:
                world.close()
        self._episode = episode
        return episode[0]

    def step(self) -> tuple[TeamMotion, TeamObservation, dict]:
        """The next snapshot (control: the robots moved)."""
        self._advance()
        obs, info = self._episode[self._t]
        return TeamMotion.MOVED, obs, info

    def close(self) -> None:
        """Drop the episode (safe twice; each data set's world is closed after rendering)."""
        super().close()
        self._episode = None

    @staticmethod
    def _reset_sensors(world: World, config: CooperativeConfig,
                       seed: np.random.SeedSequence) -> None:
        """Each camera with a sensor model (``[cameras.sensor]``) draws this run's calibration
        and its noise stream from its own child of ``seed``; other cameras are left alone."""
        for cam_name, cam_seed in zip(config.cameras, child_seeds(seed, len(config.cameras))):
            cam = world.camera(cam_name)
            if cam.spec.sensor is not None:
                cam.reset(cam_seed)

    def _snapshot(self, world: World, config: CooperativeConfig, n: int,
                  seed: np.random.SeedSequence, k: int, s: int) -> tuple[TeamObservation, dict]:
        jitter_seed, noise_seed = child_seeds(seed, 2)
        jitter = np.random.default_rng(jitter_seed)
        noise = np.random.default_rng(noise_seed)
        robot_specs = {r.name: r for r in self.specs[k].robots}
        for name in config.robots:                     # every robot moves (absent ones too)
            T = pose_matrix(robot_specs[name].position, robot_specs[name].orientation)
            dx, dy = jitter.uniform(-config.jitter_m, config.jitter_m, 2)
            dyaw = np.deg2rad(jitter.uniform(-config.jitter_deg, config.jitter_deg))
            yaw = np.arctan2(T[1, 0], T[0, 0]) + dyaw
            world.robot(name).set_planar_pose(T[0, 3] + dx, T[1, 3] + dy, yaw, z=T[2, 3])
        rgbs, depths, Ks, poses = [], [], [], []
        for cam_name in config.cameras[:n]:
            cam = world.camera(cam_name)
            frame = cam.render()
            z = np.asarray(frame.depth, dtype=np.float64)
            z[z >= 0.999 * cam.far] = 0.0                          # nothing hit
            z = add_depth_noise(z, noise, config.depth_noise_scale)
            z = quantize_depth(z, config.depth_quantization)
            z = punch_holes(z, noise, config.hole_fraction)
            z[(z < config.min_range_m) | (z > config.max_range_m)] = 0.0
            z.setflags(write=False)
            rgb = frame.rgb.copy()
            rgb.setflags(write=False)
            K = np.array(cam.K_calibrated, dtype=np.float64)     # as calibrated, not the truth
            K.setflags(write=False)
            rgbs.append(rgb)
            depths.append(z)
            Ks.append(K)
            poses.append(cam.pose)
        obs = TeamObservation(tuple(rgbs), tuple(depths), tuple(Ks))
        return obs, self._info(np.array(poses), config.name, s)

    def _info(self, T_world_camera: np.ndarray, dataset: str, snapshot: int) -> dict:
        """``truth`` in the state layout of :func:`team_state_layout` for ``n_robots``."""
        n = len(T_world_camera)
        layout = team_state_layout(self.n_robots)
        truth = np.zeros(7 * (self.n_robots - 1))
        T0_inv = invert(T_world_camera[0])
        for i in range(1, n):
            truth[6 * (i - 1):6 * i] = pose_to_vector(T0_inv @ T_world_camera[i])
        present = np.zeros(self.n_robots - 1)
        present[:n - 1] = 1.0
        truth[layout["localized"]] = present                  # robots present in the data set
        return {"truth": truth, "T_world_camera": T_world_camera, "dataset": dataset,
                "snapshot": snapshot}

    def _repr_world(self) -> list[str]:
        return [c.name for c in self.configs]

    def _repr_fields(self) -> dict[str, Any]:
        return {"n_robots": self.n_robots, "n_steps": self.n_steps}
