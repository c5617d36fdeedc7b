"""One RGB-D frame (the SLAM front end's input) and back-projection of pixels with depth.

Camera frame: OpenCV's (x right, y down, z forward); depth is metric distance along z
(metres), the pinhole model

    z [u, v, 1]' = K [x, y, z]'    <=>    x = (u - c_x) z / f_x,  y = (v - c_y) z / f_y
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.geometry.camera import check_camera_matrix, pixel_rays

__all__ = ["RGBDFrame", "backproject", "depth_at"]


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """An RGB-D image pair and its camera matrix.

    Parameters
    ----------
    rgb : ndarray of shape (h, w, 3), uint8
        Colour image (RGB order, as rendered).
    depth : ndarray of shape (h, w), float
        Depth along the optical axis (m); 0, NaN or inf where there is none.
    K : ndarray of shape (3, 3)
        Camera matrix (no distortion).
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.floating]
    K: NDArray[np.float64]

    def __post_init__(self):
        rgb, depth = np.asarray(self.rgb), np.asarray(self.depth)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb: expected an (h, w, 3) uint8 image, got shape {rgb.shape} "
                             f"and dtype {rgb.dtype}")
        if depth.shape != rgb.shape[:2] or not np.issubdtype(depth.dtype, np.floating):
            raise ValueError(f"depth: expected a float image of shape {rgb.shape[:2]}, got shape "
                             f"{depth.shape} and dtype {depth.dtype}")
        object.__setattr__(self, "K", check_camera_matrix(self.K))

    @property
    def gray(self) -> NDArray[np.uint8]:
        """The grey image, shape (h, w), uint8."""
        return cv2.cvtColor(np.ascontiguousarray(self.rgb), cv2.COLOR_RGB2GRAY)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width)."""
        return self.rgb.shape[:2]


def depth_at(depth: ArrayLike, uv: ArrayLike, *, min_depth: float = 0.1, max_depth: float = 4.0,
             max_step: float = 0.02) -> NDArray[np.float64]:
    """Depth at pixels ``uv`` (nearest pixel), NaN where it is missing or unreliable.

    A depth is kept when it lies in ``[min_depth, max_depth]`` and its 3 x 3 neighbourhood
    spans less than ``max_step`` (m): at an object's silhouette the depth jumps and a
    keypoint there may belong to either surface.

    Parameters
    ----------
    depth : array_like of shape (h, w)
    uv : array_like of shape (n, 2)
        Pixel coordinates (u = column, v = row).

    Returns
    -------
    ndarray of shape (n,)
    """
    d = np.asarray(depth, dtype=np.float32)
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    h, w = d.shape
    col = np.clip(np.rint(uv[:, 0]).astype(int), 0, w - 1)
    row = np.clip(np.rint(uv[:, 1]).astype(int), 0, h - 1)
    z = d[row, col].astype(np.float64)
    lo = np.full(len(z), np.inf)
    hi = np.full(len(z), -np.inf)
    for dr in (-1, 0, 1):                                # 3 x 3 range at the keypoints only
        for dc in (-1, 0, 1):
            zz = d[np.clip(row + dr, 0, h - 1), np.clip(col + dc, 0, w - 1)]
            lo, hi = np.minimum(lo, zz), np.maximum(hi, zz)
    ok = np.isfinite(z) & (z >= min_depth) & (z <= max_depth) & (hi - lo < max_step)
    return np.where(ok, z, np.nan)


def backproject(uv: ArrayLike, z: ArrayLike, K: ArrayLike) -> NDArray[np.float64]:
    """Camera-frame points of pixels ``uv`` at depths ``z``: [x, y, z]' = z K^-1 [u, v, 1]'

    Parameters
    ----------
    uv : array_like of shape (n, 2)
    z : array_like of shape (n,)
    K : array_like of shape (3, 3)

    Returns
    -------
    ndarray of shape (n, 3)
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    return pixel_rays(K, uv) * z[:, None]                                 # z K^-1 [u, v, 1]'
