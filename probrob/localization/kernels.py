"""Kernels of the grid POMDP localizer, in the notation of Gechter, Thomas and Charpillet.

Notation
--------
s, s'        states (cell, orientation); n = number of states
a            action (forward, turn left, turn right)
T(s, s', a)  as the paper writes it in eqs. 1-3: the probability of arriving in s from s'
             by a, i.e. T[s | s', a]. Stored as the row-stochastic sparse matrix
             ``T_a[s', s]`` (row = where the move starts), the layout of Section 4's T[s'|s,a]
B_t(s)       belief at step t, kept as ``log_belief`` (log B_t)
d(s)         eigenspace distance from the current image to state s's database images
O(s)         observation likelihood of state s, kept as ``log_likelihood`` (log O, up to a
             constant: every update renormalises)
K            normaliser

Equations
---------
eq. 1  B_t(s) = K P(o | s) sum_{s'} T(s, s', a) B_{t-1}(s')
eq. 2  B_t(s) = K sum_{s'} T(s, s', a) B_{t-1}(s')                   (pseudo-MDP)
eq. 3  B_t(s) = K (1 / d(s)) sum_{s'} T(s, s', a) B_{t-1}(s')        (P(o | s) ~ 1 / d)
two cameras: O(s) = (1 / d_1(s)) (1 / d_2(s))                         (Section 5)

Every observation kernel returns log O for a distance vector ``d`` of shape (n,). ``d`` may
hold ``+inf`` for a state with no database image (an incrementally grown space model); such
a state gets the likelihood of the farthest state that has one, i.e. "no information
beyond: not recognised". NaN distances raise ``ValueError``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

from probrob.localization.ell import EllMatrix
from probrob.localization.jit import inverse_likelihood, scale_normalise, scatter_matvec


class ObservationKernel(Enum):
    """Function linking the eigenspace distance to the observation likelihood."""

    INVERSE = "inverse"     # O ~ 1 / d (eq. 3, the paper's)
    GAUSSIAN = "gaussian"   # O ~ exp(-d^2 / (2 sigma^2))
    SOFTMAX = "softmax"     # O = exp(-d / tau) / sum_s exp(-d(s) / tau)


def _check_distances(d: ArrayLike, name: str = "d") -> NDArray[np.float64]:
    d = np.asarray(d, dtype=np.float64)
    if d.ndim != 1 or d.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D distance vector, got shape {d.shape}")
    if np.any(np.isnan(d)):
        raise ValueError(f"{name}: expected distances, got NaN at {np.flatnonzero(np.isnan(d))[:5]}")
    if np.any(d < 0):
        raise ValueError(f"{name}: expected non-negative distances, got min {d.min():g}")
    finite = np.isfinite(d)
    if not finite.all():
        # a state with no database image: as far as the farthest state that has one
        d = np.where(finite, d, d[finite].max() if finite.any() else 1.0)
    return d


def _check_scale(value: float, name: str) -> float:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive number, got {value}")
    return float(value)


def observation_inverse(d: ArrayLike, d_min: float = 1e-6) -> NDArray[np.float64]:
    """log O(s) = -log d(s), the paper's O ~ 1 / d (eq. 3), shape (n,).

    ``d_min`` bounds the likelihood of an exact match (``d = 0`` would make it infinite).
    """
    d = _check_distances(d)
    return -np.log(np.maximum(d, _check_scale(d_min, "d_min")))            # log(1 / d)


def observation_gaussian(d: ArrayLike, sigma: float) -> NDArray[np.float64]:
    """log O(s) = -d(s)^2 / (2 sigma^2), shape (n,) (a Gaussian in eigenspace distance)."""
    d = _check_distances(d)
    return -0.5 * (d / _check_scale(sigma, "sigma")) ** 2


def observation_softmax(d: ArrayLike, temperature: float) -> NDArray[np.float64]:
    """log O(s) = -d(s)/tau - log sum_s' exp(-d(s')/tau), shape (n,); normalised over s."""
    z = -_check_distances(d) / _check_scale(temperature, "temperature")
    return z - logsumexp(z)


def log_observation(d: ArrayLike, kernel: ObservationKernel, scale: float | None = None
                    ) -> NDArray[np.float64]:
    """Dispatch to the kernel: ``scale`` is sigma (Gaussian) or tau (softmax), unused for
    the inverse."""
    if kernel is ObservationKernel.INVERSE:
        return observation_inverse(d)
    if kernel is ObservationKernel.GAUSSIAN:
        return observation_gaussian(d, scale)
    if kernel is ObservationKernel.SOFTMAX:
        return observation_softmax(d, scale)
    raise ValueError(f"kernel: expected an ObservationKernel, got {kernel!r}")


def observation_likelihood(d: ArrayLike, kernel: ObservationKernel, scale: float | None = None,
                           d_min: float = 1e-6) -> NDArray[np.float64]:
    """O(s) up to a constant factor, in linear space, shape (n,): :func:`log_observation`
    without its logs, for :func:`belief_step_linear`.

    INVERSE is ``1 / max(d, d_min)`` (eq. 3) in one compiled pass with the same checks and
    the same ``inf`` rule as :func:`observation_inverse`, no ``log`` and no ``exp``; the
    Gaussian and the softmax are ``exp(log O - max log O)`` (largest value 1).
    """
    if kernel is ObservationKernel.INVERSE:
        x = np.ascontiguousarray(d, dtype=np.float64)
        if x.ndim != 1 or x.size == 0:
            raise ValueError(f"d: expected a non-empty 1-D distance vector, got shape {x.shape}")
        out = np.empty(x.size)
        code = inverse_likelihood(x, _check_scale(d_min, "d_min"), out)
        if code:
            _check_distances(x)                        # raises the message of the log form
        return out
    log_o = log_observation(d, kernel, scale)
    return np.exp(log_o - log_o.max())


def two_camera_log_likelihood(log_o1: ArrayLike, log_o2: ArrayLike) -> NDArray[np.float64]:
    """log O(s) = log O_1(s) + log O_2(s): the product of both cameras' likelihoods
    (Section 5; with the inverse kernel, (1 / d_1)(1 / d_2))."""
    a, b = np.asarray(log_o1, dtype=np.float64), np.asarray(log_o2, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"log_o1/log_o2: expected two vectors of one shape, got {a.shape}, {b.shape}")
    return a + b


@dataclass(frozen=True)
class KernelFit:
    """Result of :func:`fit_temperature`.

    Attributes
    ----------
    kernel : ObservationKernel
    scale : float
        tau (softmax) or sigma (Gaussian).
    mean_log_likelihood : float
        Mean log P(true state | d) at ``scale``, over the fitting observations.
    n_observations : int
    """

    kernel: ObservationKernel
    scale: float
    mean_log_likelihood: float
    n_observations: int


def fit_temperature(distances: ArrayLike, true_states: ArrayLike,
                    kernel: ObservationKernel = ObservationKernel.SOFTMAX) -> KernelFit:
    """Fit the kernel's scale by maximising the likelihood of the true states.

    For each observation ``i`` the kernel, normalised over the states, gives
    ``P(s | d_i) = O_i(s) / sum_s' O_i(s')``; the scale maximises
    ``(1/N) sum_i log P(true_i | d_i)`` (a one-dimensional search over log scale).

    Parameters
    ----------
    distances : array_like of shape (n_observations, n_states)
        e.g. :meth:`EigenspaceModel.leave_one_out_distances` (several images per state) or
        the distances of a second image base (the paper's test base) to the database.
    true_states : array_like of int of shape (n_observations,)
    kernel : ObservationKernel, default SOFTMAX
        SOFTMAX (tau) or GAUSSIAN (sigma).

    Returns
    -------
    KernelFit
    """
    D = np.asarray(distances, dtype=np.float64)
    t = np.asarray(true_states).reshape(-1)
    if D.ndim != 2 or t.shape != (D.shape[0],) or not np.issubdtype(t.dtype, np.integer) \
            or t.min() < 0 or t.max() >= D.shape[1]:
        raise ValueError(f"distances/true_states: expected (n_obs, n_states) and n_obs state "
                         f"indices, got {D.shape}, {t.shape}")
    D = np.stack([_check_distances(row, "distances") for row in D])
    keep = np.isfinite(np.asarray(distances, dtype=np.float64)[np.arange(t.size), t])
    if not keep.any():
        raise ValueError("distances: every true state has distance inf (no image left)")
    D, t = D[keep], t[keep]
    if kernel is ObservationKernel.SOFTMAX:
        def energy(scale): return D / scale
    elif kernel is ObservationKernel.GAUSSIAN:
        def energy(scale): return 0.5 * (D / scale) ** 2
    else:
        raise ValueError(f"kernel: expected SOFTMAX or GAUSSIAN, got {kernel!r}")

    def mean_loglik(log_scale: float) -> float:
        z = -energy(np.exp(log_scale))
        return float(np.mean(z[np.arange(t.size), t] - logsumexp(z, axis=1)))

    pos = D[D > 0]
    lo, hi = np.log(pos.min() if pos.size else 1e-6) - 3, np.log(D.max() + 1e-12) + 3
    res = minimize_scalar(lambda u: -mean_loglik(u), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-4})
    return KernelFit(kernel, float(np.exp(res.x)), -float(res.fun), int(t.size))


# -- belief kernels --------------------------------------------------------------------------
def belief_predict(log_belief: ArrayLike, T_a: sp.spmatrix) -> NDArray[np.float64]:
    """log of sum_{s'} T(s, s', a) B_{t-1}(s') (the prediction of eqs. 1-3), shape (n,).

    Log-space safe: ``B = exp(log_b - max)`` is summed through the sparse ``T_a`` and the
    maximum added back, so beliefs of -1e4 in log do not underflow. ``T_a[s', s]`` is
    row-stochastic, so the result is normalised if the input is.

    Per-state loop this replaces (what a histogram belief does)::

        for s in states: p[s] = sum(T[s2, s] * B[s2] for s2 in states)
    """
    lb = np.asarray(log_belief, dtype=np.float64)
    m = lb.max()
    if not np.isfinite(m):
        raise ValueError(f"log_belief: expected a normalised log-belief, got max {m}")
    b = np.exp(lb - m)                                   # B(s') / max B
    with np.errstate(divide="ignore"):
        return np.log(T_a.T @ b) + m                     # log sum_{s'} T(s, s', a) B(s')


def mix_uniform(log_belief: ArrayLike, eps: float) -> NDArray[np.float64]:
    """log of ``(1 - eps) B(s) + eps / n`` for a normalised log-belief, shape (n,).

    The kidnapped robot's prediction (Thrun, Burgard & Fox, *Probabilistic Robotics*,
    Section 8.3.5): no state falls below ``eps / n``, so a few observations can move the
    belief anywhere. ``eps = 0`` returns the belief.
    """
    lb = np.asarray(log_belief, dtype=np.float64)
    if not 0.0 <= eps < 1.0:
        raise ValueError(f"eps: expected a number in [0, 1), got {eps!r}")
    if eps == 0.0:
        return lb.copy()
    return np.logaddexp(lb + np.log1p(-eps), np.log(eps / lb.size))


def belief_update(log_prior: ArrayLike, log_likelihood: ArrayLike) -> NDArray[np.float64]:
    """log B_t(s) = log K + log O(s) + log prior(s), shape (n,).

    Raises
    ------
    ValueError
        Shapes differ, NaN, or the observation gives zero probability to every state the
        prior allows.
    """
    lp, ll = np.asarray(log_prior, dtype=np.float64), np.asarray(log_likelihood, dtype=np.float64)
    if lp.shape != ll.shape or lp.ndim != 1:
        raise ValueError(f"log_likelihood: expected shape {lp.shape}, got {ll.shape}")
    if np.isnan(ll).any() or (ll == np.inf).any():
        raise ValueError("log_likelihood: expected values in [-inf, inf), got NaN or +inf")
    log_post = lp + ll                                   # O(s) * prior(s)
    log_k = logsumexp(log_post)                          # 1 / K
    if not np.isfinite(log_k):
        raise ValueError("log_likelihood: zero likelihood for every state the prior allows")
    return log_post - log_k


def belief_step(log_belief: ArrayLike, T_a: sp.spmatrix, log_likelihood: ArrayLike
                ) -> NDArray[np.float64]:
    """Predict then update in one pass (eq. 1), shape (n,): the fast path.

    ``B = exp(log_b - max)``, ``P = T_a^T B``, ``P O / max O``, normalise, one log: one exp
    of the belief, one of the likelihood and one log, instead of two of each.
    """
    lb, ll = np.asarray(log_belief, dtype=np.float64), np.asarray(log_likelihood, dtype=np.float64)
    if lb.shape != ll.shape or np.isnan(ll).any() or (ll == np.inf).any():
        raise ValueError(f"log_likelihood: expected finite or -inf values of shape {lb.shape}")
    post = (T_a.T @ np.exp(lb - lb.max())) * np.exp(ll - ll.max())   # sum T B * O, scaled
    total = post.sum()                                                # 1 / K, scaled
    if not total > 0:
        raise ValueError("log_likelihood: zero likelihood for every state the prior allows")
    with np.errstate(divide="ignore"):
        return np.log(post / total)


def _scatter(T_a, b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T_a^T b`` (sum_{s'} T(s, s', a) b(s')): the compiled loop on a CSR ``T_a`` or its
    :class:`~probrob.localization.ell.EllMatrix`, in the order of scipy's ``T_a.T @ b``
    (bit for bit); any other matrix through scipy/numpy."""
    if isinstance(T_a, EllMatrix):
        return T_a.transposed_matvec(b)
    if sp.issparse(T_a) and T_a.format == "csr" and T_a.dtype == np.float64:
        return scatter_matvec(T_a.indptr, T_a.indices, T_a.data, b, np.empty(T_a.shape[1]))
    return np.asarray(T_a.T @ b, dtype=np.float64).reshape(-1)


def _check_linear(belief: ArrayLike, T_a, name: str) -> NDArray[np.float64]:
    b = np.ascontiguousarray(belief, dtype=np.float64)
    if b.ndim != 1 or b.size == 0 or T_a.shape != (b.size, b.size):
        raise ValueError(f"{name}: expected a vector of shape ({T_a.shape[0]},), got {b.shape}")
    if not (b.min() >= 0 and b.max() < np.inf):          # also False for NaN
        raise ValueError(f"{name}: expected finite non-negative probabilities, got range "
                         f"[{b.min()}, {b.max()}]")
    return b


def belief_predict_linear(belief: ArrayLike, T_a: sp.spmatrix) -> NDArray[np.float64]:
    """sum_{s'} T(s, s', a) B_{t-1}(s') in linear space (eq. 2), normalised, shape (n,).

    :func:`belief_predict` without the ``exp`` and ``log`` per state: ``belief`` holds
    probabilities (any positive scale), the result sums to one.
    """
    b = _check_linear(belief, T_a, "belief")
    out = _scatter(T_a, b)                                  # sum_{s'} T B
    if not scale_normalise(out, out, False) > 0:            # K
        raise ValueError("belief: expected a positive total probability, got zero")
    return out


def belief_step_linear(belief: ArrayLike, T_a: sp.spmatrix, likelihood: ArrayLike
                       ) -> NDArray[np.float64]:
    """Predict then update in linear space (eq. 1): B_t = K O (T_a^T B_{t-1}), shape (n,).

    The fast path of the estimators: no ``exp`` or ``log`` per state, one compiled pass for
    the sparse product and one for ``* O``, the sum and ``* K``. ``belief`` and
    ``likelihood`` are probabilities and likelihoods (not logs), each up to a positive
    factor; the result sums to one. A belief kept in linear space loses states whose
    probability falls below 1e-308 of the total, as :func:`belief_step` loses those below
    e^-745 of the largest.

    Raises
    ------
    ValueError
        Negative or NaN entries, wrong shapes, or a zero likelihood for every state the
        prediction allows.
    """
    b = _check_linear(belief, T_a, "belief")
    o = np.ascontiguousarray(likelihood, dtype=np.float64)
    if o.shape != b.shape or not o.min() >= 0:
        raise ValueError(f"likelihood: expected non-negative values of shape {b.shape}")
    out = _scatter(T_a, b)                                  # sum_{s'} T B
    if not scale_normalise(out, o, True) > 0:               # K O(s) (...)
        raise ValueError("likelihood: zero likelihood for every state the prior allows")
    return out


def belief_update_dense(log_belief: ArrayLike, log_transition: ArrayLike,
                        log_likelihood: ArrayLike) -> NDArray[np.float64]:
    """One POMDP belief update in log space (eq. 1), dense form, for reading and tests.

    B_t(s) = K * O(s) * sum_{s'} T(s, s', a) * B_{t-1}(s'), with
    ``log_transition[s, s'] = log T(s, s', a) = log P(s | s', a)``, shape (n, n)
    (the transpose of the stored ``T_a``).
    """
    log_belief = np.asarray(log_belief, dtype=np.float64)
    log_prior = logsumexp(np.asarray(log_transition) + log_belief[None, :], axis=1)  # sum T B
    log_post = log_prior + np.asarray(log_likelihood)                                  # * O(s)
    return log_post - logsumexp(log_post)                                              # * K


def two_camera_belief_update(log_belief: ArrayLike, T_a, d1: ArrayLike, d2: ArrayLike,
                            d_min: float = 1e-6) -> NDArray[np.float64]:
    """One POMDP step with two cameras (eqs. 1 and 3): the update the
    :class:`~probrob.localization.TwoCameraPOMDPLocalizer` makes, as one function.

    log B_t(s) = log K - log d_1(s) - log d_2(s) + log sum_{s'} T(s, s', a) B_{t-1}(s').

    Parameters
    ----------
    log_belief : array_like of shape (n,)
        log B_{t-1}; may hold ``-inf``, need not be normalised.
    T_a : ndarray or scipy.sparse matrix of shape (n, n)
        ``T_a[s', s] = P(s | s', a)``, rows sum to one.
    d1, d2 : array_like of shape (n,)
        Eigenspace distances of the forward and the side camera's image to every state.
    d_min : float, default 1e-6
        Distances are clipped below at ``d_min`` (``1 / 0`` is not a likelihood).

    Returns
    -------
    ndarray of shape (n,)
        log B_t, normalised.
    """
    lb = np.asarray(log_belief, dtype=np.float64)
    if lb.ndim != 1 or lb.size == 0 or np.isnan(lb).any():
        raise ValueError(f"log_belief: expected a non-empty 1-D vector without NaN, got "
                         f"shape {lb.shape}")
    if not sp.issparse(T_a):
        T_a = np.asarray(T_a, dtype=np.float64)
    if T_a.shape != (lb.size, lb.size):
        raise ValueError(f"T_a: expected shape ({lb.size}, {lb.size}), got {T_a.shape}")
    log_o = two_camera_log_likelihood(observation_inverse(d1, d_min),      # log 1/d_1
                                      observation_inverse(d2, d_min))      # + log 1/d_2
    return belief_update(belief_predict(lb, T_a), log_o)                   # K O1 O2 sum T B
