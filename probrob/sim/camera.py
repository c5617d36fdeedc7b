"""Pinhole cameras rendered with pybullet's TinyRenderer.

Conventions
-----------
- Camera frame: OpenCV's. ``z`` points forward along the optical axis, ``x`` to the right
  of the image, ``y`` down. ``camera.pose`` is ``T_world_camera`` (4x4): a point
  ``p_c`` in the camera frame is at ``T[:3, :3] @ p_c + T[:3, 3]`` in the world.
- Pixels: ``u`` is the column, ``v`` the row, pixel centres at integers (OpenCV), so
  a point at ``K @ p_c / z`` lands in pixel ``(round(v), round(u))`` of ``rgb[v, u]``.
- Depth: metric distance along the optical axis (the camera-frame ``z``), metres, float32;
  ``far`` where nothing was hit (0, no return, with a ``[cameras.sensor]`` model).
- Segmentation: pybullet's body unique id per pixel (``-1`` for background), int32; with
  ``segmentation = "link"`` in the world file, ``body + ((link + 1) << 24)`` (decode with
  :func:`decode_segmentation`).

pybullet's matrices are OpenGL's (camera looks down ``-z``, ``y`` up, column-major lists);
:func:`view_matrix_from_pose` and :func:`projection_matrix_from_K` build them from the
OpenCV pose and ``K`` and return them as ordinary row-major 4x4 arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from probrob.core.seeding import RNGLike, as_generator
from probrob.sim.rgbd_sensor import Calibration, degrade_rgbd, draw_calibration
from probrob.sim.transforms import invert_pose, pose_matrix
from probrob.sim.worldfile import CameraSpec, NoiseSpec

# OpenCV camera frame -> OpenGL camera frame: flip y and z.
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def view_matrix_from_pose(T_world_camera: ArrayLike) -> NDArray[np.float64]:
    """OpenGL view matrix (4, 4) of a camera at ``T_world_camera`` (OpenCV frame).

    ``V = diag(1, -1, -1, 1) @ inv(T_world_camera)``: world -> OpenCV camera, then flip
    ``y`` and ``z`` into OpenGL's camera frame (looking down ``-z``, ``y`` up). pybullet takes
    ``V.T.ravel()`` (column-major).
    """
    T = np.asarray(T_world_camera, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_world_camera: expected shape (4, 4), got {T.shape}")
    return _CV_TO_GL @ invert_pose(T)


def projection_matrix_from_K(K: ArrayLike, width: int, height: int, near: float,
                             far: float) -> NDArray[np.float64]:
    """OpenGL projection matrix (4, 4) that reproduces the pinhole ``K`` on a WxH image.

    OpenCV puts pixel centres at integers: pixel ``(v, u)`` sees the ray through
    ``u = fx X/Z + cx``, ``v = fy Y/Z + cy``. pybullet's TinyRenderer samples image column
    ``i`` at ``x_ndc = 2 i / W - 1`` and row ``j`` (row 0 at the top) at
    ``y_ndc = 1 - 2 (j + 1) / H`` (measured; ``test_camera.py`` holds rendered edges to
    0.05 px of the projected ones). Matching ``i = u`` and ``j = v`` with OpenGL's camera
    ``x_gl = X``, ``y_gl = -Y``, ``z_gl = -Z`` gives::

        P = [[2 fx / W, 0,         1 - 2 cx / W,          0               ],
             [0,        2 fy / H,  2 (cy + 1) / H - 1,    0               ],
             [0,        0,         -(f + n) / (f - n),    -2 f n / (f - n)],
             [0,        0,         -1,                    0               ]]

    pybullet takes ``P.T.ravel()`` (column-major).
    """
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3):
        raise ValueError(f"K: expected shape (3, 3), got {K.shape}")
    if not (width > 0 and height > 0):
        raise ValueError(f"width/height: expected positive sizes, got {width}x{height}")
    if not 0 < near < far:
        raise ValueError(f"near/far: expected 0 < near < far, got near={near}, far={far}")
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    n, f = float(near), float(far)
    return np.array([
        [2 * fx / width, 0.0, 1 - 2 * cx / width, 0.0],
        [0.0, 2 * fy / height, 2 * (cy + 1) / height - 1, 0.0],
        [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def depth_from_zbuffer(zbuffer: ArrayLike, near: float, far: float) -> NDArray[np.float32]:
    """Metric depth along the optical axis from pybullet's depth buffer values in [0, 1].

    ``depth = far * near / (far - (far - near) * z)`` (inverse of OpenGL's perspective depth).
    """
    z = np.asarray(zbuffer, dtype=np.float64)
    return (far * near / (far - (far - near) * z)).astype(np.float32)


def decode_segmentation(seg: ArrayLike) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """Split a ``segmentation = "link"`` mask into ``(body_id, link_index)`` arrays.

    pybullet encodes ``body + ((link + 1) << 24)``; the base link has index ``-1``; background
    pixels (``-1``) give body ``-1`` and link ``-1``.
    """
    seg = np.asarray(seg, dtype=np.int32)
    body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1).astype(np.int32)
    link = np.where(seg >= 0, (seg >> 24) - 1, -1).astype(np.int32)
    return body, link


def apply_noise(rgb: NDArray[np.uint8], depth: NDArray[np.float32], noise: NoiseSpec,
                rng: np.random.Generator) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
    """Camera noise in a fixed order: exposure gain, blur, pixel noise; then depth noise.

    ``rgb' = clip(G_sigma * (g * rgb) + N(0, pixel_std^2))`` with
    ``g = gain * exp(gain_std * e)``, ``e ~ N(0, 1)`` once per frame, ``G_sigma`` the
    cv2.GaussianBlur of ``blur_sigma_px``; ``depth' = depth + N(0, depth_std_m^2)``.
    Draws happen only for non-zero parameters, so a noise-free camera consumes no randomness.

    Parameters
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
    depth : ndarray of shape (H, W), float32
    noise : NoiseSpec
    rng : numpy.random.Generator

    Returns
    -------
    rgb, depth : ndarrays of the same shapes and dtypes
    """
    if noise.is_off:
        return rgb, depth
    image = rgb.astype(np.float32)
    gain = noise.gain
    if noise.gain_std > 0:
        gain *= float(np.exp(noise.gain_std * rng.standard_normal()))
    if gain != 1.0:
        image *= np.float32(gain)
    if noise.blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), sigmaX=noise.blur_sigma_px)
    if noise.pixel_std > 0:
        image += np.float32(noise.pixel_std) * rng.standard_normal(image.shape, dtype=np.float32)
    rgb = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if noise.depth_std_m > 0:
        depth = depth + np.float32(noise.depth_std_m) * rng.standard_normal(depth.shape, dtype=np.float32)
    return rgb, depth


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered image.

    Attributes
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
    depth : ndarray of shape (H, W), float32
        Metres along the optical axis.
    seg : ndarray of shape (H, W), int32
        pybullet body unique id, -1 for background.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    seg: NDArray[np.int32]


class Mount(Protocol):
    """Where a camera is attached: gives ``T_world_mount`` (4, 4) now."""

    def world_from_mount(self) -> NDArray[np.float64]: ...


class Camera:
    """A pinhole camera in a :class:`probrob.sim.world.World`, built from a ``[[cameras]]`` entry.

    Parameters
    ----------
    spec : CameraSpec
        Size, intrinsics, near/far, noise and the camera's pose in its mount frame.
    mount : Mount
        The world, a robot base or a robot link (see :mod:`probrob.sim.robots`).
    world : World
        The owning world (its physics client, light settings and open/closed state).

    Attributes
    ----------
    K : ndarray of shape (3, 3)
        The true intrinsics (the renders use them).
    width, height : int
    near, far : float
    calibration : Calibration or None
        With a ``[cameras.sensor]`` model: this run's calibration errors, drawn by
        :meth:`reset` (:func:`probrob.sim.rgbd_sensor.draw_calibration`); None without one.
    """

    def __init__(self, spec: CameraSpec, mount: Mount, world: Any) -> None:
        self.spec = spec
        self.name = spec.name
        self.width, self.height = spec.width, spec.height
        self.near, self.far = spec.near, spec.far
        self.K = spec.K
        self.mount = mount
        self._world = world
        self.mount_from_camera = pose_matrix(spec.position, spec.orientation)
        self._projection_gl = projection_matrix_from_K(
            self.K, self.width, self.height, self.near, self.far).T.ravel().tolist()
        self._flags = (p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX
                       if spec.segmentation == "link" else 0)
        self.reset(0)

    def reset(self, rng: RNGLike = None) -> None:
        """Give the camera its noise generator (an int, SeedSequence or Generator).

        With a sensor model, the run's calibration errors are drawn from it first.
        """
        self._rng = as_generator(rng)
        self.calibration: Calibration | None = None
        if self.spec.sensor is not None:
            self.calibration = draw_calibration(self.spec.sensor, self.K, self._rng)

    @property
    def K_calibrated(self) -> NDArray[np.float64]:
        """The intrinsics a user is told (3, 3): ``K`` with this run's calibration error."""
        return self.K.copy() if self.calibration is None else self.calibration.K_calibrated.copy()

    @property
    def mount_from_camera_calibrated(self) -> NDArray[np.float64]:
        """The mount-to-camera (hand-eye) transform a user is told (4, 4), with this run's error."""
        if self.calibration is None:
            return self.mount_from_camera.copy()
        return self.mount_from_camera @ self.calibration.hand_eye_error

    @property
    def pose(self) -> NDArray[np.float64]:
        """``T_world_camera`` of shape (4, 4), OpenCV camera frame, at the current sim state."""
        self._world._check_open()
        return self.mount.world_from_mount() @ self.mount_from_camera

    def render(self) -> Frame:
        """Render RGB, metric depth and segmentation now (TinyRenderer), with camera noise.

        With a sensor model (``[cameras.sensor]``) the clean depth and colour go through
        :func:`probrob.sim.rgbd_sensor.degrade_rgbd` first (depth 0 = no return, also
        where nothing was hit), then through the ``[cameras.noise]`` model.

        Raises
        ------
        probrob.core.ClosedError
            The world was closed.
        """
        T = self.pose
        light = self._world.light
        view_gl = view_matrix_from_pose(T).T.ravel().tolist()
        _, _, rgba, zbuffer, seg = p.getCameraImage(
            self.width, self.height, viewMatrix=view_gl, projectionMatrix=self._projection_gl,
            lightDirection=list(light.direction), lightColor=list(light.color),
            lightDistance=light.distance, shadow=int(light.shadow),
            lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=light.specular, renderer=p.ER_TINY_RENDERER, flags=self._flags,
            physicsClientId=self._world.client)
        shape = (self.height, self.width)
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[..., :3])
        depth = depth_from_zbuffer(np.asarray(zbuffer, dtype=np.float32).reshape(shape),
                                   self.near, self.far)
        seg = np.asarray(seg, dtype=np.int32).reshape(shape)
        if self.spec.sensor is not None:
            clean = np.where(depth >= 0.999 * self.far, 0.0, depth)
            depth, rgb = degrade_rgbd(clean, rgb, self.K, self.spec.sensor, self._rng,
                                      calibration=self.calibration)
        rgb, depth = apply_noise(rgb, depth, self.spec.noise, self._rng)
        return Frame(rgb=rgb, depth=depth, seg=seg)

    def project(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """Pixel coordinates ``(u, v)`` of world points, shape (N, 2), from ``K`` and the pose.

        ``[u, v, 1]^T ~ K (R^T (p - t))``; points behind the camera give ``nan``.
        """
        pts = np.atleast_2d(np.asarray(points_world, dtype=float))
        if pts.shape[-1] != 3:
            raise ValueError(f"points_world: expected shape (N, 3), got {pts.shape}")
        cam = (invert_pose(self.pose) @ np.c_[pts, np.ones(len(pts))].T)[:3]
        uvw = self.K @ cam
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (uvw[:2] / uvw[2]).T
        uv[cam[2] <= 0] = np.nan
        return uv
