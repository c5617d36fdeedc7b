"""Camera pose from 3-D points and their pixels: PnP-RANSAC (``cv2.solvePnPRansac``) then
Levenberg-Marquardt refinement on the inliers (``cv2.solvePnPRefineLM``).

PnP estimates T_camera_world minimising the reprojection error

    sum_i || u_i - pi(K (R X_i + t)) ||^2   over the RANSAC inliers,

pi([x, y, z]) = [x / z, y / z]; the result is returned as T_world_camera (the SLAM map's
convention, :mod:`probrob.arm.frames`).

References
----------
M. A. Fischler, R. C. Bolles, "Random sample consensus", Comm. ACM 24(6), 1981;
V. Lepetit, F. Moreno-Noguer, P. Fua, "EPnP: an accurate O(n) solution to the PnP
problem", IJCV 81(2), 2009.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import exp_se3, invert
from probrob.geometry.camera import project_from_pose

__all__ = ["PnPResult", "pnp_ransac", "refine_pose_rgbd"]


@dataclass(frozen=True, eq=False)
class PnPResult:
    """A PnP solution.

    Attributes
    ----------
    T_world_camera : ndarray of shape (4, 4)
    inliers : ndarray of shape (n_inliers,), int
        Indices into the correspondences given.
    reprojection_rms_px : float
        RMS reprojection error of the inliers after refinement.
    """

    T_world_camera: NDArray[np.float64]
    inliers: NDArray[np.int64]
    reprojection_rms_px: float

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.size)


def _to_T(rvec, tvec) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = np.asarray(tvec, dtype=np.float64).ravel()
    return T


def pnp_ransac(points_world: ArrayLike, uv: ArrayLike, K: ArrayLike, *,
               T_world_camera_guess: ArrayLike | None = None, reprojection_px: float = 3.0,
               iterations: int = 100, confidence: float = 0.99,
               min_inliers: int = 15) -> PnPResult | None:
    """T_world_camera from 3-D/2-D correspondences, or None (too few points or inliers).

    Parameters
    ----------
    points_world : array_like of shape (n, 3)
    uv : array_like of shape (n, 2)
    K : array_like of shape (3, 3)
    T_world_camera_guess : array_like of shape (4, 4), optional
        Starting pose for RANSAC's model refinement (``useExtrinsicGuess``).
    reprojection_px : float
        RANSAC inlier threshold (pixels).
    min_inliers : int
        Fewer inliers give None.

    Returns
    -------
    PnPResult or None
    """
    X = np.ascontiguousarray(np.asarray(points_world, dtype=np.float64).reshape(-1, 3))
    x = np.ascontiguousarray(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
    if len(X) != len(x):
        raise ValueError(f"uv: expected one pixel per point ({len(X)}), got {len(x)}")
    if len(X) < max(min_inliers, 6):
        return None
    K = np.asarray(K, dtype=np.float64)
    dist = np.zeros(4)
    if T_world_camera_guess is not None:
        T_cw = invert(np.asarray(T_world_camera_guess, dtype=np.float64))
        rvec0, tvec0 = cv2.Rodrigues(T_cw[:3, :3])[0], T_cw[:3, 3].reshape(3, 1).copy()
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            X, x, K, dist, rvec0, tvec0, useExtrinsicGuess=True, iterationsCount=int(iterations),
            reprojectionError=float(reprojection_px), confidence=float(confidence),
            flags=cv2.SOLVEPNP_EPNP)
    else:
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            X, x, K, dist, iterationsCount=int(iterations),
            reprojectionError=float(reprojection_px), confidence=float(confidence),
            flags=cv2.SOLVEPNP_EPNP)
    if not ok or inliers is None or len(inliers) < min_inliers:
        return None
    inliers = inliers.ravel().astype(np.int64)
    rvec, tvec = cv2.solvePnPRefineLM(X[inliers], x[inliers], K, dist, rvec, tvec)
    T_cw = _to_T(rvec, tvec)
    proj, z = project_from_pose(T_cw, K, X)
    err = np.linalg.norm(proj - x, axis=1)
    inliers = np.flatnonzero((z > 0) & (err < reprojection_px))   # inliers of the refined pose
    if len(inliers) < min_inliers:
        return None
    rms = float(np.sqrt(np.mean(err[inliers] ** 2)))
    return PnPResult(invert(T_cw), inliers, rms)


def refine_pose_rgbd(T_world_camera: ArrayLike, points_world: ArrayLike, uv: ArrayLike,
                     depth: ArrayLike, K: ArrayLike, *, sigma_px: ArrayLike | None = None,
                     baseline_m: float = 0.4, huber_px: float = 2.0,
                     iterations: int = 6) -> NDArray[np.float64]:
    """Pose-only refinement with the measured depths (ORB-SLAM2's RGB-D pose optimisation).

    Reprojection alone hardly tells a sideways translation dt from a rotation dt / Z of a
    scene at depth Z (the image barely changes); the depths of the keypoints do. Minimises,
    over the pose T_cw = (R, t), the Huber-robust sum of squares of

        r_uv = (u_i - pi(K p_i)) / sigma_i,    r_d = b f_x / z_i - b f_x / [p_i]_z,
        p_i = R X_i + t

    (r_d where the depth z_i is valid; the residuals of
    :func:`probrob.arm.slam.bundle.bundle_residuals`) by Gauss-Newton with iteratively
    reweighted least squares and the analytic Jacobian of a left perturbation
    T_cw <- exp(delta^) T_cw, delta = (rho, phi):

        dp/d delta = [I, -[p]x],
        du/dp = [f_x / z, 0, -f_x x / z^2],  dv/dp = [0, f_y / z, -f_y y / z^2],
        d(b f_x / z)/dp = [0, 0, -b f_x / z^2]

    ``baseline_m`` b weights the depth term; it is larger than a physical baseline because
    the keypoints of consecutive rendered frames share their pyramid grid, so their
    reprojection errors are correlated and worth less than their count says.

    Parameters
    ----------
    T_world_camera : array_like of shape (4, 4)
        Starting pose (from :func:`pnp_ransac`).
    points_world : array_like of shape (n, 3)
    uv : array_like of shape (n, 2)
    depth : array_like of shape (n,)
        Measured depths at ``uv`` (NaN where none).
    K : array_like of shape (3, 3)
    sigma_px : array_like of shape (n,), optional
        Pixel sigma per keypoint (1.2^octave for ORB); 1 when None.
    huber_px : float
        Huber threshold on each residual.
    iterations : int
        Gauss-Newton steps (stops earlier when the step is below 1e-8).

    Returns
    -------
    ndarray of shape (4, 4)
        The refined T_world_camera.
    """
    X = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    z_obs = np.asarray(depth, dtype=np.float64).reshape(-1)
    K = np.asarray(K, dtype=np.float64)
    n = len(X)
    sigma = np.ones(n) if sigma_px is None else np.asarray(sigma_px, dtype=np.float64).reshape(-1)
    fx, fy, cx, cy, s = K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1]
    bf = float(baseline_m) * fx
    has_d = np.isfinite(z_obs)
    bf_z = bf / np.where(has_d, z_obs, 1.0)
    u_obs, v_obs = uv[:, 0], uv[:, 1]
    zeros = np.zeros(n)
    T = invert(np.asarray(T_world_camera, dtype=np.float64))               # T_cw
    # r (n, 3) and J (n, 3, 6) are filled in place: the same numbers, in the same layout, as
    # stacking the columns (np.column_stack, np.cross, np.hstack, np.stack) would give
    r = np.empty((n, 3))
    J = np.empty((n, 3, 6))
    for _ in range(int(iterations)):
        p = X @ T[:3, :3].T + T[:3, 3]
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        if np.any(z <= 1e-6):
            break
        iz = 1.0 / z
        iz2 = iz ** 2
        fxs = fx * x + s * y
        r[:, 0] = (u_obs - fxs * iz - cx) / sigma
        r[:, 1] = (v_obs - fy * y * iz - cy) / sigma
        r[:, 2] = np.where(has_d, bf_z - bf * iz, 0.0)
        # rows [g, p x g] for g = d(pred)/dp: g [I, -[p]x] = [g, (p x g)']; J = -rows
        g_u = (fx * iz / sigma, s * iz / sigma, -fxs * iz2 / sigma)
        g_v = (zeros / sigma, fy * iz / sigma, -fy * y * iz2 / sigma)
        g_d = (zeros, zeros, np.where(has_d, -bf * iz2, 0.0))
        for k, (g0, g1, g2) in enumerate((g_u, g_v, g_d)):
            J[:, k, 0], J[:, k, 1], J[:, k, 2] = -g0, -g1, -g2
            J[:, k, 3] = -(y * g2 - z * g1)                                  # p x g, as np.cross
            J[:, k, 4] = -(z * g0 - x * g2)
            J[:, k, 5] = -(x * g1 - y * g0)
        J = J.reshape(3 * n, 6)                                              # dr/d delta
        r = r.ravel()
        a = np.abs(r)
        w = np.where(a <= huber_px, 1.0, huber_px / np.maximum(a, 1e-12))  # Huber IRLS weights
        H = J.T @ (w[:, None] * J)
        g = J.T @ (w * r)
        try:
            delta = -np.linalg.solve(H + 1e-9 * np.eye(6), g)
        except np.linalg.LinAlgError:
            break
        T = exp_se3(delta) @ T
        if np.linalg.norm(delta) < 1e-8:
            break
        r, J = r.reshape(n, 3), J.reshape(n, 3, 6)
    return invert(T)
