"""Fast kernels on the orientation histograms (M, n_rotations): the motion blur and the fused
likelihood + Bayes update, one histogram at a time so that every pass runs in cache.

On the full 5 degree grid one histogram is 191,808 float32 (767 kB): the three blur passes
and the five-odd passes of the update touch it while it sits in the core's L2 cache, instead
of streaming M x 191,808 arrays (77 MB each) through memory once per numpy operation.
Both kernels compute what :func:`~probrob.tracking.kernels.blur_histograms` (``method=
BlurMethod.NDIMAGE``) and :func:`~probrob.tracking.kernels.log_rotation_likelihood` +
:func:`~probrob.tracking.kernels.update_histograms` compute, up to float32 rounding; the
tests hold them against those and against ``scipy.ndimage`` and per-particle loops.
Re-exported by :mod:`~probrob.tracking.kernels`.
"""

from __future__ import annotations

import enum
from typing import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from probrob.core.errors import LikelihoodUnderflowError
from probrob.tracking import jit as J

__all__ = ["BlurMethod", "blur_work", "blur_histogram_into", "fused_bayes_rows",
           "MarginalAccumulator"]


class BlurMethod(enum.Enum):
    """How :func:`~probrob.tracking.kernels.blur_histograms` convolves."""

    NUMBA = ("numba-compiled, one histogram at a time, one elevation plane at a time (L1/L2): "
             "the five input planes' elevation taps, then the azimuth and the scaled in-plane "
             "taps, each plane written once (probrob.tracking.jit.blur_histogram)")
    OPENCV = ("cv2.sepFilter2D, one histogram at a time (in cache), two passes without "
              "padding: elevation (edge repeated) + in-plane, then azimuth, the bins next to "
              "the wrap-around recomputed from small gathered strips (OPENCV_PADDED on grids "
              "narrower than four kernel radii)")
    OPENCV_PADDED = ("cv2.sepFilter2D, one histogram at a time (in cache): elevation with the "
                     "edge repeated, then in-plane and azimuth on wrap-padded planes")
    SHIFTED = "numpy shifted sums of contiguous views, one histogram at a time (in cache)"
    NDIMAGE = "three scipy.ndimage.correlate1d passes over every row at once"


def _edges(n: int, r: int) -> NDArray[np.intp]:
    """Positions j along an axis of length n whose window j - r .. j + r leaves the axis."""
    return np.unique(np.r_[0:min(r, n), max(n - r, 0):n]).astype(np.intp)


def _shifted_sums(x, y, t, k, n, cut) -> None:
    """The interior of a correlation along one axis as shifted sums of views,
    ``y_j = k_0 x_j + sum_p (k_{-p} x_{j-p} + k_p x_{j+p})`` for ``r <= j < n - r`` (``cut(a,
    lo, hi)`` is the view of positions lo..hi-1 along the axis). With ``k_0 = 1`` (the
    kernel scaled, the scale removed by the renormalisation) the first pair's sum also
    writes ``y``, saving a pass."""
    r = k.size // 2
    unit = r >= 1 and k[r] == 1 and n > 2
    if not unit:
        np.multiply(x, k[r], out=y)                                  # k_0 x_j
    for p in range(1, r + 1):
        if 2 * p >= n:
            break
        lo, hi, tt, yy = cut(x, 0, n - 2 * p), cut(x, 2 * p, n), cut(t, p, n - p), cut(y, p, n - p)
        first = unit and p == 1
        if k[r - p] == k[r + p]:                                     # k_p (x_{j-p} + x_{j+p})
            np.add(lo, hi, out=tt)
            tt *= k[r + p]
        else:
            np.multiply(lo, k[r - p], out=tt)
            if first:
                np.add(cut(x, 1, n - 1), tt, out=yy)
                first = False
            else:
                yy += tt
            np.multiply(hi, k[r + p], out=tt)
        if first:
            np.add(cut(x, 1, n - 1), tt, out=yy)                     # x_j + k_1 (..)
        else:
            yy += tt


def _axis_pass(x: NDArray[np.float32], y: NDArray[np.float32], t: NDArray[np.float32],
               k: NDArray[np.float32], wrap: bool) -> None:
    """y = x correlated with k along axis 1 of the 3-D arrays (B, n, C), in place into y.

        y[:, j] = sum_q k_q x[:, j + q - r]     (j + q - r wrapped mod n, or clipped to [0, n))

    Interior positions are shifted sums of contiguous views (``t`` is work space of x's
    shape); the up to 2 r edge positions are recomputed with their wrapped / clipped
    neighbours. The loop it replaces: ``scipy.ndimage.correlate1d(x, k, axis=1,
    mode="wrap" | "nearest")``.
    """
    n, r = x.shape[1], k.size // 2
    _shifted_sums(x, y, t, k, n, lambda a, lo, hi: a[:, lo:hi])
    e = _edges(n, r)
    acc = x[:, e] * k[r]
    for p in range(1, r + 1):
        lo, hi = e - p, e + p
        lo, hi = (lo % n, hi % n) if wrap else (np.clip(lo, 0, n - 1), np.clip(hi, 0, n - 1))
        acc += x[:, lo] * k[r - p]
        acc += x[:, hi] * k[r + p]
    y[:, e] = acc


def blur_work(grid_shape: tuple[int, int, int], radius: int) -> NDArray[np.float32]:
    """Work space of :func:`blur_histogram_into` for one histogram: float32 (3, n_padded),
    ``n_padded = n_elevation (n_azimuth + 2 r) (n_inplane + 2 r)``."""
    n_e, n_a, n_i = grid_shape
    return np.empty((3, n_e * (n_a + 2 * radius) * (n_i + 2 * radius)), np.float32)


def blur_histogram_into(h: NDArray[np.float32], out: NDArray[np.float32],
                        kernel: NDArray[np.float32], grid_shape: tuple[int, int, int],
                        work: NDArray[np.float32], *, floor: float = 0.0,
                        method: BlurMethod = BlurMethod.NUMBA) -> None:
    """One histogram (n_rotations,) blurred along in-plane (wrap), azimuth (wrap) and
    elevation (edge repeated) into ``out``, renormalised, with the uniform floor:

        h' = (1 - floor) (h *_e k *_a k *_i k) / sum(.) + floor / n_rotations

    ``h``, ``out`` contiguous float32 (n_rotations,), ``out`` not overlapping ``h``;
    ``work`` from :func:`blur_work` (not used by ``NUMBA``). ``NUMBA`` (default):
    :func:`probrob.tracking.jit.blur_histogram`. ``OPENCV``: two ``cv2.sepFilter2D`` passes
    over the histogram and two over small strips about the wrap-around (see
    :func:`_blur_opencv_strips`). ``OPENCV_PADDED``: the elevation pass is one vertical
    ``cv2.sepFilter2D`` of the (n_elevation, n_azimuth n_inplane) image (edge repeated);
    its planes are padded by r bins of wrap-around in azimuth and in-plane and stacked into
    one tall image, filtered by one ``cv2.sepFilter2D`` with the scale and the floor folded
    into the kernel and ``delta`` (the rows and columns it gets wrong are padding), and the
    interior copied out. ``SHIFTED``: numpy shifted sums; the in-plane pass runs on the flat
    array and fixes the bins next to each viewpoint's first and last in-plane bin.
    """
    if method is BlurMethod.NUMBA:
        n_e, n_a, n_i = grid_shape
        J.blur_histogram(h, out, np.ascontiguousarray(kernel, dtype=np.float32), n_e, n_a, n_i,
                         float(floor))
        return
    if method is BlurMethod.OPENCV and min(grid_shape[1:]) >= 4 * (kernel.size // 2):
        _blur_opencv_strips(h, out, kernel, grid_shape, work, floor)
        return
    if method in (BlurMethod.OPENCV, BlurMethod.OPENCV_PADDED):
        _blur_opencv(h, out, kernel, grid_shape, work, floor)
        return
    n_e, n_a, n_i = grid_shape
    u, t = work[0, :h.size], work[1, :h.size]
    r = kernel.size // 2
    if kernel[r] > 0:                                  # k / k_0: one pass fewer per axis
        kernel = (kernel / kernel[r]).astype(np.float32)
    _inplane_pass(h, out, t, kernel, n_i)                                     # in-plane
    _axis_pass(out.reshape(n_e, n_a, n_i), u.reshape(n_e, n_a, n_i),
               t.reshape(n_e, n_a, n_i), kernel, True)                       # azimuth
    _axis_pass(u.reshape(1, n_e, n_a * n_i), out.reshape(1, n_e, n_a * n_i),
               t.reshape(1, n_e, n_a * n_i), kernel, False)                  # elevation
    total = float(out.sum())                                                 # pairwise, float32
    out *= np.float32((1.0 - floor) / total)                                 # / sum, (1 - eps)
    if floor:
        out += np.float32(floor / out.size)                                  # + eps / N


def _blur_opencv_strips(h, out, kernel, grid_shape, work, floor) -> None:
    """:func:`blur_histogram_into`'s ``OPENCV`` method: two full passes, no padded copies.

    1. The (n_e, n_a n_i) image filtered by elevation (vertical, edge repeated) and in-plane
       (horizontal) in one ``cv2.sepFilter2D``. Horizontally the image runs on from one
       viewpoint's in-plane bins into the next viewpoint's, so the r bins at each end of
       every in-plane circle are wrong; they are recomputed from a strip of the input (the
       2 r bins either side of the wrap, (n_e, n_a, 4 r)), filtered the same way, whose
       middle 2 r columns see exactly their wrapped neighbours.
    2. The (n_e n_a, n_i) image filtered by azimuth (vertical) with the scale (1 - floor) /
       sum and the floor folded into the kernel and ``delta``; the r azimuth bins at each
       end of every elevation's circle are recomputed from a (n_e, 4 r, n_i) strip.
    Needs 4 r <= n_azimuth, n_inplane (the strips' halves must not overlap).
    """
    n_e, n_a, n_i = grid_shape
    r = kernel.size // 2
    k = np.ascontiguousarray(kernel, dtype=np.float32)
    N = h.size
    u = work[0, :N].reshape(n_e, n_a * n_i)
    cv2.sepFilter2D(h.reshape(n_e, n_a * n_i), cv2.CV_32F, k, k, dst=u,
                    borderType=cv2.BORDER_REPLICATE)                 # *_e k *_i k, but wrap
    w = 4 * r
    if r:                                                            # in-plane wrap-around
        h3, u3 = h.reshape(n_e, n_a, n_i), u.reshape(n_e, n_a, n_i)
        g = work[1, :n_e * n_a * w].reshape(n_e, n_a, w)
        gf = work[2, :n_e * n_a * w].reshape(n_e, n_a, w)
        g[:, :, :2 * r] = h3[:, :, n_i - 2 * r:]                     # bins n_i-2r .. n_i-1,
        g[:, :, 2 * r:] = h3[:, :, :2 * r]                           # then 0 .. 2r-1
        cv2.sepFilter2D(g.reshape(n_e, n_a * w), cv2.CV_32F, k, k, dst=gf.reshape(n_e, n_a * w),
                        borderType=cv2.BORDER_REPLICATE)
        u3[:, :, n_i - r:] = gf[:, :, r:2 * r]                       # columns r .. 3r-1 of
        u3[:, :, :r] = gf[:, :, 2 * r:3 * r]                         # each strip are exact
    total = cv2.sumElems(u)[0] * float(k.sum())                      # wrap keeps mass
    s = k * np.float32((1.0 - floor) / total)
    delta = floor / N
    cv2.sepFilter2D(u.reshape(n_e * n_a, n_i), cv2.CV_32F, _ONE, s,
                    dst=out.reshape(n_e * n_a, n_i), delta=delta,
                    borderType=cv2.BORDER_REPLICATE)                 # *_a k, / sum, + eps/N
    if r:                                                            # azimuth wrap-around
        u3, o3 = u.reshape(n_e, n_a, n_i), out.reshape(n_e, n_a, n_i)
        g = work[1, :n_e * w * n_i].reshape(n_e, w, n_i)
        gf = work[2, :n_e * w * n_i].reshape(n_e, w, n_i)
        g[:, :2 * r] = u3[:, n_a - 2 * r:]
        g[:, 2 * r:] = u3[:, :2 * r]
        cv2.sepFilter2D(g.reshape(n_e * w, n_i), cv2.CV_32F, _ONE, s,
                        dst=gf.reshape(n_e * w, n_i), delta=delta,
                        borderType=cv2.BORDER_REPLICATE)
        o3[:, n_a - r:] = gf[:, r:2 * r]
        o3[:, :r] = gf[:, 2 * r:3 * r]


def _blur_opencv(h, out, kernel, grid_shape, work, floor) -> None:
    n_e, n_a, n_i = grid_shape
    r = kernel.size // 2
    k = np.ascontiguousarray(kernel, dtype=np.float32)
    pa, pi = n_a + 2 * r, n_i + 2 * r
    u = work[0, :h.size].reshape(n_e, n_a * n_i)
    cv2.sepFilter2D(h.reshape(n_e, n_a * n_i), cv2.CV_32F, _ONE, k, dst=u,
                    borderType=cv2.BORDER_REPLICATE)                       # h *_e k (poles)
    total = float(u.sum()) * float(k.sum()) ** 2                           # wrap keeps mass
    u3 = u.reshape(n_e, n_a, n_i)
    P = work[1, :n_e * pa * pi].reshape(n_e, pa, pi)
    P[:, r:r + n_a, r:r + n_i] = u3                                        # wrap padding
    if r:
        P[:, r:r + n_a, :r] = u3[:, :, n_i - r:]
        P[:, r:r + n_a, r + n_i:] = u3[:, :, :r]
        P[:, :r] = P[:, n_a:n_a + r]
        P[:, r + n_a:] = P[:, r:2 * r]
    Q = work[2, :n_e * pa * pi].reshape(n_e, pa, pi)
    cv2.sepFilter2D(P.reshape(n_e * pa, pi), cv2.CV_32F, k * np.float32((1.0 - floor) / total),
                    k, dst=Q.reshape(n_e * pa, pi), delta=floor / h.size,
                    borderType=cv2.BORDER_REPLICATE)    # *_i k *_a k, / sum (1 - eps) + eps/N
    out.reshape(n_e, n_a, n_i)[...] = Q[:, r:r + n_a, r:r + n_i]


_ONE = np.ones(1, np.float32)


def _inplane_pass(x: NDArray[np.float32], y: NDArray[np.float32], t: NDArray[np.float32],
                  k: NDArray[np.float32], n_i: int) -> None:
    """:func:`_axis_pass` along the last (contiguous) axis of length ``n_i``, wrapped: shifted
    sums over the flat array, then the 2 r in-plane bins at each row's ends recomputed."""
    n, r = x.size, k.size // 2
    _shifted_sums(x, y, t, k, n, lambda a, lo, hi: a[lo:hi])
    x2, y2 = x.reshape(-1, n_i), y.reshape(-1, n_i)
    e = _edges(n_i, r)
    acc = x2[:, e] * k[r]
    for p in range(1, r + 1):
        acc += x2[:, (e - p) % n_i] * k[r - p]
        acc += x2[:, (e + p) % n_i] * k[r + p]
    y2[:, e] = acc


#: Log-likelihoods more than 60 below their row's best are raised to -60 (e^-60 = 8.7e-27)
#: in :func:`fused_bayes_rows`: the products with a floored prior (>= 5e-9 on the full grid)
#: then stay out of float32's denormal range, whose arithmetic is 10-100 times slower on x86
#: (a histogram with 2 % denormal bins blurs 2x slower). A bin gains at most
#: 8.7e-27 P^-(R^j) / eta'_m >= 0, below 2e-18 of the row's mass with the default floor.
LOG_LIK_FLOOR = np.float32(-60.0)
#: eta'_m at or below twice the raised floor's share (prior rows sum to one): the prior and
#: the observation disagree by more than 60 nats everywhere, the row counts as dead
#: (likelihood zero, the prior kept, log eta = -inf), as it would if exp had underflowed.
_DEAD_ETA = 2.0 * float(np.exp(np.float64(LOG_LIK_FLOOR)))


def fused_bayes_rows(prior: NDArray[np.float32], similarities: Sequence[NDArray[np.float32]],
                     sigma: float, s_max: Sequence[float], *,
                     row_max: Sequence[NDArray[np.float32]] | None = None,
                     out: NDArray[np.float32] | None = None,
                     marginal: "MarginalAccumulator | None" = None) -> NDArray[np.float64]:
    """Likelihood of every camera, their product, and the Bayes update, row by row in cache:

        log L_mj  = sum_c -(s^c_mj / s^c_max - 1)^2 / (2 sigma^2)     (PoseRBPF's Phi, fused)
        l_mj      = exp(max(log L_mj - max_j log L_mj, -60))           (no float32 underflow)
        P_m(R^j)  = l_mj P_m^-(R^j) / eta'_m,   eta'_m = sum_j l_mj P_m^-(R^j)
        log eta_m = max_j log L_mj + log eta'_m                        (log P(Z | T_m))

    The same numbers as :func:`~probrob.tracking.kernels.log_rotation_likelihood` per
    camera, :func:`~probrob.tracking.kernels.fuse_log_likelihoods` and
    :func:`~probrob.tracking.kernels.bayes_rows` (float32 rounding and
    :data:`LOG_LIK_FLOOR` aside), without the
    (M, n_rotations) temporaries, in two compiled passes over each row
    (:mod:`probrob.tracking.jit`; three with two or three cameras, one more per further
    camera).
    With one camera the best log-likelihood of each row comes from its best similarity
    (``row_max``, else a max over the row), so the likelihood, the product with the prior
    and eta'_m are one pass.

    Parameters
    ----------
    prior : ndarray of float32, shape (M, n_rotations)
        P_m^-(R), rows summing to one.
    similarities : sequence of ndarray of float32, shape (M, n_rotations)
        s^c per camera; ``similarities[0]`` is overwritten (it becomes the posterior unless
        ``out`` is given), the others are read only.
    sigma : float
        Width of Phi (> 0).
    s_max : sequence of float
        s^c_max per camera (the frame's best similarity, > 0).
    row_max : sequence of ndarray of shape (M,), optional
        max_j s^c_mj per camera (used when there is one camera; computed if not given).
    out : ndarray of float32, shape (M, n_rotations), optional
        Where the posterior goes (default ``similarities[0]``).
    marginal : MarginalAccumulator, optional
        Adds ``w_m P_m(R)`` of every row while it is in cache, with ``log w_m = log w^-_m +
        log eta_m`` from its ``log_prior_weights`` (the marginal histogram R_{i,j,k,t} without
        another pass over the posterior).

    Returns
    -------
    ndarray of float64, shape (M,)
        log eta_m; ``-inf`` where a row's likelihood is zero under its prior, that is
        below e^-60 of its best wherever the prior has mass (the row is then kept as the
        prior), NaN where the similarities were not finite.
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma: expected a positive finite kernel width, got {sigma!r}")
    if len(s_max) != len(similarities):
        raise ValueError(f"s_max: expected one best similarity per camera "
                         f"({len(similarities)}), got {list(s_max)!r}")
    if not all(top > 0 for top in s_max):
        raise LikelihoodUnderflowError(
            f"s_max: expected positive best similarities, got {list(s_max)!r} (a crop "
            "orthogonal to the whole codebook: an all-zero likelihood)")
    s0 = similarities[0]
    post = s0 if out is None else out
    M = s0.shape[0]
    scale = [np.float32(-0.5 / (sigma * top) ** 2) for top in s_max]
    tops = [np.float32(top) for top in s_max]
    log_eta = np.empty(M)
    one = len(similarities) == 1
    if one:                                                   # max_j of log L from max_j s
        top_s = s0.max(axis=1) if row_max is None else row_max[0]
        best = np.subtract(np.asarray(top_s, dtype=np.float32), tops[0])
        np.square(best, out=best)
        best *= scale[0]                                      # (scale < 0: rounding is monotone)
    for m in range(M):
        L = post[m]
        if post is not s0:
            L[:] = s0[m]
        # two passes over the row (probrob.tracking.jit): l = exp(max(log L - best, -60))
        # times the prior with eta'_m = sum, then / eta'_m with w_m P_m added to the marginal
        if one:
            top = best[m]
            eta = J.likelihood_times_prior(L, prior[m], scale[0], tops[0], top, LOG_LIK_FLOOR)
        else:
            if len(similarities) == 2:                        # log Phi of cameras 0 and 1
                top = J.log_likelihood2(L, similarities[1][m], scale[0], tops[0], scale[1],
                                        tops[1])
            else:                                             # ... and 2, in one pass
                top = J.log_likelihood3(L, similarities[1][m], similarities[2][m], scale[0],
                                        tops[0], scale[1], tops[1], scale[2], tops[2])
            for c in range(3, len(similarities)):            # + log Phi of camera c
                top = J.add_log_likelihood(L, similarities[c][m], scale[c], tops[c])
            eta = J.exp_times_prior(L, prior[m], np.float32(top), LOG_LIK_FLOOR)
        if eta > _DEAD_ETA:
            log_eta[m] = np.float64(top) + np.log(eta)
            w = None if marginal is None else marginal.weight(marginal.log_prior_weights[m] +
                                                              log_eta[m])
            J.normalise_accumulate(L, np.float32(1.0 / eta),
                                   marginal.acc if w is not None else L,
                                   np.float32(0.0 if w is None else w), w is not None)
        else:                                                 # only the raised floor left:
            L[:] = prior[m] / prior[m].sum(dtype=np.float64)  # keep the prior
            log_eta[m] = -np.inf if eta >= 0 else np.nan      # (NaN stays NaN)
    return log_eta


class MarginalAccumulator:
    """Running ``sum_m w_m P_m(R)`` with log-weights, rescaled as their maximum grows:

        acc = sum_m exp(log w_m - g) P_m,   g = max_m log w_m so far

    ``log_prior_weights`` (M,) are the rows' log w^-_m (any offset). Combine the
    accumulators of several threads with :meth:`combine`; :meth:`weight` gives a row's factor
    (the row is added by :func:`probrob.tracking.jit.normalise_accumulate`).
    """

    def __init__(self, n_rotations: int, log_prior_weights: NDArray[np.float64]):
        self.acc = np.zeros(n_rotations, np.float32)
        self.log_max = -np.inf
        self.log_prior_weights = log_prior_weights

    def weight(self, log_w: float) -> float | None:
        """The factor of a row of log-weight ``log_w`` in ``acc`` (``acc`` rescaled first if
        ``log_w`` is the new maximum); ``None`` for a weight that is not finite."""
        if not np.isfinite(log_w):
            return None
        if log_w > self.log_max:                               # rescale to the new maximum
            if np.isfinite(self.log_max):
                self.acc *= np.float32(np.exp(self.log_max - log_w))
            self.log_max = log_w
        return float(np.exp(log_w - self.log_max))

    @staticmethod
    def combine(parts: Sequence["MarginalAccumulator"]) -> NDArray[np.float64] | None:
        """The normalised marginal histogram (float64, sums to one), or ``None`` if no row
        had a finite weight."""
        g = max(p.log_max for p in parts)
        if not np.isfinite(g):
            return None
        total = np.zeros(parts[0].acc.size)
        for p in parts:
            if np.isfinite(p.log_max):
                total += np.exp(p.log_max - g) * p.acc
        return total / total.sum()
