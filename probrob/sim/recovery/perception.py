"""The recovery loop's Perception over the PyBullet world (Blessing, Lanser & Zierl, *Vision-based handling with a mobile robot*, Figs. 2, 6 and 9).

:class:`SimRecoveryPerception` implements :class:`probrob.recovery.observations.Perception`:
for a :class:`~probrob.recovery.planner.PerceptionRequest` the robot guiding system moves
the gripper camera to the requested viewpoint (closed-form IK of the IRB 120, planned with
the CALIBRATED hand-eye X; platform moves if the arm cannot reach), applies the camera
settings, grabs an image and undistorts it with the CALIBRATED K and distortion (``capture``;
calling it also localises the workpiece, :func:`probrob.recovery.observations.observe`); with ``motion_stereo`` a
second image after a known sideways move of the camera joins the refinement (the move
``T_c2_c1`` from the flange poses and the calibrated X,
:func:`probrob.recovery.pose.camera_motion`). The context is the expected image region
of the workpiece at its EXPECTED pose (viewpoint 0: its bounding box; the overview
viewpoints: widened by ``overview_margin``) and its expected distance. ``truth`` is the
true ``T_camera_object`` of the last (reference) image, for scoring only. Without a
calibration the localisation says UNCALIBRATED.

Episodes (:func:`make_episode`): the workpiece lies near its expected slot in the toolbox
(random yaw, +-2 cm); viewpoint 0 is planned at the expected pose (0.55 m,
elevation 50-62 deg, from the robot's side), viewpoints 1-3 are overview views (0.65 m) from the
left, the right (64-72 deg) and above (72-77 deg). The injected faults (:class:`probrob.recovery.InjectedFault`)
are physical:

=============  ==============================================================================
REFLECTION     the lamp hangs in the mirror direction of viewpoint 0 about the workpiece face
               that faces that camera most (a polished face: Blinn-Phong highlight)
BLUR           the focus starts ``blur_focus_offset`` (-0.3 m) off the expected distance
LOW_LIGHT      the lights dimmed to ``low_light`` (0.3)
DARK           the lights nearly off, ``dark_light`` (0.03)
WRONG_PART     the workpiece lies ``wrong_part_offset`` (0.15 m) from its expected slot
OCCLUSION      a sheet (toolbox grey) on a bracket in the line of sight of viewpoint 0, 0.1 m in front of
               the camera, hiding 60 % of the workpiece's width (clear of it from the other views)
=============  ==============================================================================

:class:`SimPerceptionFactory` owns one :class:`~probrob.sim.recovery.world.RecoveryWorld`
(one pybullet client; close it), calibrates it once (:func:`calibrate_in_world`) and is
the ``perception_factory`` of :func:`probrob.recovery.episodes.run_episode`::

    with SimPerceptionFactory() as factory:
        record = run_episode(view_model, [InjectedFault.BLUR], ErrorHandling.FULL, seed=3,
                             perception_factory=factory)
"""

from __future__ import annotations

import atexit
import os
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import project_from_pose
from probrob.recovery.camera import look_at
from probrob.recovery.indicators import IndicatorContext
from probrob.recovery.observations import ImageObservation, observe
from probrob.recovery.planner import CameraSettings, Observation, PerceptionRequest
from probrob.recovery.pose import camera_motion
from probrob.recovery.recognition import ViewModel
from probrob.recovery.synthetic import InjectedFault
from probrob.sim.paths import resolve_world_path
from probrob.sim.recovery.world import RecoveryWorld
from probrob.sim.recovery.calibration import WorldCalibration, calibrate_in_world

__all__ = ["EpisodeConfig", "RecoveryEpisode", "make_episode", "SimRecoveryPerception", "SimPerceptionFactory",
           "make_perception_factory", "close_perception_factories", "calibration_scores"]


@dataclass(frozen=True)
class EpisodeConfig:
    """Geometry and fault strengths of the episodes (see the module docstring)."""

    initial_distance: float = 0.55
    initial_elevation_deg: tuple[float, float] = (50.0, 62.0)
    initial_azimuth_jitter: float = 0.3
    overview_distance: float = 0.65
    overview_elevation_deg: tuple[float, float] = (64.0, 72.0)
    top_elevation_deg: tuple[float, float] = (72.0, 77.0)
    position_jitter: float = 0.02
    blur_focus_offset: float = -0.3
    low_light: float = 0.3
    dark_light: float = 0.03
    wrong_part_offset: float = 0.15
    occluder_from_camera: float = 0.1
    occluded_fraction: float = 0.6
    occluder_color: tuple[float, float, float] = (0.22, 0.23, 0.25)
    lamp_distance: float = 0.6
    overview_margin: float = 0.2
    region_margin_px: float = 40.0
    stereo_baseline: float = 0.08


@dataclass(frozen=True, eq=False)
class RecoveryEpisode:
    """One episode's physical setup.

    Attributes
    ----------
    faults : frozenset of InjectedFault
    seed : int
    T_world_expected, T_world_object : ndarray of shape (4, 4)
        Where the workpiece is expected and where it lies.
    T_world_cameras : ndarray of shape (n_viewpoints, 4, 4)
        The planned camera poses of the viewpoints (0: the initial one).
    initial_request : PerceptionRequest
    lamp_position : ndarray of shape (3,)
    room_light : float
    occluder : (T_world_occluder, size) or None
    """

    faults: frozenset
    seed: int
    T_world_expected: NDArray[np.float64]
    T_world_object: NDArray[np.float64]
    T_world_cameras: NDArray[np.float64]
    initial_request: PerceptionRequest
    lamp_position: NDArray[np.float64]
    room_light: float
    occluder: tuple | None


def _eye(centre, r, el, az):
    return centre + r * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def make_episode(world: RecoveryWorld, view_model: ViewModel, faults=(), rng: RNGLike = None,
                 config: EpisodeConfig = EpisodeConfig()) -> RecoveryEpisode:
    """A random episode (see the module docstring); same ``rng`` seed, same episode."""
    faults = frozenset(InjectedFault(f) for f in faults)
    gen = as_generator(rng)
    seed = int(gen.integers(2 ** 31))
    model = view_model.model
    cfg = config
    T_exp = make_transform(None, world.part_expected)
    yaw = gen.uniform(-np.pi, np.pi)
    t = world.part_expected + np.append(gen.uniform(-cfg.position_jitter, cfg.position_jitter, 2), 0.0)
    if InjectedFault.WRONG_PART in faults:
        a = gen.uniform(0, 2 * np.pi)
        t = t + cfg.wrong_part_offset * np.array([np.cos(a), np.sin(a), 0.0])
    T_obj = make_transform(Rotation.from_euler("z", yaw), t)
    c = (T_exp @ np.append(model.centre, 1.0))[:3]
    az0 = np.pi + gen.uniform(-cfg.initial_azimuth_jitter, cfg.initial_azimuth_jitter)
    eyes = [_eye(c, cfg.initial_distance, np.radians(gen.uniform(*cfg.initial_elevation_deg)), az0)]
    for daz, el in ((-0.6, cfg.overview_elevation_deg), (0.6, cfg.overview_elevation_deg),
                    (0.0, cfg.top_elevation_deg)):
        eyes.append(_eye(c, cfg.overview_distance, np.radians(gen.uniform(*el)),
                         np.pi + daz + gen.uniform(-0.1, 0.1)))
    cams = np.stack([look_at(e, c) for e in eyes])
    focus = float(np.linalg.norm(eyes[0] - c))
    if InjectedFault.BLUR in faults:
        focus += cfg.blur_focus_offset
    request = PerceptionRequest(camera=CameraSettings(focus=focus))
    lamp = world.default_lamp_position.copy()
    if InjectedFault.REFLECTION in faults:
        R = T_obj[:3, :3]
        best, score = None, -np.inf
        for k, loop in enumerate(model.faces):
            centroid = (T_obj @ np.append(model.vertices[list(loop)].mean(axis=0), 1.0))[:3]
            n = R @ model.normals[k]
            d = eyes[0] - centroid
            d /= np.linalg.norm(d)
            if n @ d > score:
                best, score = (centroid, n, d), n @ d
        centroid, n, d = best
        lamp = centroid + cfg.lamp_distance * (2 * (n @ d) * n - d)               # mirror of the view ray
    light = cfg.dark_light if InjectedFault.DARK in faults else cfg.low_light if InjectedFault.LOW_LIGHT in faults \
        else 1.0
    occluder = None
    if InjectedFault.OCCLUSION in faults:
        T0 = cams[0]
        Pc = (invert(T0) @ np.c_[model.vertices @ T_obj[:3, :3].T + T_obj[:3, 3], np.ones(len(model.vertices))].T)[:3].T
        K = world.lens.K
        uv = Pc[:, :2] / Pc[:, 2:3] * [K[0, 0], K[1, 1]] + K[:2, 2]
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        half = int(gen.integers(2))
        cover = cfg.occluded_fraction * (hi[0] - lo[0])
        x0 = lo[0] - 10 if half == 0 else hi[0] - cover
        x1 = lo[0] + cover if half == 0 else hi[0] + 10
        y0, y1 = lo[1] - 10, hi[1] + 10
        z = cfg.occluder_from_camera
        X = (np.array([x0, x1]) - K[0, 2]) / K[0, 0] * z
        Y = (np.array([y0, y1]) - K[1, 2]) / K[1, 1] * z
        centre = np.array([X.mean(), Y.mean(), z])
        occluder = (T0 @ make_transform(None, centre), np.array([X[1] - X[0], Y[1] - Y[0], 0.004]))
    return RecoveryEpisode(faults, seed, T_exp, T_obj, cams, request, np.asarray(lamp, float), float(light), occluder)


class SimRecoveryPerception:
    """The :class:`~probrob.recovery.observations.Perception` of one episode in the world.

    Parameters
    ----------
    world : RecoveryWorld
        Shared; the episode's scene is (re)applied before every image.
    episode : RecoveryEpisode
    view_model : ViewModel
    calibration : WorldCalibration or None
        None: a camera never calibrated (the localisation says UNCALIBRATED).
    config : EpisodeConfig

    Attributes
    ----------
    calls : int
        Images taken (motion stereo counts two).
    truth : ndarray of shape (4, 4) or None
        True ``T_camera_object`` of the last reference image (scoring only).
    """

    def __init__(self, world: RecoveryWorld, episode: RecoveryEpisode, view_model: ViewModel,
                 calibration: WorldCalibration | None, config: EpisodeConfig = EpisodeConfig()):
        self.world = world
        self.episode = episode
        self.view_model = view_model
        self.calibration = calibration
        self.config = config
        self.calls = 0
        self.truth: NDArray[np.float64] | None = None
        self.last_raw: NDArray[np.uint8] | None = None
        w, h = world.lens.image_size
        if calibration is not None:
            self._maps = cv2.initUndistortRectifyMap(calibration.K, calibration.dist, None, calibration.K, (w, h),
                                                     cv2.CV_32FC1)
            self.K = calibration.K
            self.X = calibration.T_flange_camera
        else:
            self._maps = None
            self.K = None
            self.X = world.T_flange_camera_nominal
        #: the datasheet camera (f / pixel pitch, centred): the expected region before calibrating
        self.nominal_K = np.array([[world.lens.focal_length_m / world.lens.pixel_pitch_m, 0.0, (w - 1) / 2],
                                   [0.0, world.lens.focal_length_m / world.lens.pixel_pitch_m, (h - 1) / 2],
                                   [0.0, 0.0, 1.0]])

    def apply_scene(self) -> None:
        """Put the episode's workpiece, lamp, lights and occluder into the shared world."""
        w, ep = self.world, self.episode
        if getattr(w, "_scene_owner", None) is self:
            return
        w.set_platform_pose(0.0, 0.0, 0.0)
        w.place_part(self.view_model.model, ep.T_world_object)
        w.set_lighting(lamp_position=ep.lamp_position, room_light=ep.room_light * w.cfg["room_light"])
        if ep.occluder is None:
            w.remove_occluder()
        else:
            w.place_occluder(*ep.occluder, color=self.config.occluder_color)
        w._scene_owner = self

    def _grab(self, T_plan, settings, gen):
        if not self.world.move_camera_to(T_plan, self.X):
            raise RuntimeError("viewpoint not reachable by the arm, even after platform moves")
        im = self.world.render(settings, rng=gen)
        self.calls += 1
        rect = im.image if self._maps is None else cv2.remap(im.image, *self._maps, cv2.INTER_LINEAR,
                                                              borderMode=cv2.BORDER_REPLICATE)
        return im, rect

    def context(self, viewpoint: int, T_world_flange: NDArray[np.float64]) -> IndicatorContext:
        """Expected region and distance of the workpiece at its expected pose, as planned."""
        w = self.world
        K = self.K if self.K is not None else self.nominal_K
        T_ce = invert(T_world_flange @ self.X) @ self.episode.T_world_expected
        m = self.view_model.model
        pad = 0.0 if viewpoint == 0 else self.config.overview_margin
        lo, hi = m.vertices.min(0) - [pad, pad, 0], m.vertices.max(0) + [pad, pad, 0]
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        uv, _ = project_from_pose(T_ce, K, corners)
        mg = self.config.region_margin_px
        a, b = uv.min(0) - mg, uv.max(0) + mg
        return IndicatorContext(w.lens.image_size, (int(a[0]), int(a[1]), int(b[0] - a[0]), int(b[1] - a[1])),
                                float((T_ce @ np.append(m.centre, 1.0))[2]))

    def capture(self, request: PerceptionRequest) -> ImageObservation:
        if not isinstance(request, PerceptionRequest):
            raise ValueError(f"request: expected a PerceptionRequest, got {type(request).__name__}")
        self.apply_scene()
        ep = self.episode
        gen = np.random.default_rng([ep.seed, self.calls])
        v = int(request.viewpoint) % len(ep.T_world_cameras)
        T_plan = ep.T_world_cameras[v]
        im, rect = self._grab(T_plan, request.camera, gen)
        T_wf1 = im.T_world_flange
        truth = invert(im.T_world_camera) @ ep.T_world_object
        extra = ()
        if request.motion_stereo:
            c = (ep.T_world_expected @ np.append(self.view_model.model.centre, 1.0))[:3]
            im2 = None
            for side in (1.0, -1.0):                     # sideways along the image x, else the other way
                eye2 = T_plan[:3, 3] + side * self.config.stereo_baseline * T_plan[:3, 0]
                if self.world.solve_camera_pose(look_at(eye2, c), self.X) is not None:
                    im2, rect2 = self._grab(look_at(eye2, c), request.camera, gen)
                    break
            if im2 is None:
                raise RuntimeError("motion stereo: neither sideways move is reachable")
            extra = ((camera_motion(T_wf1, im2.T_world_flange, self.X), rect2),)
        self.truth = truth
        self.last_raw = im.image
        return ImageObservation(rect, self.K, self.context(v, T_wf1), request, T_wf1 @ self.X, extra)

    def __call__(self, request: PerceptionRequest) -> Observation:
        return observe(self.capture(request), self.view_model)


class SimPerceptionFactory:
    """``perception_factory(view_model, faults, seed) -> (perception, initial request)``.

    Owns one :class:`RecoveryWorld` (close it, or use ``with``) and its calibration.

    Parameters
    ----------
    world : str or path-like
    calibration : WorldCalibration, None or "auto"
        "auto": :func:`calibrate_in_world` once with ``n_calibration_views`` views;
        None: an uncalibrated camera.
    n_calibration_views : int
    calibration_seed : int
    config : EpisodeConfig
    cache_dir : path-like, optional
    """

    def __init__(self, world: str | os.PathLike = "recovery_cell", *, calibration="auto",
                 n_calibration_views: int = 12, calibration_seed: int = 0,
                 config: EpisodeConfig = EpisodeConfig(), cache_dir: str | os.PathLike | None = None):
        if not (calibration is None or calibration == "auto" or isinstance(calibration, WorldCalibration)):
            raise ValueError(f"calibration: expected a WorldCalibration, None or 'auto', got {calibration!r}")
        self.world = RecoveryWorld(world, cache_dir=cache_dir)
        self.config = config
        try:
            if isinstance(calibration, str):
                calibration = calibrate_in_world(self.world, n_calibration_views, calibration_seed)
        except BaseException:
            self.world.close()
            raise
        self.calibration = calibration
        self.workpiece = self.world.workpiece

    def episode(self, view_model: ViewModel, faults, seed: int) -> RecoveryEpisode:
        return make_episode(self.world, view_model, faults, seed, self.config)

    def __call__(self, view_model: ViewModel, faults, seed: int):
        ep = self.episode(view_model, faults, seed)
        return SimRecoveryPerception(self.world, ep, view_model, self.calibration, self.config), ep.initial_request

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> "SimPerceptionFactory":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_FACTORIES: dict = {}


def make_perception_factory(world: str | os.PathLike = "recovery_cell", *, n_calibration_views: int = 12,
                            calibration_seed: int = 0, calibrated: bool = True) -> SimPerceptionFactory:
    """A calibrated :class:`SimPerceptionFactory` of ``world``, one per process and setting.

    Calibrating takes a dozen renders, so the factory (its world, one pybullet client, and
    its calibration) is kept for the process and reused by later calls; it is closed at
    exit (or by :func:`close_perception_factories`). A closed one is rebuilt.
    ``.workpiece`` names the target workpiece of the world (``[recovery] workpiece``).
    """
    key = (str(resolve_world_path(world)), int(n_calibration_views), int(calibration_seed), bool(calibrated))
    f = _FACTORIES.get(key)
    if f is None or f.world.closed:
        if not _FACTORIES:
            atexit.register(close_perception_factories)
        f = SimPerceptionFactory(key[0], calibration="auto" if calibrated else None,
                                 n_calibration_views=n_calibration_views, calibration_seed=calibration_seed)
        _FACTORIES[key] = f
    return f


def close_perception_factories() -> None:
    """Close every factory made by :func:`make_perception_factory`."""
    while _FACTORIES:
        _, f = _FACTORIES.popitem()
        f.close()


def calibration_scores(world: str | os.PathLike = "recovery_cell", *, n_views: int = 12, rng: RNGLike = None) -> dict:
    """One calibration run in a fresh world: errors against the true K, dist and X, JSON-ready.

    ``{"intrinsics": {"focal_error_px", "principal_point_error_px", "mapping_error_px",
    "max_mapping_error_px", "reprojection_rms_px", "n_views_used"}, "hand_eye": {method:
    {"rotation_error_deg", "translation_error_mm"}}, "hand_eye_method": the chosen one}``.
    """
    with RecoveryWorld(world) as w:
        cal = calibrate_in_world(w, n_views, rng)
    s = cal.intrinsics_score
    return {"intrinsics": {"focal_error_px": s.focal_error_px, "principal_point_error_px": s.principal_point_error_px,
                           "mapping_error_px": s.mapping_error_px, "max_mapping_error_px": s.max_mapping_error_px,
                           "reprojection_rms_px": cal.intrinsics.rms_px,
                           "n_views_used": len(cal.intrinsics.used_views)},
            "hand_eye": {m.name.lower(): {"rotation_error_deg": e.rotation_error_deg,
                                          "translation_error_mm": e.translation_error_mm}
                         for m, e in cal.hand_eye_scores.items()},
            "hand_eye_method": cal.method.name.lower()}
