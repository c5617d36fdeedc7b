"""The corridor scenario: a robot drives along a corridor and a side camera looks for doors.

The world file's ``[corridor]`` table (see ``worlds/corridor.toml``) gives the map the robot
knows, the commanded step, the actuator and odometry noise, the detector's settings and the
detector statistics the filters assume. The episode::

    scenario = CorridorScenario("corridor")
    observation, info = scenario.reset(seed=3)          # DoorObservation at the start pose
    for t in range(scenario.n_steps):
        control, observation, info = scenario.step()     # control: odometry reading, shape (1,)
    truth = info["truth"]                                # np.array([x_true]), never given to filters

Seeding: ``reset(seed)`` derives four independent child streams from ``seed`` (start pose,
actuator noise, odometry noise, camera noise), so changing one noise level leaves the other
streams as they were.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from probrob.corridor.detector import DoorDetector
from probrob.corridor.models import CorridorMap, DetectorModel, DoorObservation, OdometryNoise
from probrob.sim.scenario import ScenarioBase, check_count, setting, table_errors
from probrob.sim.schema import world_error

__all__ = ["CorridorScenario", "CorridorConfig", "MotionNoise", "DetectorSettings", "DetectorStatistics"]


@dataclass(frozen=True, kw_only=True)
class MotionNoise:
    """``[corridor.actuator_noise]`` / ``[corridor.odometry_noise]``: a displacement u is
    executed (or read) as ``u (1 + proportional e_0) + std_m e_1``, e ~ N(0, 1)."""

    std_m: float = setting("float", 0.0, minimum=0.0)
    proportional: float = setting("float", 0.0, minimum=0.0)


@dataclass(frozen=True, kw_only=True)
class DetectorSettings:
    """``[corridor.detector]``: the door colour and the thresholds of the HSV door detector."""

    door_color: tuple[float, float, float] = setting("vector", length=3, minimum=0.0)
    hue_tol_deg: float = setting("float", 12.0, minimum=0.0)
    min_saturation: float = setting("float", 0.35, minimum=0.0)
    min_value: float = setting("float", 0.08, minimum=0.0)
    min_center_fraction: float = setting("float", 0.5, minimum=0.0)


@dataclass(frozen=True, kw_only=True)
class DetectorStatistics:
    """``[corridor.detector_model]``: the detector's statistics the filters assume (measured
    with :mod:`probrob.sim.corridor.stats`)."""

    p_hit: float = setting("float")
    p_false_alarm: float = setting("float")
    offset_std_m: float = setting("float")
    edge_width_m: float = setting("float", 0.0, minimum=0.0)


@dataclass(frozen=True, kw_only=True)
class CorridorConfig:
    """The checked ``[corridor]`` table (keys as the fields)."""

    length_m: float = setting("float", minimum=0.0)
    door_width_m: float = setting("float", minimum=0.0)
    door_centers_m: tuple[float, ...] = setting("vector")
    door_plane_y_m: float = setting("float")
    drivable_m: tuple[float, float] = setting("vector", length=2)
    step_m: float = setting("float", 0.25, minimum=0.0)
    n_steps: int = setting("int", 60, minimum=0)
    robot: str = setting("str", "robot")
    camera: str = setting("str", "side")
    actuator_noise: MotionNoise = setting(MotionNoise, None)
    odometry_noise: MotionNoise = setting(MotionNoise, None)
    detector: DetectorSettings = setting(DetectorSettings, None)
    detector_model: DetectorStatistics = setting(DetectorStatistics)


class CorridorScenario(ScenarioBase):
    """Episodes of the corridor lecture rendered in PyBullet.

    Parameters
    ----------
    world : str or path-like, default "corridor"
        A world name (``worlds/<name>.toml``) or a path to a world file with a
        ``[corridor]`` table.
    n_steps : int, optional
        Steps per episode (default: ``[corridor] n_steps``).
    keep_images : bool, default False
        Put the camera's RGB image in ``info["image"]``.
    gui : bool, default False
        Open the pybullet GUI.

    Attributes
    ----------
    name : str
        ``"corridor"``.
    config : CorridorConfig
        The world file's ``[corridor]`` table.
    corridor_map : CorridorMap
        What the robot knows: length, door centres and width.
    odometry_noise : OdometryNoise
        Noise of the odometry reading returned as ``control``.
    detector_model : DetectorModel
        Nominal detector statistics for the filters (``p_hit``, ``p_false_alarm`` and
        ``offset_std_m`` measured and stated in the world file; ``view_half_width_m`` =
        wall distance * tan(hfov / 2)).
    detector : DoorDetector
    world : World
    world_path : str
        Absolute path of the world file.
    step_m : float
        Commanded displacement per step (its sign flips at the ends of the drivable range).
    drivable : tuple of float
        ``(x_min, x_max)``: start poses are drawn uniformly from it.
    """

    name = table = "corridor"
    config_class = CorridorConfig

    def __init__(self, world: str | os.PathLike = "corridor", *, n_steps: int | None = None,
                 keep_images: bool = False, gui: bool = False) -> None:
        n_steps = check_count("n_steps", n_steps, 0, optional=True)
        spec = self._load(world)
        cfg, path = self.config, spec.path
        self.keep_images = bool(keep_images)
        self.n_steps = cfg.n_steps if n_steps is None else n_steps
        self.step_m = cfg.step_m
        with table_errors(path, "corridor"):
            self.corridor_map = CorridorMap(cfg.length_m, cfg.door_centers_m, cfg.door_width_m)
            self.odometry_noise = OdometryNoise(**dataclasses.asdict(cfg.odometry_noise))
            self.actuator_noise = OdometryNoise(**dataclasses.asdict(cfg.actuator_noise))
        lo, hi = cfg.drivable_m
        if not 0 <= lo < hi <= self.corridor_map.length:
            raise world_error(path, "corridor.drivable_m",
                              f"expected 0 <= min < max <= length_m, got {[lo, hi]}")
        self.drivable = (lo, hi)
        self._open_world(spec, gui=gui, setup=lambda: self._setup(cfg, path))
        self._x: float | None = None
        self._direction = 1.0

    def _setup(self, cfg: CorridorConfig, path: os.PathLike) -> None:
        world = self.world
        if cfg.robot not in world.robots:
            raise world_error(path, "corridor.robot", f"no robot named {cfg.robot!r}")
        if cfg.camera not in world.cameras:
            raise world_error(path, "corridor.camera", f"no camera named {cfg.camera!r}")
        self.robot = world.robots[cfg.robot]
        self.camera = world.cameras[cfg.camera]
        self._check_doors(path)
        # The side camera must look across the corridor with its x axis along the motion.
        T_cam, T_base = self.camera.pose, self.robot.base_pose
        x_axis, z_axis = T_cam[:3, 0], T_cam[:3, 2]
        if abs(abs(x_axis[0]) - 1) > 1e-6 or abs(abs(z_axis[1]) - 1) > 1e-6:
            raise world_error(path, "corridor.camera", "expected a side camera: optical axis along "
                                                       "world y and image x axis along world x")
        if abs(T_cam[0, 3] - T_base[0, 3]) > 1e-3:
            raise world_error(path, "corridor.camera", "expected the camera above the base's "
                                                       "origin in x (the truth is the base's x)")
        wall_distance = (cfg.door_plane_y_m - T_cam[1, 3]) * z_axis[1]
        if not wall_distance > 0:
            raise world_error(path, "corridor.door_plane_y_m", "expected the door wall in front of the camera")
        self.wall_distance_m = float(wall_distance)
        self._offset_sign = float(np.sign(x_axis[0]))            # door_x - camera_x in world x
        self._base_T = T_base
        det = cfg.detector
        with table_errors(path, "corridor"):
            self.detector = DoorDetector(self.camera.K, self.wall_distance_m, det.door_color,
                                         hue_tol_deg=det.hue_tol_deg, min_saturation=det.min_saturation,
                                         min_value=det.min_value,
                                         min_center_fraction=det.min_center_fraction)
            half_width = float(self.wall_distance_m * (self.camera.width / 2.0) / self.camera.K[0, 0])
            self.detector_model = DetectorModel(view_half_width_m=half_width,
                                                **dataclasses.asdict(cfg.detector_model))

    def _check_doors(self, path: os.PathLike) -> None:
        """The bodies of group "door" must be where [corridor] says the doors are."""
        bodies = {b.name: b for b in self.world.spec.bodies}
        doors = sorted((bodies[n] for n in self.world.groups.get("door", [])), key=lambda b: b.position[0])
        xs = [b.position[0] for b in doors]
        expected = sorted(self.corridor_map.door_centers)
        if len(xs) != len(expected) or not np.allclose(xs, expected, atol=1e-3):
            raise world_error(path, "corridor.door_centers_m", f"expected the x of the bodies of group "
                                                               f"'door' {xs}, got {expected}")
        for b in doors:
            if b.kind != "box" or abs(b.size[0] - self.corridor_map.door_width) > 1e-3:
                raise world_error(path, "corridor.door_width_m", f"door body {b.name!r} is not a box "
                                                                 f"{self.corridor_map.door_width} m wide")

    # -- episode ------------------------------------------------------------------------
    def _place(self, x: float) -> None:
        T = self._base_T.copy()
        T[0, 3] = x
        self.robot.set_base_pose(T)

    def _observe(self) -> tuple[DoorObservation, np.ndarray]:
        rgb = self.camera.render().rgb
        obs = self.detector.detect(rgb)
        if self._offset_sign < 0 and obs.offset is not None:
            obs = DoorObservation(True, -obs.offset)
        return obs, rgb

    def observe_at(self, x: float) -> tuple[DoorObservation, np.ndarray]:
        """Place the robot at ``x``, render and detect: ``(observation, rgb)``.

        For calibration and teaching (what does the robot see at ``x``?). It draws camera
        noise from the episode's stream, so an episode interleaved with calls to it is not
        the episode of its seed; ``step`` places the robot back at the episode's true x.
        """
        x = float(x)
        if not 0 <= x <= self.corridor_map.length:
            raise ValueError(f"x: expected a position in [0, {self.corridor_map.length}], got {x}")
        self._check_open()
        self._place(x)
        return self._observe()

    def _info(self, rgb: np.ndarray) -> dict[str, Any]:
        info: dict[str, Any] = {"truth": np.array([self._x]), "t": self._t}
        if self.keep_images:
            info["image"] = rgb
        return info

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> tuple[DoorObservation, dict]:
        """Start an episode: draw the start x, place the robot, render and detect.

        Returns
        -------
        observation : DoorObservation
        info : dict
            ``"truth"``: ndarray (1,) true x; ``"t"``: 0; ``"image"`` if ``keep_images``.
        """
        start, actuator, odometry, camera = self._begin_episode(seed, 4)
        self._rng_actuator = np.random.default_rng(actuator)
        self._rng_odometry = np.random.default_rng(odometry)
        self.camera.reset(camera)
        lo, hi = self.drivable
        self._x = float(np.random.default_rng(start).uniform(lo, hi))
        self._direction = 1.0
        self._place(self._x)
        obs, rgb = self._observe()
        return obs, self._info(rgb)

    def step(self) -> tuple[np.ndarray, DoorObservation, dict]:
        """Command one step, execute it with actuator noise, read odometry, render, detect.

        Returns
        -------
        control : ndarray of shape (1,)
            Odometry reading of the displacement, metres (signed).
        observation : DoorObservation
        info : dict
            ``"truth"``: ndarray (1,) true x after the step; ``"t"``: step index (1, 2, ...).
        """
        self._advance(bounded=False)           # a corridor episode may run past n_steps
        lo, hi = self.drivable
        u_cmd = self._direction * self.step_m
        if not lo <= self._x + u_cmd <= hi:                      # reverse at the ends
            self._direction = -self._direction
            u_cmd = -u_cmd
        a, o = self.actuator_noise, self.odometry_noise
        e = self._rng_actuator.standard_normal(2)
        u_true = u_cmd * (1 + a.proportional * e[0]) + a.std_m * e[1]
        x_new = min(max(self._x + u_true, 0.0), self.corridor_map.length)
        u_true = x_new - self._x
        e = self._rng_odometry.standard_normal(2)
        u_measured = u_true * (1 + o.proportional * e[0]) + o.std_m * e[1]
        self._x = x_new
        self._place(x_new)
        obs, rgb = self._observe()
        return np.array([u_measured]), obs, self._info(rgb)
