"""Entropy of the multi-view RBPF's belief, in nats (the next-best view's objective).

The belief ``P(T, R) = sum_m w_m delta(T - T_m) P_m(R)`` (:class:`~probrob.tracking.RBPFBelief`):

* orientation: the discrete entropy of the marginal histogram over the grid's bins,
  ``H_R = -sum_j p_j log p_j``, ``p_j = sum_m w_m P_m(R_j)`` (uniform: ``log N``; one bin: 0);
* translation: the Gaussian fit of the weighted particles, discretised into cubes of side
  ``delta`` (``translation_resolution_m``, 1 mm) so that it is a number of nats like H_R:
  ``H_T = 1/2 log det(2 pi e Sigma) - 3 log delta``, with ``Sigma`` the weighted covariance
  plus ``delta^2 / 12`` (the cube's own variance; it keeps a collapsed cloud finite);
* the total ``H = H_R + H_T`` (both parts are reported).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.tracking.belief import RBPFBelief

__all__ = ["TRANSLATION_RESOLUTION_M", "histogram_entropy", "translation_entropy", "BeliefEntropy",
           "belief_entropy"]

TRANSLATION_RESOLUTION_M = 1e-3


def histogram_entropy(p: ArrayLike) -> float:
    """Discrete entropy of a histogram (normalised here), nats: ``-sum_j p_j log p_j``.

    ``0 log 0 = 0``. Uniform over N bins gives ``log N``, one bin 0.
    """
    a = np.asarray(p, dtype=np.float64).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0) or not a.sum() > 0:
        raise ValueError("p: expected a non-empty histogram of finite non-negative values "
                         "with a positive sum")
    a = a / a.sum()
    nz = a[a > 0]
    return float(-np.sum(nz * np.log(nz)))


def _histogram_entropies(p: NDArray) -> NDArray[np.float64]:
    """Row-wise :func:`histogram_entropy` of non-negative rows (S, N), no checks."""
    a = np.asarray(p, dtype=np.float64)
    a = a / a.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a > 0, a * np.log(a), 0.0)
    return -t.sum(axis=1)


def translation_entropy(translations: ArrayLike, weights: ArrayLike | None = None, *,
                        resolution_m: float = TRANSLATION_RESOLUTION_M) -> float:
    """Entropy (nats) of the Gaussian fit of weighted translation particles, in cubes of
    side ``resolution_m``:

        H_T = 1/2 log det(2 pi e Sigma) - 3 log delta,   Sigma = Cov_w(T) + delta^2/12 I

    Parameters
    ----------
    translations : array_like of shape (M, 3)
    weights : array_like of shape (M,), optional
        Normalised here (uniform if omitted).
    resolution_m : float
        delta, metres.
    """
    if weights is not None and np.ndim(weights) != 1:
        raise ValueError(f"weights: expected shape (M,), got {np.shape(weights)}")
    return float(_translation_entropies(translations, weights, resolution_m)[0])


def _translation_entropies(translations: ArrayLike, weights: ArrayLike | None,
                           resolution_m: float) -> NDArray[np.float64]:
    t = np.asarray(translations, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 3 or not np.all(np.isfinite(t)):
        raise ValueError(f"translations: expected finite values of shape (M, 3), got {t.shape}")
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise ValueError(f"resolution_m: expected a positive length, got {resolution_m!r}")
    w = np.full(t.shape[0], 1.0 / t.shape[0]) if weights is None else \
        np.asarray(weights, dtype=np.float64)
    w = np.atleast_2d(w)
    if w.shape[1] != t.shape[0] or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights: expected {t.shape[0]} non-negative weights per row, got "
                         f"shape {np.shape(weights)}")
    w = w / w.sum(axis=1, keepdims=True)
    mean = w @ t                                                    # (S, 3)
    d = t[None] - mean[:, None]                                     # (S, M, 3)
    cov = np.einsum("sm,smi,smj->sij", w, d, d)                     # Cov_w(T)
    cov += np.eye(3) * resolution_m ** 2 / 12.0                     # + delta^2 / 12 I
    _, logdet = np.linalg.slogdet(2 * np.pi * np.e * cov)
    return 0.5 * logdet - 3.0 * np.log(resolution_m)


@dataclass(frozen=True)
class BeliefEntropy:
    """Entropy of a belief in nats: orientation (discrete), translation (Gaussian fit)."""

    orientation: float
    translation: float

    @property
    def total(self) -> float:
        return self.orientation + self.translation


def belief_entropy(belief: RBPFBelief, *, resolution_m: float = TRANSLATION_RESOLUTION_M
                   ) -> BeliefEntropy:
    """:class:`BeliefEntropy` of an :class:`RBPFBelief` (see the module docstring)."""
    if not isinstance(belief, RBPFBelief):
        raise ValueError(f"belief: expected an RBPFBelief, got {type(belief).__name__}")
    return BeliefEntropy(histogram_entropy(belief.marginal_histogram()),
                         translation_entropy(belief.translations, belief.weights,
                                             resolution_m=resolution_m))
