"""Image-size, camera-placement and polygon helpers of the recovery modules (numpy only).

The pinhole model itself (the check of K, projection, pixel rays) is
:mod:`probrob.geometry.camera`; the recognition works on undistorted images, the
calibration of :mod:`probrob.recovery.calibration` removes the lens distortion first.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_image_size", "look_at", "inside_polygon"]


def check_image_size(image_size, name: str = "image_size") -> tuple[int, int]:
    """``(width, height)`` as two ints of at least 16 px, or ``ValueError``."""
    try:
        w, h = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (width, height), got {image_size!r}") from None
    if w < 16 or h < 16:
        raise ValueError(f"{name}: expected (width, height) of at least 16 px, got {image_size!r}")
    return w, h


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> NDArray[np.float64]:
    """Camera pose ``T_world_camera`` at ``eye`` with its optical axis (+z) towards ``target``.

    The camera x axis is ``z x up`` normalised (image right), y completes a right-handed
    frame (image down). If ``up`` is parallel to the optical axis another axis is used.

    Returns
    -------
    ndarray of shape (4, 4)
    """
    eye = np.asarray(eye, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - eye
    if not (np.all(np.isfinite(z)) and np.linalg.norm(z) > 1e-12):
        raise ValueError("target: expected a finite point different from eye")
    z /= np.linalg.norm(z)
    up = np.asarray(up, dtype=np.float64)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:                       # looking along up: pick another axis
        x = np.cross(z, np.eye(3)[int(np.argmin(np.abs(z)))])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


def inside_polygon(q: NDArray[np.float64], poly: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Crossing-number test of points q (n, 2) against a polygon (m, 2).

    The half-open rule ``(a_y > q_y) != (b_y > q_y)`` gives every pixel centre on an edge
    shared by two faces to exactly one of them: no gaps, no doubles.
    """
    a, b = poly, np.roll(poly, -1, axis=0)
    crosses = (a[None, :, 1] > q[:, None, 1]) != (b[None, :, 1] > q[:, None, 1])
    dy = np.where(b[:, 1] == a[:, 1], 1.0, b[:, 1] - a[:, 1])
    xc = a[None, :, 0] + (q[:, None, 1] - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / dy
    return np.count_nonzero(crosses & (q[:, None, 0] < xc), axis=1) % 2 == 1
