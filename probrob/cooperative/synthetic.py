"""Synthetic RGB-D views of a room of boxes, ray-cast analytically in numpy.

A scene is a room (the inside of a box: floor, ceiling, four walls) and solid boxes, each
with a pose in the world. Every face carries a blocky random colour texture (cells of
``cell`` metres), which gives ORB corners. Depth is exact (z along the optical axis of an
OpenCV camera: z forward, x right, y down), so tests can hold ICP to sub-millimetre
accuracy; :func:`add_depth_noise` and :func:`punch_holes` make it Kinect-like.

This module is for tests, the benchmark and teaching; the PyBullet scenes of
:mod:`probrob.sim` are the simulated worlds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.cooperative.kernels import kinect_depth_std
from probrob.core.se3 import check_rigid, invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import pixel_rays

__all__ = ["Box", "BoxScene", "RGBDView", "default_room", "TEAM_CAMERAS", "intrinsics", "look_at",
           "render", "add_depth_noise", "punch_holes"]


@dataclass(frozen=True, eq=False)
class Box:
    """An oriented box: ``T_world_box`` (4, 4), ``half_extents`` (3,); ``inside`` for the room."""

    T_world_box: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    inside: bool = False


@dataclass(frozen=True, eq=False)
class BoxScene:
    """Boxes and the seed of their textures."""

    boxes: tuple[Box, ...]
    texture_seed: int = 0
    cell: float = 0.12


@dataclass(frozen=True, eq=False)
class RGBDView:
    """One rendered view: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float64 (0 = no hit),
    ``face`` (H, W) int (face id, -1 = none), ``T_world_camera`` (4, 4), ``K`` (3, 3)."""

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float64]
    face: NDArray[np.int64]
    T_world_camera: NDArray[np.float64]
    K: NDArray[np.float64]


def default_room(texture_seed: int = 0) -> BoxScene:
    """A 6 m x 5 m x 3 m room (floor at z = 0) with a crate, a rotated cabinet and a block."""
    rot = make_transform(np.array([[np.cos(0.5), -np.sin(0.5), 0], [np.sin(0.5), np.cos(0.5), 0],
                                   [0, 0, 1.0]]), [1.2, -0.8, 0.6])
    return BoxScene((
        Box(make_transform(None, [0.0, 0.0, 1.5]), np.array([3.0, 2.5, 1.5]), inside=True),
        Box(make_transform(None, [2.0, 0.6, 0.35]), np.array([0.35, 0.45, 0.35])),
        Box(rot, np.array([0.25, 0.4, 0.6])),
        Box(make_transform(None, [2.4, -1.6, 0.2]), np.array([0.3, 0.3, 0.2])),
    ), texture_seed=texture_seed)


# (eye, target) of five robots' cameras in default_room(): 0-3 share views, 4 looks away
TEAM_CAMERAS = (((-1.5, -0.5, 1.3), (2.0, 0.2, 0.6)), ((-1.0, -1.6, 1.1), (1.8, 0.0, 0.5)),
                ((-0.5, 1.2, 1.2), (2.0, -0.5, 0.5)), ((0.0, -2.0, 1.0), (2.2, 0.0, 0.6)),
                ((0.0, 0.0, 1.2), (-3.0, 1.5, 1.0)))


def intrinsics(width: int = 320, height: int = 240, hfov_deg: float = 58.0) -> NDArray[np.float64]:
    """Pinhole K for a ``width`` x ``height`` image with horizontal field of view ``hfov_deg``
    (Kinect: 58 degrees); square pixels, principal point at the centre."""
    f = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)
            ) -> NDArray[np.float64]:
    """``T_world_camera`` (4, 4) of an OpenCV camera at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    if not np.linalg.norm(z) > 0:
        raise ValueError("eye/target: expected distinct points")
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if not np.linalg.norm(x) > 1e-9:
        raise ValueError("up: expected a direction not parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)                                    # down in the image
    return make_transform(np.stack([x, y, z], axis=1), eye)


def _textures(scene: BoxScene) -> NDArray[np.uint8]:
    rng = np.random.default_rng(scene.texture_seed)
    return rng.integers(0, 256, size=(len(scene.boxes) * 6, 97, 97, 3), dtype=np.uint8)


def render(scene: BoxScene, T_world_camera: ArrayLike, K: ArrayLike, width: int = 320,
           height: int = 240) -> RGBDView:
    """Ray-cast the scene for one camera (nearest hit per pixel centre).

    For each box, in its own frame, the slab test gives t_near = max_k min(t1_k, t2_k) and
    t_far = min_k max(t1_k, t2_k) with t{1,2}_k = (-/+ h_k - o_k) / d_k; a solid box is hit
    at t_near > 0, the room from inside at t_far. Rays are d = K^-1 (u, v, 1), so t is depth.
    """
    T_wc = check_rigid(T_world_camera, "T_world_camera")
    v, u = np.indices((height, width), dtype=np.float64)
    rays_c = pixel_rays(K, np.stack([u, v], axis=-1).reshape(-1, 2))    # K^-1 (u, v, 1)
    best_t = np.full(len(rays_c), np.inf)
    face = np.full(len(rays_c), -1, dtype=np.int64)
    hit_local = np.zeros((len(rays_c), 3))
    for b, box in enumerate(scene.boxes):
        T_bc = invert(box.T_world_box) @ T_wc
        o = T_bc[:3, 3]
        d = rays_c @ T_bc[:3, :3].T
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-box.half_extents - o) / d
            t2 = (box.half_extents - o) / d
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
        if box.inside:
            t, axis = hi.min(axis=1), hi.argmin(axis=1)
            hit = np.isfinite(t) & (t > 0)
        else:
            t, axis = lo.max(axis=1), lo.argmax(axis=1)
            hit = (t > 0) & (t <= hi.min(axis=1))
        closer = hit & (t < best_t)
        best_t[closer] = t[closer]
        x = o + t[closer, None] * d[closer]
        sign = (x[np.arange(len(x)), axis[closer]] > 0).astype(np.int64)
        face[closer] = 6 * b + 2 * axis[closer] + sign
        hit_local[closer] = x
    depth = np.where(face >= 0, best_t, 0.0).reshape(height, width)
    rgb = _shade(scene, face, hit_local).reshape(height, width, 3)
    return RGBDView(rgb, depth, face.reshape(height, width), T_wc.copy(), np.asarray(K, float))


def _shade(scene: BoxScene, face: NDArray, x: NDArray) -> NDArray[np.uint8]:
    """Blocky texture: colour of cell (floor(a / cell), floor(b / cell)) of the face plane."""
    tex = _textures(scene)
    out = np.zeros((len(face), 3), dtype=np.uint8)
    ok = face >= 0
    axis = (face[ok] % 6) // 2
    coords = np.stack([x[ok][np.arange(ok.sum()), (axis + 1) % 3],
                       x[ok][np.arange(ok.sum()), (axis + 2) % 3]], axis=1)
    cells = np.floor(coords / scene.cell).astype(np.int64) % tex.shape[1]
    out[ok] = tex[face[ok], cells[:, 0], cells[:, 1]]
    return out


def add_depth_noise(depth: ArrayLike, rng: RNGLike = None, scale: float = 1.0
                    ) -> NDArray[np.float64]:
    """Depth plus Kinect-like axial noise  Z' = Z + scale * sigma_z(Z) e,  e ~ N(0, 1).

    Holes (0 or NaN) stay holes. See :func:`~probrob.cooperative.kernels.kinect_depth_std`.
    """
    Z = np.array(depth, dtype=np.float64)
    gen = as_generator(rng)
    e = gen.standard_normal(Z.shape)
    ok = np.isfinite(Z) & (Z > 0)
    Z[ok] += scale * kinect_depth_std(Z[ok]) * e[ok]
    return Z


def punch_holes(depth: ArrayLike, rng: RNGLike = None, fraction: float = 0.05,
                value: float = 0.0) -> NDArray[np.float64]:
    """Set a random ``fraction`` of the pixels to ``value`` (0 or NaN: missing depth)."""
    if not 0 <= fraction <= 1:
        raise ValueError(f"fraction: expected a value in [0, 1], got {fraction}")
    Z = np.array(depth, dtype=np.float64)
    Z[as_generator(rng).random(Z.shape) < fraction] = value
    return Z
