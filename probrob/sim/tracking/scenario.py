"""Multi-view object pose tracking scenario (Naik et al., ICRA 2022) and codebooks.

The world ``worlds/tracking_table.toml``: eight ``pybullet_data`` objects on a table, a
mobile robot whose camera approaches one of them, two stationary external cameras with
known poses. Each step the robot drives closer (along a straight line towards the object,
direction drawn from the seed) while its arm lifts or lowers, swings and points the camera
(``arm_*`` keys of ``[tracking]``, see :class:`TrackingScenario`), every camera renders,
and the scenario hands over::

    scenario = TrackingScenario("tracking_table", object="duck", n_steps=12)
    observation, info = scenario.reset(seed=3)      # MultiViewObservation of step 0
    prior = scenario.prior                           # from the first detection (segmentation)
    control, observation, info = scenario.step()     # CameraMotion (noisy odometry), views
    info["truth"]                                    # (t, rotvec) of T^{cr_t}_o, never given

The object frame ``o`` is the body's URDF frame moved to the centre of its visual mesh's
bounding box (:func:`model_center`; axes unchanged).

Observation: one :class:`~probrob.tracking.CameraView` per camera, the grey image in [0, 1]
with every pixel not of the tracked object set to 0 (the segmentation stands in for an
instance segmenter, as the codebook renders have a black background), ``sees_object`` from
the mask size, the intrinsics and ``T^{cr_t}_c``: the identity for the robot camera,
``(T^w_{cr_t})^-1 T^w_{ce}`` for an external camera, with ``T^w_{cr_t}`` from the *noisy*
odometry (the robot camera's true pose is only in ``info``).

Codebooks (:mod:`probrob.sim.tracking.codebook`): renders of the object model alone from
every viewpoint of a :class:`~probrob.tracking.RotationGrid`
(:func:`~probrob.sim.tracking.codebook.render_view_crops`), the encoder (PCA by default, or
the de-noising auto-encoder) and the codebook, all cached on disk by
:func:`~probrob.sim.tracking.codebook.object_codebook`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.sim.scenario import ScenarioBase, check_count, setting
from probrob.sim.schema import world_error
from probrob.sim.tracking.codebook import (EncoderKind, _body, make_encoder, model_center,
                                           model_points, object_codebook)
from probrob.sim.transforms import pose_matrix
from probrob.tracking import (COARSE_GRID, CameraMotion, CameraView, Codebook,
                              MultiViewObservation, RotationGrid, TranslationPrior)

__all__ = ["TrackingConfig", "TrackingScenario", "read_tracking_config", "detect", "camera_look_at"]

@dataclass(frozen=True, kw_only=True)
class TrackingConfig:
    """The ``[tracking]`` table of a world file (see ``worlds/tracking_table.toml``)."""

    robot: str = setting("str", "robot")                            # the mobile robot
    robot_camera: str = setting("str", "robot")                     # its camera (on the arm)
    external_cameras: tuple[str, ...] = setting("str_list", ())     # stationary, known poses
    objects: tuple[str, ...] = setting("str_list")                  # URDF bodies to track
    start_distance_m: float = setting("float", 1.7, minimum=0.1)    # base to object at step 0
    stop_distance_m: float = setting("float", 0.75, minimum=0.1)    # ... at the last step
    approach_spread_deg: float = setting("float", 30.0, minimum=0.0)  # approach within +-this
    odometry_std_m: float = setting("float", 0.002, minimum=0.0)    # per step and axis
    odometry_std_deg: float = setting("float", 0.1, minimum=0.0)    # per step, heading
    min_object_pixels: int = setting("int", 30, minimum=1)          # fewer: the object is unseen
    crop_size_m: float = setting("float", 0.3, minimum=1e-3)        # crop side at the object
    codebook_distance_m: float = setting("float", 0.6, minimum=0.05)  # codebook render distance
    crop_pixels: int = setting("int", 32, minimum=8)                # encoder crop side
    arm_height_m: tuple[float, float] | None = setting("vector", None, length=2, minimum=0.05)
    arm_sweep_m: float = setting("float", 0.0)                      # sideways swing (see below)
    arm_look_at_object: bool = setting("bool", False)               # point the camera at it

    @property
    def has_arm(self) -> bool:
        """Whether the robot camera moves on its arm (mast lift, sideways swing, pointing)."""
        return (self.arm_height_m is not None or self.arm_sweep_m != 0.0
                or self.arm_look_at_object)


def read_tracking_config(spec: Any) -> TrackingConfig:
    """Check a world spec's ``[tracking]`` table against its bodies and cameras."""
    return TrackingScenario.read_config(spec)


# -- detection -------------------------------------------------------------------------------
def detect(mask: np.ndarray, depth: np.ndarray, min_pixels: int, depth_offset_m: float = 0.03
           ) -> tuple[float, float, float] | None:
    """``(u, v, z)`` of a segmented object: the mask centroid and the median depth plus
    ``depth_offset_m`` (surface to centre); ``None`` if fewer than ``min_pixels`` pixels."""
    v, u = np.nonzero(mask)
    if u.size < min_pixels:
        return None
    return float(u.mean()), float(v.mean()), float(np.median(depth[mask]) + depth_offset_m)


def camera_look_at(position: Any, target: Any, up: Any = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T`` (4, 4) of an OpenCV camera (x right, y down, z forward) at ``position`` looking
    at ``target`` (both in the same frame):

        z = (target - position) / |.|,   x = z x up / |z x up|,   y = z x x
    """
    pos, tgt = np.asarray(position, float), np.asarray(target, float)
    z = tgt - pos
    if not np.linalg.norm(z) > 1e-9:
        raise ValueError("target: expected a point other than the camera position")
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if not np.linalg.norm(x) > 1e-9:
        raise ValueError("up: expected a direction not parallel to the viewing direction")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = pos
    return T


def _truth(T: np.ndarray) -> np.ndarray:
    return np.concatenate([T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_rotvec()])


# -- the scenario ----------------------------------------------------------------------------
class TrackingScenario(ScenarioBase):
    """The robot's camera approaches one object on the table; two external cameras watch.

    Parameters
    ----------
    world : str or path
        A world with a ``[tracking]`` table (default ``"tracking_table"``).
    object : str or None
        The tracked body; ``None``: ``objects[run % len(objects)]`` after
        :meth:`select_run`, else ``objects[seed % len(objects)]``, at each ``reset``
        (``objects`` defaults to the world's ``[tracking] objects``).
    n_steps : int
        Steps after the first observation.
    cameras : sequence of str, optional
        The cameras rendered (default: the robot camera and every external camera).
    grid : RotationGrid
        Grid of :meth:`codebook` (the estimator's).
    objects : sequence of str, optional
        Restricts the objects ``object=None`` chooses from.
    encoder : EncoderKind or str
        Default encoder of :meth:`codebook` (``"pca"`` or ``"dae"``).
    encoder_options : dict, optional
        Its constructor options (see :func:`object_codebook`).

    Robot motion: the base drives along the approach line; when the world's ``[tracking]``
    table sets ``arm_height_m = [start, stop]``, ``arm_sweep_m`` or ``arm_look_at_object``,
    the arm also moves the camera relative to the base (the paper's sequences move base and
    arm): its height goes linearly from ``start`` to ``stop``, it swings sideways by
    ``arm_sweep_m sin(pi s)`` (``s`` = 0 .. 1 over the episode; the sign drawn from the
    seed) and, with ``arm_look_at_object``, the wrist points the camera at the object's
    centre. The odometry of the robot camera (base and arm together) is noisy either way.

    Attributes (after ``reset``)
    ----------------------------
    object_name, prior (TranslationPrior from the first detection), T_world_object,
    rendered_ (the last step's :class:`~probrob.sim.camera.Frame` per camera: colour,
    metric depth, segmentation, as rendered; for exporters, never given to an estimator)
    """

    name = table = "tracking"
    config_class = TrackingConfig

    def __init__(self, world: Any = "tracking_table", object: str | None = None, *,
                 n_steps: int = 15, cameras: Any = None, grid: RotationGrid = COARSE_GRID,
                 objects: Any = None, cache_dir: str | Path | None = None,
                 encoder: Any = EncoderKind.PCA, encoder_options: dict | None = None) -> None:
        self.spec = self._load(world)
        self.n_steps = check_count("n_steps", n_steps, 1)
        pool = self.config.objects if objects is None else tuple(objects)
        for arg, names in (("objects", pool), ("object", () if object is None else (object,))):
            for name in names:
                if name not in self.config.objects:
                    raise ValueError(f"{arg}: expected names from {self.config.objects}, got {name!r}")
        self.objects, self._fixed_object = pool, object
        self._run: int | None = None
        default = (self.config.robot_camera, *self.config.external_cameras)
        self.cameras = default if cameras is None else tuple(cameras)
        if self.config.robot_camera not in self.cameras or not set(self.cameras) <= set(default):
            raise ValueError(f"cameras: expected a subset of {default} with "
                             f"{self.config.robot_camera!r}, got {cameras!r}")
        if not isinstance(grid, RotationGrid):
            raise ValueError(f"grid: expected a RotationGrid, got {type(grid).__name__}")
        self.grid, self.cache_dir = grid, cache_dir
        make_encoder(encoder, encoder_options)                   # validates both
        self.encoder, self.encoder_options = EncoderKind(encoder), encoder_options
        self._open_world(self.spec)
        self._models: dict[str, tuple] = {}

    def select_run(self, run: int) -> None:
        """Track ``objects[run % len(objects)]`` from the next :meth:`reset` on (unless an
        ``object`` was given): ``len(objects)`` consecutive runs see every object once,
        whatever their seeds (a seed's residue modulo 8 is not balanced over a few runs)."""
        if isinstance(run, bool) or not isinstance(run, (int, np.integer)) or run < 0:
            raise ValueError(f"run: expected a non-negative integer, got {run!r}")
        self._run = int(run)

    @classmethod
    def read_config(cls, spec: Any, **extra: Any) -> TrackingConfig:
        """The ``[tracking]`` table, checked against the world's bodies and cameras."""
        config = super().read_config(spec, **extra)
        bodies = {b.name: b for b in spec.bodies}
        cameras = {c.name for c in spec.cameras}
        for name in config.objects:
            if name not in bodies or bodies[name].urdf is None:
                raise world_error(spec.path, "tracking.objects", f"{name!r} is not a URDF body")
        for name in (config.robot_camera, *config.external_cameras):
            if name not in cameras:
                raise world_error(spec.path, "tracking", f"no camera {name!r}")
        return config

    # -- public models ------------------------------------------------------------------------
    def codebook(self, encoder: Any = None, encoder_options: dict | None = None, *,
                 n_train: int | None = None) -> tuple[Codebook, Any]:
        """The tracked object's codebook and encoder (rendered once, cached on disk).

        ``encoder`` / ``encoder_options`` default to the scenario's; ``n_train`` as in
        :func:`object_codebook`. The build's timings are in ``codebook_info``.
        """
        self._check_reset("codebook")
        name = self.object_name
        kind = self.encoder if encoder is None else EncoderKind(encoder)
        options = self.encoder_options if encoder is None else encoder_options
        key = (name, kind.value, repr(sorted((options or {}).items())), n_train)
        if key not in self._models:
            c = self.config
            self._models[key] = object_codebook(
                self.spec, name, self.grid, crop_size_m=c.crop_size_m,
                distance_m=c.codebook_distance_m, crop_pixels=c.crop_pixels,
                cache_dir=self.cache_dir, encoder=kind, encoder_options=options,
                n_train=n_train)
        self.codebook_info = self._models[key][2]
        return self._models[key][:2]

    def model_points(self) -> np.ndarray:
        self._check_reset("model_points")
        return model_points(self.spec, self.object_name)

    def describe(self) -> dict:
        return {"world": self.spec.name, "object": getattr(self, "object_name", None),
                "objects": list(self.config.objects), "cameras": list(self.cameras),
                "grid": self.grid.key, "n_steps": self.n_steps,
                "crop_size_m": self.config.crop_size_m}

    # -- episode ------------------------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None
              ) -> tuple[MultiViewObservation, dict]:
        s_path, s_odo, s_cam = self._begin_episode(seed, 3)
        if self._fixed_object is not None:
            self.object_name = self._fixed_object
        elif self._run is not None:
            self.object_name = self.objects[self._run % len(self.objects)]
        else:
            k = int(seed) if isinstance(seed, (int, np.integer)) else \
                int(np.random.default_rng(s_path).integers(1 << 30))
            self.object_name = self.objects[k % len(self.objects)]
        body = _body(self.spec, self.object_name)
        offset = np.eye(4)
        offset[:3, 3] = model_center(self.spec, self.object_name)
        self.T_world_object = pose_matrix(body.position, body.orientation) @ offset
        self._object_id = self.world.bodies[self.object_name]
        c = self.config
        heading = np.deg2rad(np.random.default_rng(s_path).uniform(-1, 1) * c.approach_spread_deg)
        self._heading = heading
        self._sweep_sign = 1.0 if np.random.default_rng(s_path).random() < 0.5 else -1.0
        self._distances = np.linspace(c.start_distance_m, c.stop_distance_m, self.n_steps + 1)
        self._odo = np.random.default_rng(s_odo)
        self.world.reset_cameras(s_cam)
        self._T_est = None
        obs, info = self._observe()
        self.prior = self._first_prior(obs)
        return obs, info

    def step(self) -> tuple[CameraMotion, MultiViewObservation, dict]:
        self._advance()
        T_prev, T_est_prev = self._T_true, self._T_est
        obs, info = self._observe(T_prev, T_est_prev)
        return self._control, obs, info

    def _place_robot(self) -> np.ndarray:
        c = self.config
        d, h = self._distances[self._t], self._heading
        x, y = self.T_world_object[:2, 3] - d * np.array([np.cos(h), np.sin(h)])
        robot = self.world.robot(c.robot)
        robot.set_planar_pose(float(x), float(y), float(h))
        camera = self.world.camera(c.robot_camera)
        if c.has_arm:
            camera.mount_from_camera = self._arm_pose(robot.base_pose, camera)
        return camera.pose

    def _arm_pose(self, T_world_base: np.ndarray, camera: Any) -> np.ndarray:
        """``T^base_camera`` of the arm at this step (see the class docstring)."""
        c = self.config
        if not hasattr(self, "_mount0"):
            self._mount0 = camera.mount_from_camera.copy()       # the world file's pose
        s = self._t / max(self.n_steps, 1)                        # 0 .. 1 over the episode
        T = self._mount0.copy()
        if c.arm_height_m is not None:
            T[2, 3] = (1 - s) * c.arm_height_m[0] + s * c.arm_height_m[1]
        T[1, 3] += self._sweep_sign * c.arm_sweep_m * np.sin(np.pi * s)
        if c.arm_look_at_object:
            target = (np.linalg.inv(T_world_base) @ self.T_world_object)[:3, 3]
            T = camera_look_at(T[:3, 3], target)
        return T

    def _observe(self, T_prev: np.ndarray | None = None, T_est_prev: np.ndarray | None = None
                 ) -> tuple[MultiViewObservation, dict]:
        c = self.config
        T_true = self._place_robot()                             # T^w_{cr_t}
        if T_prev is None:
            T_est, motion = T_true.copy(), np.eye(4)
        else:
            motion = np.linalg.inv(T_true) @ T_prev              # T^{cr_t}_{cr_t-1}
            noise = np.eye(4)                                    # odometry noise
            noise[:3, :3] = Rotation.from_rotvec(
                [0.0, np.deg2rad(self._odo.normal(0.0, c.odometry_std_deg)), 0.0]).as_matrix()
            noise[:3, 3] = self._odo.normal(0.0, c.odometry_std_m, 3)
            motion = noise @ motion
            T_est = T_est_prev @ np.linalg.inv(motion)
        views, n_pixels, frames = [], {}, {}
        self.rendered_ = {}                                      # for exporters (BOP)
        for name in self.cameras:
            cam = self.world.camera(name)
            frame = cam.render()
            self.rendered_[name] = frame
            mask = frame.seg == self._object_id
            n_pixels[name] = int(mask.sum())
            grey = frame.rgb.astype(np.float32).mean(axis=2) / 255.0
            grey[~mask] = 0.0
            pose = np.eye(4) if name == c.robot_camera else np.linalg.inv(T_est) @ cam.pose
            views.append(CameraView(grey, cam.K.copy(), pose, name,
                                    bool(n_pixels[name] >= c.min_object_pixels)))
            frames[name] = (mask, frame.depth)
        ext = {}
        if T_prev is not None:
            for name in self.cameras:
                if name != c.robot_camera:
                    T_w_ce = self.world.camera(name).pose
                    ext[name] = (np.linalg.inv(T_est_prev) @ T_w_ce, np.linalg.inv(T_est) @ T_w_ce)
        self._control = CameraMotion(motion, None, ext)
        if T_prev is None:
            self._frames0 = frames                               # for the first detection
        self._T_true, self._T_est = T_true, T_est
        truth = _truth(np.linalg.inv(T_true) @ self.T_world_object)
        info = {"truth": truth, "object": self.object_name, "T_world_camera": T_true,
                "T_world_camera_odometry": T_est, "object_pixels": n_pixels}
        return MultiViewObservation(tuple(views)), info

    def _first_prior(self, obs: MultiViewObservation) -> TranslationPrior:
        """One Gaussian per camera whose segmentation finds the object at step 0."""
        found = {}
        for name, (mask, depth) in self._frames0.items():
            d = detect(mask, depth, self.config.min_object_pixels)
            if d is not None:
                found[name] = d
        if not found:
            raise ValueError(f"object: {self.object_name!r} is seen by no camera at step 0")
        return TranslationPrior.from_pixels(obs.views, found, std_px=6.0, depth_std_m=0.05)

    def _repr_world(self) -> str:
        return self.spec.name

    def _repr_fields(self) -> dict[str, Any]:
        return {"object": self._fixed_object, "n_steps": self.n_steps, "cameras": self.cameras}
