"""Internal camera calibration from K views of a circle grid (Blessing, Lanser, Zierl, sec. 2).

The paper's multiview calibration evaluates K images of a 2-D calibration table with N
circular marks and minimises the distances between the projected 3-D mark centres and the
2-D centres found in the images, estimating the K table poses on the way. OpenCV's
``calibrateCamera`` minimises the same reprojection error,

    e = sum_k sum_i || m_ki - pi(K, d; R_k, t_k; M_i) ||^2  -> min,

with ``pi`` the pinhole projection with radial (k1, k2, k3) and tangential (p1, p2)
distortion. The marks are found by ``findCirclesGrid`` (blob centres, ordered by the grid).

For tests and the simulated world the views are rendered here: a synthetic table image is
mapped into the camera by the exact inverse of the distorted projection (``cv2.remap``).
The hand-eye stage (the camera pose on the flange) is in :mod:`probrob.recovery.handeye`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import check_camera_matrix
from probrob.recovery.camera import check_image_size

__all__ = ["CircleGrid", "IntrinsicsResult", "IntrinsicsScore", "grid_image", "render_grid_view",
           "find_grid", "calibrate_intrinsics", "score_intrinsics", "check_distortion"]


@dataclass(frozen=True)
class CircleGrid:
    """A symmetric grid of dark circular marks on a white table (the calibration table).

    Mark (i, j) (column i, row j) has its centre at ``(i * spacing, j * spacing, 0)`` in the
    table frame (metres); ``findCirclesGrid`` returns the marks row by row in this order.
    """

    cols: int = 8
    rows: int = 6
    spacing: float = 0.03
    radius: float = 0.008
    margin: float = 0.03

    def __post_init__(self):
        if not (int(self.cols) == self.cols >= 3 and int(self.rows) == self.rows >= 3):
            raise ValueError(f"cols, rows: expected integers >= 3, got {self.cols}, {self.rows}")
        if not (0 < 2 * self.radius < self.spacing):
            raise ValueError(f"radius: expected 0 < 2 radius < spacing, got {self.radius}")
        if not self.margin >= self.radius:
            raise ValueError(f"margin: expected >= radius, got {self.margin}")

    @property
    def pattern_size(self) -> tuple[int, int]:
        """``(cols, rows)`` as OpenCV expects."""
        return (int(self.cols), int(self.rows))

    @property
    def object_points(self) -> NDArray[np.float64]:
        """Mark centres in the table frame, shape (cols * rows, 3), row-major."""
        j, i = np.mgrid[0:self.rows, 0:self.cols]
        return np.column_stack([i.ravel() * self.spacing, j.ravel() * self.spacing,
                                np.zeros(i.size)])


def grid_image(grid: CircleGrid, pixels_per_metre: float) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """The table as an image (white, black marks, anti-aliased) and the map table -> pixel.

    Returns
    -------
    image : ndarray of shape (h, w), uint8
    S : ndarray of shape (3, 3)
        ``[X, Y, 1]' = S [x_pix, y_pix, 1]'``, table metres from image pixels.
    """
    ppm = float(pixels_per_metre)
    w = int(np.ceil(((grid.cols - 1) * grid.spacing + 2 * grid.margin) * ppm))
    h = int(np.ceil(((grid.rows - 1) * grid.spacing + 2 * grid.margin) * ppm))
    img = np.full((h, w), 255, np.uint8)
    shift = 4                                           # sub-pixel centres (1/16 px)
    for X, Y, _ in grid.object_points:
        c = (int(round((X + grid.margin) * ppm * 16)), int(round((Y + grid.margin) * ppm * 16)))
        cv2.circle(img, c, int(round(grid.radius * ppm * 16)), 0, -1, cv2.LINE_AA, shift)
    S = np.array([[1 / ppm, 0, -grid.margin],          # OpenCV: pixel x has its centre at x
                  [0, 1 / ppm, -grid.margin],
                  [0, 0, 1]])
    return img, S


def check_distortion(dist: ArrayLike | None, name: str = "dist") -> NDArray[np.float64]:
    """Distortion ``(k1, k2, p1, p2, k3)`` as float array of shape (5,); ``None`` is zero."""
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
    if d.shape == (4,):
        d = np.append(d, 0.0)
    if d.shape != (5,) or not np.all(np.isfinite(d)):
        raise ValueError(f"{name}: expected 4 or 5 finite coefficients (k1, k2, p1, p2[, k3]), "
                         f"got shape {np.shape(dist)}")
    return d


def render_grid_view(grid: CircleGrid, T_camera_table: ArrayLike, K: ArrayLike, dist: ArrayLike | None,
                     image_size, *, noise_std: float = 0.0, background: int = 90,
                     rng: RNGLike = None) -> NDArray[np.uint8]:
    """A synthetic distorted view of the table, with optional Gaussian pixel noise.

    Each image pixel m_d is undistorted to the normalised ray ``(x, y, 1)``
    (``cv2.undistortPoints``), which meets the table plane at
    ``[X, Y, 1]' ~ H^-1 [x, y, 1]'`` with ``H = [r1 r2 t]``; the table image is sampled
    there through ``S^-1`` (``cv2.remap``). Exact for any distortion, no holes.

    Parameters
    ----------
    grid : CircleGrid
    T_camera_table : array_like of shape (4, 4)
        Table pose in the camera frame (table in front of the camera).
    K : array_like of shape (3, 3)
    dist : array_like of shape (5,) or None
        ``(k1, k2, p1, p2, k3)``.
    image_size : (width, height)
    noise_std : float
        Standard deviation of the additive noise in grey levels (needs ``rng``).
    background : int
        Grey level outside the table.
    rng : int, SeedSequence or Generator, optional

    Returns
    -------
    ndarray of shape (height, width), uint8
    """
    T = check_rigid(T_camera_table, "T_camera_table")
    K = check_camera_matrix(K)
    d = check_distortion(dist)
    w, h = check_image_size(image_size)
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std: expected a finite number >= 0, got {noise_std!r}")
    pts = grid.object_points
    z = pts @ T[2, :3] + T[2, 3]
    if np.any(z <= 1e-3):
        raise ValueError("T_camera_table: expected the table in front of the camera (z > 0)")
    ppm = 2.0 * K[0, 0] / z.min()                       # about twice the view's resolution
    img, S = grid_image(grid, ppm)
    img = cv2.GaussianBlur(img, (0, 0), 1.0)            # ~half a view pixel: no aliasing
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    m = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    xy = cv2.undistortPoints(m, K, d).reshape(-1, 2)    # normalised undistorted rays
    H = np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]])  # [r1 r2 t]
    M = np.linalg.inv(S) @ np.linalg.inv(H)             # ray -> table image pixel
    q = np.column_stack([xy, np.ones(len(xy))]) @ M.T
    q = q[:, :2] / q[:, 2:3]
    map_x = q[:, 0].reshape(h, w).astype(np.float32)
    map_y = q[:, 1].reshape(h, w).astype(np.float32)
    out = cv2.remap(img, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=int(background)).astype(np.float64)
    if noise_std > 0:
        out += as_generator(rng).normal(0.0, noise_std, out.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def find_grid(image: ArrayLike, grid: CircleGrid) -> NDArray[np.float64] | None:
    """Mark centres in an image, shape (cols * rows, 2) in table order, or ``None``.

    A bad image (not 2-D/3-D, not finite, empty) raises ``ValueError``; an image in which
    the grid is not found returns ``None`` (a fault, not an error).
    """
    a = np.asarray(image)
    if a.ndim not in (2, 3) or a.size == 0:
        raise ValueError(f"image: expected a grey or colour image, got shape {a.shape}")
    if a.dtype != np.uint8:
        if not np.all(np.isfinite(a)):
            raise ValueError("image: expected finite values, got NaN or inf")
        a = np.clip(a, 0, 255).astype(np.uint8)
    if a.ndim == 3:
        a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
    found, centres = cv2.findCirclesGrid(a, grid.pattern_size, flags=cv2.CALIB_CB_SYMMETRIC_GRID)
    if not found or centres is None or len(centres) != grid.cols * grid.rows:
        return None
    return centres.reshape(-1, 2).astype(np.float64)


@dataclass(frozen=True)
class IntrinsicsResult:
    """Internal camera parameters estimated from K views.

    Attributes
    ----------
    K : ndarray of shape (3, 3)
    dist : ndarray of shape (5,)
        ``(k1, k2, p1, p2, k3)``.
    rms_px : float
        RMS reprojection error over all marks of all used views (pixels).
    T_camera_table : ndarray of shape (n_used, 4, 4)
        The table pose of every used view (the external parameters estimated on the way).
    used_views : tuple of int
        Indices of the views in which the grid was found.
    """

    K: NDArray[np.float64]
    dist: NDArray[np.float64]
    rms_px: float
    T_camera_table: NDArray[np.float64]
    used_views: tuple[int, ...]


def calibrate_intrinsics(images, grid: CircleGrid, *, fix_k3: bool = True,
                         zero_tangential: bool = False, min_views: int = 3) -> IntrinsicsResult:
    """Multiview calibration: ``findCirclesGrid`` in every view, then ``calibrateCamera``.

    Parameters
    ----------
    images : sequence of ndarray of shape (h, w)
        All of the same size.
    grid : CircleGrid
    fix_k3, zero_tangential : bool
        Keep k3 (and p1, p2) at zero: with few views they are poorly determined.
    min_views : int
        Fewest views with a detected grid (at least 3).

    Returns
    -------
    IntrinsicsResult

    Raises
    ------
    ValueError
        If the images differ in size or the grid is found in fewer than ``min_views`` views.
    """
    images = list(images)
    if not images:
        raise ValueError("images: expected at least one image")
    shapes = {np.shape(im)[:2] for im in images}
    if len(shapes) != 1:
        raise ValueError(f"images: expected images of one size, got sizes {sorted(shapes)}")
    h, w = shapes.pop()
    image_points, used = [], []
    for k, im in enumerate(images):
        c = find_grid(im, grid)
        if c is not None:
            image_points.append(c.reshape(-1, 1, 2).astype(np.float32))
            used.append(k)
    if len(used) < max(3, int(min_views)):
        raise ValueError(f"images: the grid was found in {len(used)} of {len(images)} views, "
                         f"expected at least {max(3, int(min_views))}")
    obj = grid.object_points.astype(np.float32).reshape(-1, 1, 3)
    flags = (cv2.CALIB_FIX_K3 if fix_k3 else 0) | (cv2.CALIB_ZERO_TANGENT_DIST if zero_tangential else 0)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera([obj] * len(used), image_points, (w, h),
                                                     None, None, flags=flags)
    T = np.stack([make_transform(cv2.Rodrigues(r)[0], np.ravel(t)) for r, t in zip(rvecs, tvecs)])
    return IntrinsicsResult(K=np.asarray(K, float), dist=check_distortion(dist), rms_px=float(rms),
                            T_camera_table=T, used_views=tuple(used))


@dataclass(frozen=True)
class IntrinsicsScore:
    """Errors of estimated internal parameters against the true ones.

    Attributes
    ----------
    focal_error_px : float
        max(|fx - fx*|, |fy - fy*|).
    principal_point_error_px : float
        |(cx, cy) - (cx*, cy*)|.
    distortion_error : ndarray of shape (5,)
        Estimated minus true ``(k1, k2, p1, p2, k3)``.
    mapping_error_px : float
        RMS over a 16 x 12 grid of pixels of the distance between where the true and the
        estimated models image the same ray (the error that matters downstream).
    max_mapping_error_px : float
    """

    focal_error_px: float
    principal_point_error_px: float
    distortion_error: NDArray[np.float64]
    mapping_error_px: float
    max_mapping_error_px: float


def score_intrinsics(K_est: ArrayLike, dist_est: ArrayLike | None, K_true: ArrayLike,
                     dist_true: ArrayLike | None, image_size) -> IntrinsicsScore:
    """Compare estimated and true internal parameters (see :class:`IntrinsicsScore`).

    The mapping error takes the ray of pixel m under the true model,
    ``r = undistort_true(m)``, and images it with the estimated model,
    ``m' = pi_est(r)``; it reports RMS and max of ``|m' - m|`` over the image.
    """
    Ke, Kt = check_camera_matrix(K_est, "K_est"), check_camera_matrix(K_true, "K_true")
    de, dt = check_distortion(dist_est, "dist_est"), check_distortion(dist_true, "dist_true")
    w, h = check_image_size(image_size)
    u, v = np.meshgrid(np.linspace(0, w - 1, 16), np.linspace(0, h - 1, 12))
    m = np.stack([u.ravel(), v.ravel()], axis=1)
    rays = cv2.undistortPoints(m.reshape(-1, 1, 2), Kt, dt).reshape(-1, 2)
    P = np.column_stack([rays, np.ones(len(rays))])
    m2, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), Ke, de)
    err = np.linalg.norm(m2.reshape(-1, 2) - m, axis=1)
    return IntrinsicsScore(
        focal_error_px=float(max(abs(Ke[0, 0] - Kt[0, 0]), abs(Ke[1, 1] - Kt[1, 1]))),
        principal_point_error_px=float(np.hypot(Ke[0, 2] - Kt[0, 2], Ke[1, 2] - Kt[1, 2])),
        distortion_error=de - dt,
        mapping_error_px=float(np.sqrt(np.mean(err ** 2))),
        max_mapping_error_px=float(err.max()))
