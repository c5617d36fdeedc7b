"""The pinhole camera the lectures share: one intrinsics check, projection and pixel rays.

A point ``p = (x, y, z)`` in the camera frame (OpenCV's: x right, y down, z forward) is
imaged at

    z [u, v, 1]' = K p,    K = [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]]

and the pixel ``(u, v)`` lies on the ray ``K^-1 [u, v, 1]'`` (z = 1). There is no lens
distortion here: images are undistorted first, or rendered without it.

K has **zero skew**. OpenCV's camera model (``calibrateCamera``, ``solvePnP``,
``projectPoints``, the ArUco and ChArUco detectors) has no skew term and ignores ``K[0, 1]``,
and the lectures' back-projections ``x = (u - c_x) z / f_x`` assume none, so a skewed K would
be used one way in one place and another way in the next; no camera that probrob renders or
calibrates has one.

References
----------
R. Hartley, A. Zisserman, *Multiple View Geometry in Computer Vision*, 2nd ed., sec. 6.1
(the finite projective camera and its calibration matrix K).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_camera_matrix", "check_image_size", "check_not_transposed", "intrinsics_parts",
           "project", "project_from_pose", "pixel_rays", "PRINCIPAL_POINT_TOLERANCE"]

#: How far from the image centre, as a fraction of the image's width and height, the
#: principal point of its camera matrix may lie (:func:`check_image_size`). Calibrations put
#: it within a few per cent of the centre; an image of another camera, or one turned by 90
#: degrees (height and width swapped: for a 4:3 image a shift of 12.5 % and 17 %), lands
#: farther.
PRINCIPAL_POINT_TOLERANCE = 0.1

def check_camera_matrix(K: ArrayLike, name: str = "K") -> NDArray[np.float64]:
    """K as a float64 array ``[[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]]``, f_x, f_y > 0.

    Parameters
    ----------
    K : array_like of shape (3, 3)
    name : str
        The argument's name in the error message.

    Returns
    -------
    ndarray of shape (3, 3), float64
        ``K`` itself when it already is a float64 array (no copy).

    Raises
    ------
    ValueError
        Naming ``name``: K missing, not a finite 3x3 matrix, skewed, a last row other than
        (0, 0, 1), or a focal length <= 0.
    """
    if K is None:
        raise ValueError(f"{name}: missing (expected a 3x3 camera matrix)")
    try:
        a = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a 3x3 camera matrix of numbers, got {K!r}") from None
    if a.shape != (3, 3):
        raise ValueError(f"{name}: expected a finite 3x3 camera matrix, got shape {a.shape}")
    rows = a.tolist()                    # plain floats: a few comparisons, in about 1 us
    (fx, skew, _), (below, fy, _), last = rows
    if not all(math.isfinite(v) for row in rows for v in row):
        raise ValueError(f"{name}: expected a finite 3x3 camera matrix, got {rows}")
    if not (fx > 0 and fy > 0 and skew == 0 and below == 0 and last == [0.0, 0.0, 1.0]):
        raise ValueError(f"{name}: expected [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]] with "
                         f"f_x, f_y > 0, got {rows}")
    return a


def _centred(height: int, width: int, cx: float, cy: float) -> bool:
    """Whether ``(cx, cy)`` is the centre of a ``height x width`` image, up to
    :data:`PRINCIPAL_POINT_TOLERANCE` of its size."""
    tol = PRINCIPAL_POINT_TOLERANCE
    return abs(cx - (width - 1) / 2) <= tol * width and abs(cy - (height - 1) / 2) <= tol * height


def _size_error(shape: tuple[int, ...], cx: float, cy: float, name: str, K_name: str,
                turned: bool) -> ValueError:
    expected = (round(2 * cy + 1), round(2 * cx + 1))
    return ValueError(f"{name}: expected an image of about {expected[0]} x {expected[1]} pixels "
                      f"(H x W), whose centre is {K_name}'s principal point ({cx:g}, {cy:g}), got "
                      f"shape {tuple(shape)}"
                      + (" (transposed: height and width swapped?)" if turned else ""))


def check_image_size(shape: tuple[int, ...], K: ArrayLike, name: str = "image",
                     K_name: str = "K") -> None:
    """``ValueError`` unless an image of ``shape`` (H, W, ...) is one of the camera of ``K``:
    the camera's principal point ``(c_x, c_y)`` must lie within
    :data:`PRINCIPAL_POINT_TOLERANCE` of the image's size from its centre
    ``((W - 1) / 2, (H - 1) / 2)``. The message names ``name`` and the size the calibration
    implies, about ``(2 c_y + 1, 2 c_x + 1)``, and says so when height and width are swapped.
    """
    _, _, cx, cy = intrinsics_parts(K, K_name)
    height, width = int(shape[0]), int(shape[1])
    if not _centred(height, width, cx, cy):
        raise _size_error(shape, cx, cy, name, K_name, _centred(width, height, cx, cy))


def check_not_transposed(shape: tuple[int, ...], K: ArrayLike, name: str = "image",
                         K_name: str = "K") -> None:
    """``ValueError`` for an image of ``shape`` (H, W, ...) that is the camera's turned by 90
    degrees: ``K``'s principal point is not its centre but that of the ``W x H`` image (as
    :func:`check_image_size` decides). Any other size passes: for a camera whose principal
    point may lie anywhere (a crop of a larger image), only a swap can be told."""
    _, _, cx, cy = intrinsics_parts(K, K_name)
    height, width = int(shape[0]), int(shape[1])
    if not _centred(height, width, cx, cy) and _centred(width, height, cx, cy):
        raise _size_error(shape, cx, cy, name, K_name, True)


def intrinsics_parts(K: ArrayLike, name: str = "K") -> tuple[float, float, float, float]:
    """``(f_x, f_y, c_x, c_y)`` of a camera matrix checked by :func:`check_camera_matrix`."""
    a = check_camera_matrix(K, name)
    return float(a[0, 0]), float(a[1, 1]), float(a[0, 2]), float(a[1, 2])


def _points(points: ArrayLike, name: str) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim not in (1, 2) or p.shape[-1] != 3:
        raise ValueError(f"{name}: expected a point (3,) or points of shape (n, 3), got shape {p.shape}")
    return p.reshape(-1, 3)


def project(K: ArrayLike, points_camera: ArrayLike) -> NDArray[np.float64]:
    """Pixels of camera-frame points: ``[u, v] = (K p)_{1,2} / z``.

    Parameters
    ----------
    K : array_like of shape (3, 3)
    points_camera : array_like of shape (n, 3) or (3,)

    Returns
    -------
    ndarray of shape (n, 2)
        Meaningless for points with z <= 0 (inf or NaN at z = 0, without a warning): callers
        keep the points in front of the camera.

    Examples
    --------
    >>> K = [[100.0, 0.0, 32.0], [0.0, 100.0, 24.0], [0.0, 0.0, 1.0]]
    >>> project(K, [[0.1, -0.2, 2.0]]).tolist()
    [[37.0, 14.0]]
    """
    K = check_camera_matrix(K)
    uvw = _points(points_camera, "points_camera") @ K.T                  # K p
    with np.errstate(divide="ignore", invalid="ignore"):
        return uvw[:, :2] / uvw[:, 2:3]                                  # / z


def project_from_pose(T_camera_points: ArrayLike, K: ArrayLike, points: ArrayLike
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixels and depths of points given in another frame: ``p = R P + t``, then :func:`project`.

    Parameters
    ----------
    T_camera_points : array_like of shape (4, 4)
        ``[[R, t], [0, 1]]``: the points' frame in the camera frame (``T_camera_object``,
        ``T_camera_world``).
    K : array_like of shape (3, 3)
    points : array_like of shape (n, 3)

    Returns
    -------
    pixels : ndarray of shape (n, 2)
    depth : ndarray of shape (n,)
        z in the camera frame (pixels of points with z <= 0 are meaningless).
    """
    T = np.asarray(T_camera_points, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"T_camera_points: expected a 4x4 pose, got shape {T.shape}")
    p = _points(points, "points") @ T[:3, :3].T + T[:3, 3]              # R P + t
    return project(K, p), p[:, 2]


def pixel_rays(K: ArrayLike, uv: ArrayLike) -> NDArray[np.float64]:
    """Rays ``K^-1 [u, v, 1]'`` of pixels (z = 1 up to rounding): back-projection at unit depth.

    Parameters
    ----------
    K : array_like of shape (3, 3)
    uv : array_like of shape (..., 2)
        Pixel coordinates, u the column and v the row.

    Returns
    -------
    ndarray of shape (..., 3)
        The camera-frame point at depth z of pixel (u, v) is ``z * ray``.
    """
    K = check_camera_matrix(K)
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim < 1 or uv.shape[-1] != 2:
        raise ValueError(f"uv: expected pixel coordinates of shape (..., 2), got shape {uv.shape}")
    homogeneous = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)   # [u, v, 1]
    return homogeneous @ np.linalg.inv(K).T                                     # K^-1 [u, v, 1]'
