"""Pure kernels of the corridor lecture (Thrun, Burgard, Fox: *Probabilistic Robotics*, ch. 2, 4, 8).

The grid (histogram) filter, the particle filter and the Kalman filter share the
measurement model written here, so that they differ only in how they represent the belief.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import expit, logsumexp, ndtr

from probrob.corridor.models import CorridorMap, DetectorModel, DoorObservation

LOG_2PI = np.log(2.0 * np.pi)


def discrete_bayes_update(log_prior: ArrayLike, log_likelihood: ArrayLike) -> NDArray[np.float64]:
    """The discrete Bayes filter measurement update in log space (Thrun Table 4.1, line 4).

    bel(x_k) = eta * p(z | x_k) * bel_bar(x_k)
    log bel = log p(z | x) + log bel_bar - logsumexp(log p(z | x) + log bel_bar)

    Parameters
    ----------
    log_prior : array_like of shape (n,)
        Log of the predicted belief ``bel_bar``.
    log_likelihood : array_like of shape (n,)
        Log of ``p(z | x_k)`` for every cell (up to a constant).

    Returns
    -------
    ndarray of shape (n,)
        The normalised log posterior (``logsumexp(out) == 0``).

    Examples
    --------
    >>> out = discrete_bayes_update(np.log([0.5, 0.5]), np.log([0.9, 0.1]))
    >>> np.exp(out).round(2).tolist()
    [0.9, 0.1]
    """
    lp = np.asarray(log_prior, dtype=np.float64)
    ll = np.asarray(log_likelihood, dtype=np.float64)
    if lp.ndim != 1 or lp.size == 0:
        raise ValueError(f"log_prior: expected a non-empty 1-D array, got shape {lp.shape}")
    if ll.shape != lp.shape:
        raise ValueError(f"log_likelihood: expected shape {lp.shape} like log_prior, got {ll.shape}")
    if np.isnan(lp).any() or np.isnan(ll).any():
        raise ValueError("log_prior/log_likelihood: expected no NaN values")
    if (lp == np.inf).any() or (ll == np.inf).any():
        raise ValueError("log_prior/log_likelihood: expected no +inf values")
    log_post = lp + ll                                   # log p(z|x) + log bel_bar(x)
    norm = logsumexp(log_post)                           # log (1 / eta)
    if not np.isfinite(norm):
        raise ValueError("log_likelihood: the measurement has zero likelihood in every cell")
    return log_post - norm


def motion_kernel(u: float, variance: float, resolution: float, max_offset: int | None = None
                  ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Cell offsets and probabilities of a displacement ``x' = x + u + e``, ``e ~ N(0, variance)``.

    Each probability is the Gaussian mass falling into one cell, so the kernel sums to one
    also when the standard deviation is smaller than a cell.

    Parameters
    ----------
    max_offset : int, optional
        Offsets are kept within ``[-max_offset, max_offset]``: the edge offsets take the
        mass of every larger move (their cells' Gaussian tails). For a grid of ``n`` cells
        whose ends absorb the moves past them, ``n - 1`` changes nothing in the prediction
        and bounds the kernel's length whatever ``u`` is.

    Returns
    -------
    offsets : ndarray of int, shape (k,)
    probs : ndarray of shape (k,)
    """
    if not resolution > 0:
        raise ValueError(f"resolution: expected a positive cell size, got {resolution}")
    sd = np.sqrt(max(variance, 0.0)) / resolution
    mu = u / resolution
    half = max(4.0 * sd, 0.5)
    lo, hi = int(np.floor(mu - half - 1)), int(np.ceil(mu + half + 1))
    if max_offset is not None:
        m = int(max_offset)
        if m < 0:
            raise ValueError(f"max_offset: expected a non-negative number of cells, got {max_offset}")
        lo, hi = min(max(lo, -m), m), max(min(hi, m), -m)
    offsets = np.arange(lo, hi + 1)
    if sd < 1e-9:
        probs = (np.abs(offsets - mu) <= 0.5).astype(np.float64)
        if probs.sum() == 0:
            probs[np.argmin(np.abs(offsets - mu))] = 1.0
    else:
        upper = ndtr((offsets + 0.5 - mu) / sd)           # P(e <= edge) at the cell's upper edge
        lower = ndtr((offsets - 0.5 - mu) / sd)
        if max_offset is not None:                        # the edge cells take the tails
            upper[offsets == m] = 1.0
            lower[offsets == -m] = 0.0
        probs = upper - lower
    keep = probs > 0
    return offsets[keep], probs[keep] / probs[keep].sum()


def grid_predict(log_belief: ArrayLike, u: float, variance: float, resolution: float) -> NDArray[np.float64]:
    """Histogram-filter prediction bel_bar(x_k) = sum_i p(x_k | u, x_i) bel(x_i) (Thrun Table 4.1, line 3).

    The robot cannot leave the corridor: probability mass pushed past either end piles up
    in the end cell (so the motion kernel is cut at ``n - 1`` cells, its tails folded into
    the edge offsets, and the work stays O(n^2) at most for any ``u``). Vectorised as one
    convolution; the per-cell loop it replaces is::

        for i in range(n):
            for off, p in zip(offsets, probs):
                out[clip(i + off, 0, n - 1)] += p * bel[i]
    """
    lb = np.asarray(log_belief, dtype=np.float64)
    n = lb.size
    offsets, probs = motion_kernel(u, variance, resolution, max_offset=n - 1)
    peak = lb.max()
    bel = np.exp(lb - peak)                                   # scaled, so no underflow of the peak
    lo, hi = int(offsets[0]), int(offsets[-1])
    full = np.convolve(bel, probs)                            # index j <-> target cell j + lo
    target = np.arange(full.size) + lo
    out = np.zeros(n)
    np.add.at(out, np.clip(target, 0, n - 1), full)
    with np.errstate(divide="ignore"):
        log_out = np.log(out) + peak
    return log_out - logsumexp(log_out)


def door_log_likelihood(
    x: ArrayLike, observation: DoorObservation, corridor_map: CorridorMap, detector: DetectorModel,
    clutter: float = 0.05, smoothing_var: float = 0.0,
) -> NDArray[np.float64]:
    """log p(z | x) of a door observation for every robot position in ``x`` (vectorised)::

        p(visible | x)     = p_hit if the optical axis hits a door at x, else p_false_alarm
        p(offset | x, vis) = (1 - clutter) * sum_j N(offset; d_j - x, offset_std^2) + clutter / w

    where ``d_j`` are the door centres and ``w`` the door width (a reported offset of a
    false detection is uniform over one door width). With ``edge_width_m > 0``,
    ``p(visible | x) = p_fa + (p_hit - p_fa) * sigmoid(e / edge_width_m)``, ``e`` the signed
    distance of the optical axis inside the nearest door's edges.

    ``smoothing_var`` adds to ``offset_std^2``: the likelihood averaged over a Gaussian of that
    variance around each ``x``. A grid cell of width ``r`` is such an average with
    ``r^2 / 12``; a particle stands for the states within its kernel. Without it a detector
    more precise than the grid or the particle spacing rates the true position by where it
    happens to fall between two cells or two particles.

    Parameters
    ----------
    x : array_like of shape (n,)
        Candidate robot (camera) positions along the corridor, metres.
    """
    xs = np.asarray(x, dtype=np.float64).reshape(-1)
    rel = corridor_map.doors[None, :] - xs[:, None]                      # d_j - x, (n, doors)
    inside = 0.5 * corridor_map.door_width - np.min(np.abs(rel), axis=1)  # > 0: axis on a door
    if detector.edge_width_m > 0:                                        # soft edge: logistic ramp
        on_door = expit(inside / detector.edge_width_m)
    else:
        on_door = (inside > 0).astype(np.float64)
    p_vis = detector.p_false_alarm + (detector.p_hit - detector.p_false_alarm) * on_door
    ll = np.log(p_vis) if observation.door_visible else np.log1p(-p_vis)
    if observation.door_visible and observation.offset is not None:
        sd = np.sqrt(detector.offset_std_m ** 2 + smoothing_var)
        log_g = -0.5 * ((observation.offset - rel) / sd) ** 2 - np.log(sd) - 0.5 * LOG_2PI
        log_mix = np.logaddexp(np.log1p(-clutter) + logsumexp(log_g, axis=1),
                               np.log(clutter / corridor_map.door_width))
        ll = ll + log_mix
    return ll


def local_mode_mean(x: ArrayLike, weights: ArrayLike, bin_width: float, window: float) -> tuple[float, float]:
    """Point estimate of a possibly multimodal 1-D belief: the weighted mean near its mode.

    The mode is the heaviest bin of width ``bin_width``; the estimate is the weighted mean of
    the support within ``window`` of that bin's centre. Grid and particle filters use the same
    rule, so their point estimates are comparable.

    Returns
    -------
    estimate : float
    mode_mass : float
        Probability mass within the window (how much of the belief the estimate stands for).
    """
    xs = np.asarray(x, dtype=np.float64).reshape(-1)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    lo = xs.min()
    bins = np.floor((xs - lo) / bin_width).astype(np.int64)
    mass = np.bincount(bins, weights=w)
    centre = lo + (np.argmax(mass) + 0.5) * bin_width
    near = np.abs(xs - centre) <= window
    m = w[near].sum()
    if m <= 0:
        return float(centre), 0.0
    return float(w[near] @ xs[near] / m), float(m)
