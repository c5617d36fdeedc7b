"""Crops around hypothesised object positions (PoseRBPF's ROIs), with OpenCV.

A translation particle ``t`` in a camera frame projects to ``(u, v) = pi(K t)``; the crop is
the square of side ``s = f * crop_size_m / t_z`` pixels about it, warped to the encoder's
fixed crop size, so that an object at any distance fills the crop as it does in the
codebook renders (rendered at distance ``T_0`` with the same ``crop_size_m``).

The appearance of an object off the optical axis differs from the on-axis render by the
rotation of the viewing ray, :func:`ray_rotation`; the filter folds it into the orientation
lookup (PoseRBPF's egocentric / allocentric correction).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.geometry.camera import project

__all__ = ["crop_boxes", "crop_at", "ray_rotation"]


def crop_boxes(K: NDArray[np.float64], points: ArrayLike, crop_size_m: float
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centres (n, 2) and sides (n,) in pixels: ``(u, v) = pi(K t)``, ``s = f crop_size_m / t_z``.

    Points at or behind the camera (``t_z <= 0``) get side 0.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    z = p[:, 2]
    ahead = z > 1e-6
    safe = np.where(ahead[:, None], p, np.array([0.0, 0.0, 1.0]))
    centers = project(K, safe)
    f = 0.5 * (K[0, 0] + K[1, 1])
    sides = np.where(ahead, f * crop_size_m / np.where(ahead, z, 1.0), 0.0)
    return centers, sides


def crop_at(image: ArrayLike, centers: ArrayLike, sides: ArrayLike,
            out_shape: tuple[int, int]) -> NDArray[np.float32]:
    """Square crops of ``image`` about ``centers`` with ``sides`` pixels, warped to ``out_shape``.

    Each crop is one ``cv2.warpAffine`` with the map ``x_img = c + (x_out - (w-1)/2) s / w``
    (bilinear, zero outside the image). A side of 0 gives an all-zero crop.

    Parameters
    ----------
    image : array_like of shape (H, W) or (H, W, 3), float in [0, 1]
    centers : array_like of shape (n, 2)
    sides : array_like of shape (n,)
    out_shape : (h, w)

    Returns
    -------
    ndarray of float32, shape (n, h, w) or (n, h, w, 3)
    """
    img = np.asarray(image, dtype=np.float32)
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(sides, dtype=np.float64).reshape(-1)
    h, w = int(out_shape[0]), int(out_shape[1])
    out = np.zeros((c.shape[0], h, w) + img.shape[2:], dtype=np.float32)
    for k in range(c.shape[0]):
        if not s[k] > 0:
            continue
        scale = s[k] / w                                     # input pixels per output pixel
        # x_img = scale * x_out + (c - scale (w - 1) / 2); inverse map for warpAffine
        M = np.array([[scale, 0.0, c[k, 0] - scale * (w - 1) / 2.0],
                      [0.0, scale, c[k, 1] - scale * (h - 1) / 2.0]])
        out[k] = cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0.0
                                ).reshape(out.shape[1:])
    return out


def ray_rotation(point: ArrayLike) -> NDArray[np.float64]:
    """The smallest rotation taking the optical axis ``e_z`` onto the ray of ``point``.

        R_ray = exp([theta n]x),  n = e_z x p / |e_z x p|,  cos theta = p_z / |p|

    An object at ``p`` with orientation ``R_co`` looks (to first order) like the on-axis
    render of ``R_ray' R_co``.
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    norm = np.linalg.norm(p)
    if not norm > 0:
        return np.eye(3)
    d = p / norm
    axis = np.array([-d[1], d[0], 0.0])                      # e_z x d
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.eye(3) if d[2] > 0 else np.diag([1.0, -1.0, -1.0])
    from scipy.spatial.transform import Rotation
    return Rotation.from_rotvec(axis / s * np.arctan2(s, d[2])).as_matrix()
