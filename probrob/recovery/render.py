"""Synthetic grey images of polyhedral models (z-buffer, flat shading) and image faults.

The recognition is tested on images drawn here from a known pose, and the fault indicators
on the same images with the paper's disturbances (Fig. 6) added: reflections (saturated
highlights), blur, low contrast, wrong exposure, noise, occluders.

Rendering: for every face the pixel rays ``r = K^-1 [u, v, 1]'`` (z = 1) meet the face plane
``n_c . X = d_c`` at depth ``z = d_c / (n_c . r)``; a pixel shows the face of least depth
among those whose projected polygon covers it (an exact z-buffer, right for non-convex
parts too). A face's grey value is Lambertian, ``g = albedo (ambient + (1 - ambient)
max(0, n_c . l))``. Images are drawn at ``supersample`` times the resolution and averaged
down (anti-aliased edges, sub-pixel accurate).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import check_camera_matrix, pixel_rays, project_from_pose
from probrob.recovery.camera import check_image_size, inside_polygon
from probrob.recovery.models import PolyhedralModel

__all__ = ["depth_buffer", "render_model", "add_reflection", "blur", "scale_contrast", "add_noise",
           "add_occluder", "DEFAULT_LIGHT"]

#: light direction in the camera frame (towards the light: up-left and back towards the camera)
DEFAULT_LIGHT = np.array([-0.4, -0.6, -1.0]) / np.linalg.norm([-0.4, -0.6, -1.0])


def depth_buffer(model: PolyhedralModel, T_camera_object: ArrayLike, K: ArrayLike,
                 image_size) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Per-pixel depth and face index of the model (``inf`` / -1 where no face is seen).

    Returns
    -------
    depth : ndarray of shape (height, width)
    face : ndarray of shape (height, width)
    """
    T = check_rigid(T_camera_object, "T_camera_object")
    K = check_camera_matrix(K)
    w, h = check_image_size(image_size)
    depth = np.full((h, w), np.inf)
    face = np.full((h, w), -1, dtype=np.int64)
    V = model.vertices
    n_c = model.normals @ T[:3, :3].T
    for k, loop in enumerate(model.faces):
        pts, z = project_from_pose(T, K, V[list(loop)])
        if np.any(z <= 1e-6):
            raise ValueError("T_camera_object: expected the model in front of the camera (z > 0)")
        x0, y0 = np.floor(pts.min(axis=0)).astype(int)
        x1, y1 = np.ceil(pts.max(axis=0)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1 + 1, w), min(y1 + 1, h)
        if x0 >= x1 or y0 >= y1:
            continue
        v, u = np.mgrid[y0:y1, x0:x1]
        u, v = u.ravel(), v.ravel()
        inside = inside_polygon(np.column_stack([u, v]).astype(np.float64), pts)
        u, v = u[inside] - x0, v[inside] - y0
        r = pixel_rays(K, np.column_stack([u + x0, v + y0]))                   # rays, z = 1
        d_c = n_c[k] @ (T[:3, :3] @ V[loop[0]] + T[:3, 3])
        with np.errstate(divide="ignore"):
            zk = d_c / (r @ n_c[k])                                             # z = d_c / (n_c . r)
        zk = np.where(zk > 0, zk, np.inf)
        cur = depth[v + y0, u + x0]
        better = zk < cur
        depth[v[better] + y0, u[better] + x0] = zk[better]
        face[v[better] + y0, u[better] + x0] = k
    return depth, face


def render_model(model: PolyhedralModel, T_camera_object: ArrayLike, K: ArrayLike, image_size, *,
                 light: ArrayLike = DEFAULT_LIGHT, albedo: float = 220.0, ambient: float = 0.25,
                 background: float = 40.0, supersample: int = 2) -> NDArray[np.uint8]:
    """A flat-shaded grey image of the model on a uniform background, shape (height, width)."""
    w, h = check_image_size(image_size)
    s = int(supersample)
    if s < 1:
        raise ValueError(f"supersample: expected an integer >= 1, got {supersample!r}")
    K = check_camera_matrix(K).copy()
    Ks = np.diag([s, s, 1.0]) @ K
    Ks[:2, 2] += (s - 1) / 2.0                    # pixel centres: u_s = s u + (s - 1) / 2
    _, face = depth_buffer(model, T_camera_object, Ks, (w * s, h * s))
    T = check_rigid(T_camera_object, "T_camera_object")
    l = np.asarray(light, float)
    l = l / np.linalg.norm(l)
    n_c = model.normals @ T[:3, :3].T
    grey = albedo * (ambient + (1 - ambient) * np.clip(n_c @ l, 0, None))     # max(0, n . l)
    img = np.where(face >= 0, np.append(grey, background)[face], background)
    img = cv2.resize(img.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def add_reflection(image: NDArray[np.uint8], centre, radius: float, *, level: float = 255.0) -> NDArray[np.uint8]:
    """A specular highlight: a saturated disc with a soft rim (Gaussian, sigma = radius / 3)."""
    h, w = image.shape[:2]
    v, u = np.mgrid[0:h, 0:w]
    r2 = (u - centre[0]) ** 2 + (v - centre[1]) ** 2
    a = np.clip(np.exp(-r2 / (2 * (radius / 3) ** 2)) * 2.0, 0, 1)          # flat top
    out = image.astype(np.float64) * (1 - a) + level * a
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def blur(image: NDArray[np.uint8], sigma: float) -> NDArray[np.uint8]:
    """Defocus as a Gaussian of ``sigma`` pixels (``sigma = 0``: unchanged)."""
    if sigma <= 0:
        return image.copy()
    return cv2.GaussianBlur(image, (0, 0), float(sigma))


def scale_contrast(image: NDArray[np.uint8], gain: float, offset: float = 0.0) -> NDArray[np.uint8]:
    """``g' = gain * (g - 128) + 128 + offset``, clipped: low contrast (gain < 1) or exposure."""
    out = gain * (image.astype(np.float64) - 128.0) + 128.0 + offset
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def add_noise(image: NDArray[np.uint8], std: float, rng: RNGLike) -> NDArray[np.uint8]:
    """Additive Gaussian noise of ``std`` grey levels (seeded)."""
    out = image.astype(np.float64) + as_generator(rng).normal(0.0, std, image.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def add_occluder(image: NDArray[np.uint8], rect, *, level: float = 90.0) -> NDArray[np.uint8]:
    """An untextured occluder covering ``rect = (x, y, width, height)`` pixels."""
    out = image.copy()
    x, y, rw, rh = (int(v) for v in rect)
    out[max(y, 0):max(y + rh, 0), max(x, 0):max(x + rw, 0)] = int(level)
    return out
