"""Region verification: which of several poses explains the image's grey regions best.

Line verification (:mod:`probrob.recovery.localisation`) looks at the extracted segments
only; a low-contrast edge the detector missed or a face seen nearly edge-on leaves two poses
explaining the same lines (the wedge turned by 180 deg about the normal of its slope,
:func:`~probrob.recovery.models.face_flips`). The faces of a polyhedral part under one
light are regions of nearly constant grey, so each pose predicts a segmentation of the image
(face index per pixel, -1 the background) and a wrong pose mixes two real regions in one of
its faces. With a piecewise-constant image and Gaussian noise of variance sigma^2,

    cost_i = sum_p min((g_p - mu_{i, l_i(p)})^2, (c sigma)^2),
    mu_{i,k} = mean of g over the pixels p with l_i(p) = k,
    e_i = (cost_i - min_j cost_j) / sigma^2,

``e_i`` is twice the log-likelihood ratio of the best pose over pose ``i`` (truncated at
``c`` sigma per pixel, so a reflection or an occluder that no pose explains weighs the same
for all). The pixels compared are the same for every pose: the box around all predicted
silhouettes, less a band of ``boundary_px`` around every predicted boundary (anti-aliasing,
sub-pixel pose error). sigma is estimated from the image itself, from the differences of
horizontal neighbours among those pixels (their trimmed mean square, robust to the few that
straddle an edge), and is at least ``min_sigma``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.geometry.camera import project_from_pose
from probrob.recovery.images import as_grey
from probrob.recovery.models import PolyhedralModel
from probrob.recovery.render import depth_buffer

__all__ = ["RegionFit", "label_map", "region_fit", "region_outliers"]


@dataclass(frozen=True)
class RegionFit:
    """Outcome of :func:`region_fit`.

    Attributes
    ----------
    costs : ndarray of shape (n_poses,)
        Truncated squared residuals of each pose's piecewise-constant fit (inf: not in view).
    evidence : ndarray of shape (n_poses,)
        ``(cost - min cost) / sigma^2``: 0 for the best pose, twice the log-likelihood
        ratio against it for the others.
    sigma : float
        Noise estimate (grey levels).
    n_pixels : int
        Pixels compared.
    """

    costs: NDArray[np.float64]
    evidence: NDArray[np.float64]
    sigma: float
    n_pixels: int


def _noise_sigma(g: NDArray[np.float64], keep: NDArray[np.bool_]) -> float:
    """Noise sigma from horizontal neighbour differences d ~ N(0, 2 sigma^2) among ``keep``.

    The 5 % largest d^2 (edges) are dropped; for a Gaussian the mean of the rest is
    0.759 of the full variance (E[z^2 | |z| < 1.96]), so sigma^2 = mean / (2 * 0.759).
    Unlike the median of |d| this stays right for images rounded to integers.
    """
    d2 = np.diff(g, axis=1)[keep[:, 1:] & keep[:, :-1]] ** 2
    if d2.size < 10:
        return 0.0
    d2 = np.sort(d2)[: max(int(0.95 * d2.size), 1)]
    return float(np.sqrt(d2.mean() / (2 * 0.759)))


def label_map(model: PolyhedralModel, T_camera_object: ArrayLike, K: ArrayLike,
              box: tuple[int, int, int, int]) -> NDArray[np.int64]:
    """Visible face index per pixel of ``box = (x, y, width, height)`` (-1: background)."""
    x, y, w, h = box
    Kc = np.array(K, dtype=np.float64, copy=True)
    Kc[0, 2] -= x
    Kc[1, 2] -= y
    _, face = depth_buffer(model, T_camera_object, Kc, (w, h))
    return face


def _boundary(labels: NDArray[np.int64], px: int) -> NDArray[np.bool_]:
    lab = (labels + 1).astype(np.uint8)
    k = np.ones((2 * px + 1, 2 * px + 1), np.uint8)
    return cv2.dilate(lab, k) != cv2.erode(lab, k)


def region_fit(image: NDArray, model: PolyhedralModel, K: ArrayLike, poses: Sequence[ArrayLike], *,
               margin_px: int = 8, boundary_px: int = 1, clip_sigma: float = 4.0,
               min_sigma: float = 1.0) -> RegionFit:
    """Compare ``poses`` by how well their predicted face regions fit ``image`` (see module).

    Parameters
    ----------
    image : ndarray of shape (h, w) or (h, w, 3)
        A checked image (:func:`probrob.recovery.images.check_image`).
    model : PolyhedralModel
    K : array_like of shape (3, 3)
    poses : sequence of array_like of shape (4, 4)
        Candidate ``T_camera_object``.

    Returns
    -------
    RegionFit
    """
    g = as_grey(image).astype(np.float64)
    H, W = g.shape
    n = len(poses)
    inf = np.full(n, np.inf)
    uv = []
    for T in poses:
        p, z = project_from_pose(np.asarray(T, float), np.asarray(K, float), model.vertices)
        uv.append(p if np.all(z > 1e-6) and np.all(np.isfinite(p)) else None)
    good = [p for p in uv if p is not None]
    if not good:
        return RegionFit(inf, inf, float("nan"), 0)
    P = np.vstack(good)
    x0, y0 = np.floor(P.min(axis=0)).astype(int) - margin_px
    x1, y1 = np.ceil(P.max(axis=0)).astype(int) + margin_px
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return RegionFit(inf, inf, float("nan"), 0)
    box = (int(x0), int(y0), int(x1 - x0), int(y1 - y0))
    crop = g[y0:y1, x0:x1]
    labels = [None if p is None else label_map(model, T, K, box) for T, p in zip(poses, uv)]
    keep = np.ones(crop.shape, bool)
    for lab in labels:
        if lab is not None:
            keep &= ~_boundary(lab, int(boundary_px))
    v = crop[keep]
    if v.size < 10:
        return RegionFit(inf, inf, float("nan"), int(v.size))
    sq = []
    for lab in labels:
        if lab is None:
            sq.append(None)
            continue
        l = lab[keep] + 1                                               # 0: background
        cnt = np.bincount(l, minlength=model.n_edges + len(model.faces) + 1)
        mu = np.bincount(l, weights=v, minlength=cnt.size) / np.maximum(cnt, 1)
        sq.append((v - mu[l]) ** 2)                                     # (g_p - mu_{i, l_i(p)})^2
    sigma2 = max(_noise_sigma(crop, keep) ** 2, min_sigma ** 2)
    cap = (clip_sigma ** 2) * sigma2
    costs = np.array([np.inf if s is None else float(np.minimum(s, cap).sum()) for s in sq])
    evidence = (costs - costs.min()) / sigma2
    return RegionFit(costs, evidence, float(np.sqrt(sigma2)), int(v.size))


def region_outliers(image: NDArray, model: PolyhedralModel, K: ArrayLike, T_camera_object: ArrayLike, *,
                    boundary_px: int = 3, min_step: float = 12.0, clip_sigma: float = 4.0) -> float:
    """Fraction of the pose's face pixels that its flat face regions do not explain.

    Over the pixels of every predicted face (less ``boundary_px`` around the predicted
    boundaries) a pixel is an outlier when ``|g_p - median_k| > max(clip_sigma sigma,
    min_step)``, ``median_k`` the median grey of its face k: an occluder or a highlight in
    front of the part, or a pose that straddles two real faces. NaN when no face pixel is
    left (the part out of view or too small).
    """
    g = as_grey(image).astype(np.float64)
    H, W = g.shape
    T = np.asarray(T_camera_object, float)
    p, z = project_from_pose(T, np.asarray(K, float), model.vertices)
    if not (np.all(z > 1e-6) and np.all(np.isfinite(p))):
        return float("nan")
    x0, y0 = np.maximum(np.floor(p.min(axis=0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(p.max(axis=0)).astype(int) + 2, [W, H])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return float("nan")
    lab = label_map(model, T, K, (int(x0), int(y0), int(x1 - x0), int(y1 - y0)))
    crop = g[y0:y1, x0:x1]
    keep = (lab >= 0) & ~_boundary(lab, int(boundary_px))
    if keep.sum() < 20:
        return float("nan")
    sigma = max(_noise_sigma(crop, keep), 1.0)
    l, v = lab[keep], crop[keep]
    out = np.zeros(v.size, bool)
    for k in np.unique(l):
        m = l == k
        out[m] = np.abs(v[m] - np.median(v[m])) > max(clip_sigma * sigma, min_step)
    return float(out.mean())
