"""ADD and ADD-S as the BOP toolkit defines them (``bop_toolkit_lib/pose_error.py``: ``add``,
``adi``), and the ``models_info.json`` figures of a model.

Hinterstoisser et al., "Model based training, detection and pose estimation of
texture-less 3D objects in heavily cluttered scenes", ACCV 2012, with x_i the model points:

    ADD   = mean_i || (R_e x_i + t_e) - (R_g x_i + t_g) ||
    ADD-S = mean_i min_j || (R_g x_i + t_g) - (R_e x_j + t_e) ||

ADD-S (the toolkit's ``adi``) takes, for every point in the ground-truth pose, the nearest
point in the estimated pose, so the two poses of an object's symmetry score 0. The units
are the points' (BOP: mm).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

__all__ = ["add", "adi", "model_info", "points_diameter"]


def _posed(points: ArrayLike, R: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    x = np.asarray(points, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) == 0:
        raise ValueError(f"points: expected (n, 3) model points, got shape {x.shape}")
    R = np.asarray(R, dtype=np.float64).reshape(3, 3)
    return x @ R.T + np.asarray(t, dtype=np.float64).reshape(1, 3)          # R x + t


def add(R_est: ArrayLike, t_est: ArrayLike, R_gt: ArrayLike, t_gt: ArrayLike,
        points: ArrayLike) -> float:
    """ADD: the mean distance of corresponding model points in the two poses."""
    e, g = _posed(points, R_est, t_est), _posed(points, R_gt, t_gt)
    return float(np.linalg.norm(e - g, axis=1).mean())


def adi(R_est: ArrayLike, t_est: ArrayLike, R_gt: ArrayLike, t_gt: ArrayLike,
        points: ArrayLike) -> float:
    """ADD-S: for each point in the ground-truth pose, the distance to the nearest point in
    the estimated pose, averaged."""
    e, g = _posed(points, R_est, t_est), _posed(points, R_gt, t_gt)
    d, _ = cKDTree(e).query(g, k=1)
    return float(d.mean())


def points_diameter(points: ArrayLike, *, chunk: int = 2048) -> float:
    """The largest distance between two points (the toolkit's ``calc_pts_diameter``)."""
    x = np.asarray(points, dtype=np.float64)
    best = 0.0
    for s in range(0, len(x), chunk):
        d = np.sum((x[s:s + chunk, None, :] - x[None, :, :]) ** 2, axis=-1)
        best = max(best, float(d.max()))
    return float(np.sqrt(best))


def model_info(points: ArrayLike) -> dict[str, float]:
    """``models_info.json``'s entry of a model: ``diameter``, ``min_x/y/z`` and
    ``size_x/y/z`` (the axis-aligned bounding box), in the points' unit."""
    x = np.asarray(points, dtype=np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    out = {"diameter": points_diameter(x)}
    for k, axis in enumerate("xyz"):
        out[f"min_{axis}"] = float(lo[k])
        out[f"size_{axis}"] = float(hi[k] - lo[k])
    return out
