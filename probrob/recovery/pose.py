"""Refinement of a hypothesis to a 6-DoF pose by weighted least squares; motion stereo.

(Blessing, Lanser, Zierl, sec. 2, "Object Localization", after Lowe 1991.) For a pose
``T = exp-param (t, rotvec)`` each matched pair of a model edge (3-D endpoints P_a, P_b)
and an image segment (endpoints q_1, q_2) contributes the signed distances of the image
endpoints to the projected model line,

    l = (p_a x p_b) / |(p_a x p_b)_{1,2}|,  p = [pi(T P), 1],   r_k = sqrt(w) l . [q_k, 1],

and a matched vertex (P, q) contributes ``sqrt(w) (pi(T P) - q)``. The weights w are the
association confidence times the segment length (pixels / 100); the robust Huber loss
(``scipy.optimize.least_squares``) limits wrong matches. After every solve the visible
edges are projected again and the matches re-established (viewpoint consistency) within
a search band that narrows from ``search_px`` to ``final_search_px``.

Motion stereo: a second image taken after a known manipulator move gives a second set of
residuals on the same unknown pose, with ``T_2 = T_c2_c1 T`` (``T_c2_c1`` from the flange
move and the hand-eye pose, :func:`camera_motion`). Aligning the model to both images
removes the flat minimum of the single-image estimate for coplanar features seen from far.
The pose covariance is ``sigma^2 (J' J)^-1`` at the solution, sigma^2 the residual variance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from probrob.core.se3 import check_rigid, compose, invert, pose_to_vector, vector_to_pose
from probrob.geometry.camera import check_camera_matrix, project_from_pose
from probrob.recovery.models import PolyhedralModel, symmetry_rotations
from probrob.recovery.pose_residuals import LineResiduals
from probrob.recovery.views import project_edges, visible_edges

__all__ = ["PoseResult", "PoseError", "match_lines", "refine_pose", "camera_motion", "pose_error"]


@dataclass(frozen=True)
class PoseResult:
    """A refined pose.

    Attributes
    ----------
    T_camera_object : ndarray of shape (4, 4)
        In the first image's camera frame.
    rms_px : float
        RMS of the unweighted line distances of the final matches.
    n_matches : int
        Matched (model edge, image segment) pairs over all images.
    matched_fraction : float
        Fraction of the visible model edge length (first image) with a match.
    explained_fraction : float
        Fraction of the length of the image segments near the projected model (midpoints
        within its bounding box grown by 10 px) that the matches explain (first image).
    extra_matched_fractions : tuple of float
        ``matched_fraction`` in each further image of motion stereo.
    covariance : ndarray of shape (6, 6)
        Of ``(t, rotvec)`` (m, rad), ``sigma^2 (J' J)^-1``.
    success : bool
        Whether the solver converged with at least 4 matches.
    """

    T_camera_object: NDArray[np.float64]
    rms_px: float
    n_matches: int
    matched_fraction: float
    explained_fraction: float
    covariance: NDArray[np.float64]
    success: bool
    extra_matched_fractions: tuple[float, ...] = ()


def _line_coeffs(pa: NDArray[np.float64], pb: NDArray[np.float64]) -> NDArray[np.float64]:
    """l = p_a x p_b normalised so that l . [q, 1] is a distance in pixels, shape (n, 3)."""
    ha = np.column_stack([pa, np.ones(len(pa))])
    hb = np.column_stack([pb, np.ones(len(pb))])
    l = np.cross(ha, hb)
    return l / np.maximum(np.linalg.norm(l[:, :2], axis=1, keepdims=True), 1e-12)


def match_lines(model: PolyhedralModel, T_camera_object: NDArray[np.float64], K: NDArray[np.float64],
                image_lines: NDArray[np.float64], search_px: float, max_angle_deg: float = 8.0
                ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], float]:
    """Match projected visible edges to image segments (nearest in a band, similar direction).

    A segment j matches edge e when its direction is within ``max_angle_deg``, both its
    endpoints lie within ``search_px`` of the projected edge line and it overlaps the
    projected visible segment; each image segment goes to its closest edge.

    Returns
    -------
    edges, segments : ndarray of shape (k,)
        Matched model edge and image segment indices.
    overlap : ndarray of shape (k,)
        Overlap length in pixels (the weight).
    visible_length : float
        Total projected visible edge length in pixels.
    """
    segs3, eidx = visible_edges(model, T_camera_object)
    if len(segs3) == 0 or len(image_lines) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), 0.0
    P = project_edges(segs3, T_camera_object, K)                      # (v, 2, 2)
    d = P[:, 1] - P[:, 0]
    Lv = np.linalg.norm(d, axis=1)
    u = d / np.maximum(Lv[:, None], 1e-12)
    nrm = np.stack([-u[:, 1], u[:, 0]], 1)
    Q = image_lines
    dq = Q[:, 1] - Q[:, 0]
    uq = dq / np.maximum(np.linalg.norm(dq, axis=1, keepdims=True), 1e-12)
    cosang = np.abs(u @ uq.T)                                          # (v, n)
    rel = Q[None, :, :, :] - P[:, None, None, 0, :]                   # (v, n, 2, 2)
    dist = np.abs(np.einsum("vnkc,vc->vnk", rel, nrm)).max(axis=2)
    along = np.einsum("vnkc,vc->vnk", rel, u)
    overlap = np.minimum(along.max(axis=2), Lv[:, None]) - np.maximum(along.min(axis=2), 0.0)
    ok = (cosang >= np.cos(np.radians(max_angle_deg))) & (dist <= search_px) & (overlap > 2.0)
    cost = np.where(ok, dist, np.inf)
    best = np.argmin(cost, axis=0)                                     # closest edge per segment
    seg_ok = np.isfinite(cost[best, np.arange(len(Q))])
    j = np.flatnonzero(seg_ok)
    v = best[j]
    return eidx[v], j, overlap[v, j], float(Lv.sum())


def _residuals(x, model, K, views, weights_pts):
    """The residuals of the module docstring at ``x = (t, rotvec)`` (the general path;
    :class:`~probrob.recovery.pose_residuals.LineResiduals` computes the same numbers fast)."""
    T = vector_to_pose(x)
    out = []
    for (T_ci_c1, edges, segs, w) in views:
        Ti = T_ci_c1 @ T
        E = model.edge_points()[edges]                                  # (k, 2, 3)
        pe, _ = project_from_pose(Ti, K, E.reshape(-1, 3))
        pe = pe.reshape(-1, 2, 2)
        l = _line_coeffs(pe[:, 0], pe[:, 1])
        for k in range(2):                                              # l . [q_k, 1]
            out.append(np.sqrt(w) * (np.einsum("ij,ij->i", l[:, :2], segs[:, k]) + l[:, 2]))
    if weights_pts is not None:
        Pm, q, w = weights_pts
        pp, _ = project_from_pose(T, K, Pm)
        out.append((np.sqrt(w)[:, None] * (pp - q)).ravel())
    return np.concatenate(out)


def _explained(model, T, K, lines, matched, overlap) -> float:
    """Matched overlap / length of the image segments near the projected model."""
    if len(lines) == 0:
        return 0.0
    uv, _ = project_from_pose(T, K, model.vertices)
    lo, hi = uv.min(axis=0) - 10, uv.max(axis=0) + 10
    mid = lines.mean(axis=1)
    near = np.all((mid >= lo) & (mid <= hi), axis=1)
    total = np.linalg.norm(lines[near, 1] - lines[near, 0], axis=1).sum()
    got = np.minimum(overlap, np.linalg.norm(lines[matched, 1] - lines[matched, 0], axis=1))[near[matched]].sum()
    return float(got / total) if total > 0 else 0.0


def refine_pose(model: PolyhedralModel, image_lines: ArrayLike, K: ArrayLike, T_initial: ArrayLike, *,
                extra_views=(), points: tuple[ArrayLike, ArrayLike] | None = None, iterations: int = 4,
                search_px: float = 25.0, final_search_px: float = 4.0, huber_px: float = 2.0) -> PoseResult:
    """Weighted least-squares pose from line (and optional point) correspondences.

    Parameters
    ----------
    model : PolyhedralModel
    image_lines : array_like of shape (n, 2, 2)
        Segments of the first image (pixels).
    K : array_like of shape (3, 3)
    T_initial : array_like of shape (4, 4)
        Rough pose (a hypothesis) in the first camera frame.
    extra_views : sequence of (T_ci_c1, lines_i)
        Motion stereo: further images with the known camera motion from camera 1 to i.
    points : (model_points (m, 3), image_points (m, 2)), optional
        Vertex correspondences (weight 1 each).
    iterations : int
        Rounds of matching and solving; the search band shrinks geometrically.

    Returns
    -------
    PoseResult
    """
    K = check_camera_matrix(K)
    T = check_rigid(T_initial, "T_initial")
    L1 = np.asarray(image_lines, np.float64).reshape(-1, 2, 2)
    others = [(check_rigid(Tc, "extra_views[i][0]"), np.asarray(L, np.float64).reshape(-1, 2, 2))
              for Tc, L in extra_views]
    pts = None
    if points is not None:
        Pm = np.asarray(points[0], np.float64).reshape(-1, 3)
        q = np.asarray(points[1], np.float64).reshape(-1, 2)
        if len(Pm) != len(q):
            raise ValueError("points: expected as many model points as image points")
        pts = (Pm, q, np.ones(len(Pm)))
    n_it = max(1, int(iterations))
    bands = np.geomspace(search_px, final_search_px, n_it)
    x = pose_to_vector(T)
    result, views, frac, expl, extra = None, [], 0.0, 0.0, []
    for band in bands:
        views, extra = [], []
        for i, (Tc, L) in enumerate([(np.eye(4), L1)] + others):
            e, j, ov, vis = match_lines(model, Tc @ vector_to_pose(x), K, L, band)
            if i == 0:
                frac = float(ov.sum() / vis) if vis > 0 else 0.0
                expl = _explained(model, vector_to_pose(x), K, L, j, ov)
            else:
                extra.append(float(ov.sum() / vis) if vis > 0 else 0.0)
            views.append((Tc, e, L[j], ov / 100.0))
        n = sum(len(v[1]) for v in views)
        if n + (0 if pts is None else len(pts[0])) < 4:
            break
        res = LineResiduals(model.edge_points(), K, views, pts)        # _residuals, fast (same numbers)
        result = least_squares(res, x, jac=res.jacobian, loss="huber",
                               f_scale=huber_px * np.sqrt(0.5), x_scale="jac", method="trf")
        x = result.x
    n_matches = sum(len(v[1]) for v in views)
    if result is None:
        return PoseResult(vector_to_pose(x), float("inf"), n_matches, frac, expl, np.full((6, 6), np.inf), False,
                          tuple(extra))
    unweighted = _residuals(x, model, K, [(Tc, e, s, np.ones(len(e))) for Tc, e, s, _ in views], None)
    rms = float(np.sqrt(np.mean(unweighted ** 2))) if len(unweighted) else float("inf")
    J = result.jac
    dof = max(len(result.fun) - 6, 1)
    sigma2 = float(np.sum(result.fun ** 2) / dof)
    try:
        cov = sigma2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((6, 6), np.inf)
    return PoseResult(vector_to_pose(x), rms, n_matches, frac, expl, cov, bool(result.success and n_matches >= 4),
                      tuple(extra))


def camera_motion(T_base_flange1: ArrayLike, T_base_flange2: ArrayLike, T_flange_camera: ArrayLike) -> NDArray[np.float64]:
    """``T_c2_c1``: camera 1 seen from camera 2 after a known flange move.

    T_c1_c2 = X^-1 T_f1_f2 X,  T_f1_f2 = T_b_f1^-1 T_b_f2,  X = T_flange_camera.
    """
    X = check_rigid(T_flange_camera, "T_flange_camera")
    T12 = compose(invert(X), invert(T_base_flange1), check_rigid(T_base_flange2, "T_base_flange2"), X)
    return invert(T12)


@dataclass(frozen=True)
class PoseError:
    """Pose error: translation (mm), rotation angle (deg), mean vertex distances (mm).

    ``translation_mm`` and ``rotation_deg`` are those of the symmetric equivalent of the
    estimate nearest in rotation (a box turned by 180 degrees about its vertical axis is the
    same box: 0 deg, not 180), unless :func:`pose_error` is asked otherwise. ``add_mm`` is
    the mean distance of corresponding model vertices under the estimate as given;
    ``adds_mm`` takes the closest vertex instead (blind to the model's symmetries: box, hex
    prism).
    """

    translation_mm: float
    rotation_deg: float
    add_mm: float
    adds_mm: float


def pose_error(T_est: ArrayLike, T_true: ArrayLike, model: PolyhedralModel, *, symmetric: bool = True) -> PoseError:
    """See :class:`PoseError`.

    ``symmetric``: translation and rotation of ``T_est S`` for the symmetry S of the model
    (:func:`~probrob.recovery.models.symmetry_rotations`, a rotation about its centre c,
    ``S = [R_S, c - R_S c]``) that brings the rotation closest to the truth; False: of
    ``T_est`` itself.
    """
    Te, Tt = check_rigid(T_est, "T_est"), check_rigid(T_true, "T_true")
    V = model.vertices
    Pe = V @ Te[:3, :3].T + Te[:3, 3]
    Pt = V @ Tt[:3, :3].T + Tt[:3, 3]
    add = np.linalg.norm(Pe - Pt, axis=1).mean()
    adds = np.linalg.norm(Pe[:, None] - Pt[None], axis=2).min(axis=1).mean()
    S = symmetry_rotations(model) if symmetric else np.eye(3)[None]
    Re = Te[:3, :3] @ S                                               # R_e R_S
    angles = Rotation.from_matrix(Re @ Tt[:3, :3].T).magnitude()
    k = int(np.argmin(angles))
    c = model.centre
    t = Te[:3, :3] @ (c - S[k] @ c) + Te[:3, 3]                       # origin of T_est S
    return PoseError(float(1000 * np.linalg.norm(t - Tt[:3, 3])), float(np.degrees(angles[k])),
                     float(1000 * add), float(1000 * adds))
