"""Camera moves for next-best-view in the tracking world (a step beyond Naik et al., ICRA 2022).

After an episode of :class:`~probrob.sim.tracking.scenario.TrackingScenario` the robot camera may
move once more before the next filter step:

* :func:`orbit_candidates` -- the reachable moves: orbits about the *estimated* object
  centre (the belief's translation mean put into the world by odometry, never the truth)
  by an azimuth, an elevation and a distance factor, each looking at that centre, plus
  "stay" (the identity); as :class:`~probrob.tracking.nbv.ViewCandidate` in the current
  robot-camera frame, ``T^{cr}_{v}``;
* :func:`execute_move` -- carries a move out: the camera (on the mobile manipulator's arm;
  here placed kinematically) goes to the commanded pose with the odometry's noise, every
  camera renders, and the filter gets the control (the *commanded* motion, as odometry
  reports it) and the observation, like a scenario step;
* :func:`calibrate_observation_model` -- the planner's encoder noise model (sigma) and
  crop-misalignment width (rho) measured on the object's own codebook renders.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.core.seeding import as_generator, child_seeds
from probrob.sim.camera import Camera
from probrob.sim.tracking.codebook import render_view_crops
from probrob.sim.tracking.scenario import TrackingScenario
from probrob.tracking import CameraMotion, CameraView, CropAugmenter, MultiViewObservation
from probrob.tracking.expected_entropy import embedding_noise_from_codes
from probrob.tracking.nbv import CLOSER_MOVE, FIXED_MOVE, ViewCandidate  # noqa: F401 (re-exported)
from probrob.tracking.rotations import RotationGrid
from probrob.tracking.synthetic import look_at

__all__ = ["orbit_candidates", "FIXED_MOVE", "CLOSER_MOVE", "find_move", "MoveResult",
           "execute_move", "calibrate_observation_model", "object_estimate_world"]



def object_estimate_world(T_world_camera_odometry: np.ndarray, translation_cr: Any) -> np.ndarray:
    """The estimated object centre in the world: ``T^w_cr (odometry) t^cr``, shape (3,)."""
    T = np.asarray(T_world_camera_odometry, dtype=np.float64)
    return T[:3, :3] @ np.asarray(translation_cr, dtype=np.float64).reshape(3) + T[:3, 3]


def orbit_candidates(T_world_camera: np.ndarray, object_world: Any, *,
                     azimuths_deg: Sequence[float] = (-60.0, -30.0, 0.0, 30.0, 60.0),
                     elevations_deg: Sequence[float] = (0.0, 25.0),
                     distance_scales: Sequence[float] = (1.0, 0.75),
                     min_height_m: float = 0.55, max_elevation_deg: float = 80.0
                     ) -> list[ViewCandidate]:
    """Moves of the robot camera about the estimated object centre.

    The camera's spherical coordinates about the centre (azimuth a0, elevation e0,
    distance D, world z up) become ``(a0 + da, min(e0 + de, max_elevation), s D)``; the new
    camera looks at the centre (image down = -z). Candidate 0 is "stay" (the identity, the
    current camera unchanged); the combination (0, 0, 1) is left out (it only re-aims the
    camera), as are poses below ``min_height_m``.

    Parameters
    ----------
    T_world_camera : ndarray of shape (4, 4)
        The robot camera's pose as the robot knows it (odometry).
    object_world : array_like of shape (3,)
        The estimated object centre in the world.

    Returns
    -------
    list of ViewCandidate
        ``pose`` = ``T^{cr}_{v}``; ``params`` = ``{"azimuth_deg", "elevation_deg",
        "distance_scale"}`` (the offsets).
    """
    T = np.asarray(T_world_camera, dtype=np.float64)
    o = np.asarray(object_world, dtype=np.float64).reshape(3)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.all(np.isfinite(o)):
        raise ValueError("T_world_camera, object_world: expected a finite 4x4 pose and a point")
    r = T[:3, 3] - o
    D = float(np.linalg.norm(r))
    if not D > 1e-3:
        raise ValueError("object_world: expected a point away from the camera")
    a0 = np.arctan2(r[1], r[0])
    e0 = np.arcsin(np.clip(r[2] / D, -1.0, 1.0))
    T_cr_w = np.linalg.inv(T)
    out = [ViewCandidate("stay", np.eye(4), {"azimuth_deg": 0.0, "elevation_deg": 0.0,
                                             "distance_scale": 1.0})]
    for s in distance_scales:
        for de in elevations_deg:
            for da in azimuths_deg:
                if (da, de, s) == (0.0, 0.0, 1.0):
                    continue
                a = a0 + np.deg2rad(da)
                e = min(e0 + np.deg2rad(de), np.deg2rad(max_elevation_deg))
                ray = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
                eye = o + s * D * ray
                if eye[2] < min_height_m:
                    continue
                T_w_v = look_at(eye, o, (0.0, 0.0, 1.0))
                params = {"azimuth_deg": float(da), "elevation_deg": float(de),
                          "distance_scale": float(s)}
                out.append(ViewCandidate(f"az{da:+.0f}_el{de:+.0f}_d{s:g}", T_cr_w @ T_w_v,
                                         params))
    return out


def find_move(candidates: Sequence[ViewCandidate], params: dict) -> int:
    """Index of the candidate whose ``params`` equal ``params`` (e.g. :data:`FIXED_MOVE`)."""
    for k, c in enumerate(candidates):
        if c.params is not None and all(np.isclose(c.params.get(key, np.nan), v)
                                        for key, v in params.items()):
            return k
    raise ValueError(f"params: no candidate with {params}")


class _FixedMount:
    def __init__(self, T_world_mount: np.ndarray):
        self._T = T_world_mount

    def world_from_mount(self) -> np.ndarray:
        return self._T.copy()


@dataclass(frozen=True, eq=False)
class MoveResult:
    """What one executed camera move gives: the filter's control and observation, and the
    truth (``(t, rotvec)`` of ``T^{v}_{o}``) with the camera's true and odometry poses."""

    control: CameraMotion
    observation: MultiViewObservation
    truth: np.ndarray
    T_world_camera: np.ndarray
    T_world_camera_odometry: np.ndarray
    object_pixels: dict


def execute_move(scenario: TrackingScenario, info: dict, candidate: ViewCandidate, *,
                 seed: Any = None) -> MoveResult:
    """Move the robot camera by ``candidate`` from the scenario's last step and render.

    The true motion is the commanded ``T^{cr}_{v}`` times a noise transform (the world's
    ``odometry_std_m`` per axis, ``odometry_std_deg`` about the camera's y axis); the
    robot's own pose estimate follows the command. The robot camera renders from its new
    pose (a camera of the same spec on a mount placed there: the arm's camera), the
    external cameras from theirs; the scenario's robot base is not moved, so
    :meth:`~probrob.sim.tracking.scenario.TrackingScenario.step` may not be called afterwards.

    Parameters
    ----------
    scenario : TrackingScenario
        After ``reset`` (and any steps).
    info : dict
        The ``info`` of the scenario's last ``reset`` / ``step`` (its camera poses).
    candidate : ViewCandidate
    seed : int or SeedSequence
        The move's noise and the cameras' pixel noise.
    """
    if not isinstance(candidate, ViewCandidate):
        raise ValueError(f"candidate: expected a ViewCandidate, got {type(candidate).__name__}")
    cmd = np.asarray(candidate.pose, dtype=np.float64)
    if cmd.shape != (4, 4) or not np.allclose(cmd[:3, :3] @ cmd[:3, :3].T, np.eye(3), atol=1e-6):
        raise ValueError("candidate.pose: expected a rigid 4x4 transform")
    for key in ("T_world_camera", "T_world_camera_odometry"):
        if key not in info:
            raise ValueError(f"info: expected the scenario's info with {key!r}")
    c = scenario.config
    s_move, s_cam, s_robot = child_seeds(seed, 3)
    g = as_generator(s_move)
    noise = np.eye(4)
    noise[:3, :3] = Rotation.from_rotvec(
        [0.0, np.deg2rad(g.normal(0.0, c.odometry_std_deg)), 0.0]).as_matrix()
    noise[:3, 3] = g.normal(0.0, c.odometry_std_m, 3)
    T_true_prev = np.asarray(info["T_world_camera"], dtype=np.float64)
    T_est_prev = np.asarray(info["T_world_camera_odometry"], dtype=np.float64)
    T_true = T_true_prev @ cmd @ noise
    T_est = T_est_prev @ cmd
    world = scenario.world
    world.reset_cameras(s_cam)
    object_id = world.bodies[scenario.object_name]
    views, pixels, ext = [], {}, {}
    for name in scenario.cameras:
        cam = world.camera(name)
        if name == c.robot_camera:
            moved = Camera(cam.spec, _FixedMount(T_true), world)  # the arm's camera at T_true
            moved.mount_from_camera = np.eye(4)
            moved.reset(s_robot)
            frame, pose = moved.render(), np.eye(4)
        else:
            frame, pose = cam.render(), np.linalg.inv(T_est) @ cam.pose
            ext[name] = (np.linalg.inv(T_est_prev) @ cam.pose, pose)
        mask = frame.seg == object_id
        pixels[name] = int(mask.sum())
        grey = frame.rgb.astype(np.float32).mean(axis=2) / 255.0
        grey[~mask] = 0.0
        views.append(CameraView(grey, cam.K.copy(), pose, name,
                                bool(pixels[name] >= c.min_object_pixels)))
    T_v_o = np.linalg.inv(T_true) @ scenario.T_world_object
    truth = np.concatenate([T_v_o[:3, 3], Rotation.from_matrix(T_v_o[:3, :3]).as_rotvec()])
    return MoveResult(CameraMotion(np.linalg.inv(cmd), None, ext),
                      MultiViewObservation(tuple(views)), truth, T_true, T_est, pixels)


def _kept_similarity(encoder: Any, clean_codes: np.ndarray, moved: np.ndarray,
                     codebook: Any) -> float:
    """Median fraction of their similarity that moved crops keep (see the caller)."""
    f1 = encoder.encode(moved).astype(np.float64)
    f0 = clean_codes.astype(np.float64)
    f0 = f0 / np.linalg.norm(f0, axis=1, keepdims=True)
    f1 = f1 / np.linalg.norm(f1, axis=1, keepdims=True)
    if codebook is None:
        cos = np.sum(f0 * f1, axis=1)
    else:
        book = np.asarray(codebook.embeddings, dtype=np.float64)
        cos = (f1 @ book.T).max(axis=1) / (f0 @ book.T).max(axis=1)   # best match kept
    return float(np.clip(np.median(cos), 1e-3, 1 - 1e-6))


def calibrate_observation_model(scenario: TrackingScenario, encoder: Any, *,
                                codebook: Any = None, shift_fraction: float = 0.1,
                                zoom_log: float = 0.1, n_crops: int = 200,
                                step_deg: float = 30.0, rng: Any = 0) -> dict:
    """sigma, rho and rho_z of :class:`~probrob.tracking.expected_entropy.ObservationModel` for the
    scenario's object, from its renders on a coarse grid (``step_deg``), not from any
    episode:

    * sigma: :func:`~probrob.tracking.expected_entropy.embedding_noise_from_codes` of augmented crops
      (pixel noise, light gain and bias, small occluders) against their clean crops' codes;
    * rho: crops shifted by ``shift_fraction`` of their side in a random direction keep a
      fraction ``cos`` of their similarity, ``cos = exp(-d / rho)`` gives
      ``rho = d / -log(median cos)``; rho_z the same for crops zoomed by ``exp(+-zoom_log)``
      (a particle at the wrong depth). With ``codebook`` the similarity is the best over
      the codebook (``max_j c_j . f``, as the filter's likelihood sees it: a shifted crop
      still resembles a neighbouring orientation), else the cosine to the clean code.

    Returns
    -------
    dict
        ``embedding_noise_std``, ``crop_offset_scale``, ``crop_zoom_scale``,
        ``shift_cosine_median``, ``zoom_cosine_median``.
    """
    import cv2

    c = scenario.config
    crops = render_view_crops(scenario.spec, scenario.object_name, RotationGrid(step_deg),
                              distance_m=c.codebook_distance_m, crop_size_m=c.crop_size_m,
                              crop_pixels=c.crop_pixels)
    g = as_generator(rng)
    keep = crops[crops.reshape(len(crops), -1).max(axis=1) > 0]
    pick = keep[g.integers(0, len(keep), int(n_crops))]
    clean = encoder.encode(pick)
    aug = CropAugmenter(noise_std=0.01, gain_range=(0.85, 1.15), bias_range=(-0.05, 0.05),
                        occlusion_prob=0.15, occlusion_max_fraction=0.25, clutter_prob=0.0)
    sigma = embedding_noise_from_codes(encoder.encode(aug(pick, g)), clean)
    n = pick.shape[1]
    centre = ((n - 1) / 2.0, (n - 1) / 2.0)

    def warp(x: np.ndarray, M: np.ndarray) -> np.ndarray:
        return cv2.warpAffine(x, M, (n, n), borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)

    angle = g.uniform(0, 2 * np.pi, len(pick))
    shifted = np.stack([warp(x, np.float32([[1, 0, shift_fraction * n * np.cos(a)],
                                            [0, 1, shift_fraction * n * np.sin(a)]]))
                        for x, a in zip(pick, angle)])
    sign = g.choice([-1.0, 1.0], len(pick))
    zoomed = np.stack([warp(x, cv2.getRotationMatrix2D(centre, 0.0, float(np.exp(z * zoom_log))))
                       for x, z in zip(pick, sign)])
    shift_cos = _kept_similarity(encoder, clean, shifted, codebook)
    zoom_cos = _kept_similarity(encoder, clean, zoomed, codebook)
    return {"embedding_noise_std": float(sigma),
            "crop_offset_scale": float(shift_fraction / -np.log(shift_cos)),
            "crop_zoom_scale": float(zoom_log / -np.log(zoom_cos)),
            "shift_cosine_median": shift_cos, "zoom_cosine_median": zoom_cos}
