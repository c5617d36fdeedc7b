"""The Rao-Blackwellised belief: translation particles, each with an orientation histogram.

    P(T, R | Z_1:t) = sum_m w_m delta(T - T_m) P_m(R)

State vector of the estimate: ``(t, rotvec)`` (metres, radians), ``T^{cr}_{o}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation
from scipy.special import logsumexp

from probrob.core.weights import normalize_log_weights
from probrob.tracking.rotations import RotationGrid

__all__ = ["RBPFBelief"]

N_COV_BINS = 512   # bins of the marginal histogram used for the orientation covariance


def _frozen(a: ArrayLike, dtype) -> NDArray:
    if isinstance(a, np.ndarray) and a.dtype == dtype and not a.flags.writeable:
        return a                                  # already a value: share, do not copy
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


class _BinMatrices:
    """An indexable view of :meth:`RBPFBelief.bin_matrices`."""

    def __init__(self, belief: "RBPFBelief"):
        self._belief = belief

    def __getitem__(self, index) -> NDArray[np.float64]:
        return self._belief.bin_matrices(index)


@dataclass(frozen=True, eq=False)
class RBPFBelief:
    """M translation particles with log-weights and one orientation histogram each.

    Parameters
    ----------
    translations : array_like of shape (M, 3)
        T_m in the robot-camera frame, metres.
    log_weights : array_like of shape (M,)
        Normalised on construction.
    histograms : array_like of shape (M, n_rotations)
        P_m(R) over ``grid`` (rows sum to one), float32.
    origins : array_like of int, shape (M,)
        Index into ``origin_names`` of the camera each particle came from.
    grid : RotationGrid
    origin_names : tuple of str
    rotation : array_like of shape (4,) or None
        The fused orientation estimate E(R_t) (quaternion), propagated by predict.
    observed : bool
        Whether the last update had a view of the object.
    info : mapping
        What the last update found (fusion case, modality tests, cameras used).
    frame_left, frame_right : ndarray of shape (3, 3), optional
        The histograms' frame: bin k stands for the orientation ``frame_left R_k
        frame_right``. The motion model composes the camera's and the object's rotations
        into these exactly instead of moving mass between bins (a nearest-bin transport
        would round every small step away). Identity when omitted.
    """

    translations: NDArray[np.float64]
    log_weights: NDArray[np.float64]
    histograms: NDArray[np.float32]
    origins: NDArray[np.intp]
    grid: RotationGrid
    origin_names: tuple = ()
    rotation: NDArray[np.float64] | None = None
    observed: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)
    frame_left: NDArray[np.float64] | None = None
    frame_right: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.translations, dtype=np.float64)
        if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] == 0 or not np.all(np.isfinite(t)):
            raise ValueError(f"translations: expected finite values of shape (M, 3), got {t.shape}")
        M, N = t.shape[0], self.grid.n_rotations
        lw, _ = normalize_log_weights(np.asarray(self.log_weights, dtype=np.float64))
        if lw.shape != (M,):
            raise ValueError(f"log_weights: expected shape ({M},), got {lw.shape}")
        h = np.asarray(self.histograms)
        if h.shape != (M, N):
            raise ValueError(f"histograms: expected shape ({M}, {N}), got {h.shape}")
        o = np.asarray(self.origins, dtype=np.intp)
        if o.shape != (M,):
            raise ValueError(f"origins: expected shape ({M},), got {o.shape}")
        object.__setattr__(self, "translations", _frozen(t, np.float64))
        object.__setattr__(self, "log_weights", _frozen(lw, np.float64))
        object.__setattr__(self, "histograms", _frozen(h, np.float32))
        object.__setattr__(self, "origins", _frozen(o, np.intp))
        if self.rotation is not None:
            object.__setattr__(self, "rotation", _frozen(self.rotation, np.float64))
        object.__setattr__(self, "info", dict(self.info))
        for name in ("frame_left", "frame_right"):
            F = np.eye(3) if getattr(self, name) is None else getattr(self, name)
            object.__setattr__(self, name, _frozen(F, np.float64))

    # -- bins <-> orientations ---------------------------------------------------------------
    def bin_matrices(self, index) -> NDArray[np.float64]:
        """The orientations ``frame_left R_k frame_right`` that bins ``index`` stand for."""
        return self.frame_left @ self.grid.matrices(np.asarray(index)) @ self.frame_right

    @property
    def bins(self) -> "_BinMatrices":
        """``bins[index]`` is ``bin_matrices(index)``: the ``grid_matrices`` argument of the
        expectation kernels, computed only for the bins they ask for."""
        return _BinMatrices(self)

    def bin_of(self, rotation) -> int:
        """The bin that stands for ``rotation``: nearest(frame_left' R frame_right')."""
        R = rotation.as_matrix() if isinstance(rotation, Rotation) else np.asarray(rotation)
        return int(np.asarray(self.grid.nearest(self.frame_left.T @ R @ self.frame_right.T)
                              ).reshape(-1)[0])

    # -- sizes and weights -----------------------------------------------------------------
    @property
    def dim(self) -> int:
        return 6

    @property
    def n(self) -> int:
        return self.translations.shape[0]

    @property
    def weights(self) -> NDArray[np.float64]:
        return np.exp(self.log_weights)

    def marginal_histogram(self) -> NDArray[np.float64]:
        """R_{i,j,k,t} = sum_m w_m P_m(R_{i,j,k}), shape (n_rotations,), sums to one.

        Computed once per belief (a read-only array; the filter hands over the one its
        update computed)."""
        cached = self.__dict__.get("_marginal")
        if cached is not None:
            return cached
        p = self.weights.astype(np.float32) @ self.histograms
        p = p.astype(np.float64)
        p /= p.sum()
        self._set_marginal(p)
        return p

    def _set_marginal(self, marginal: NDArray[np.float64]) -> None:
        """Store R_{i,j,k,t} (the caller's, computed from these weights and histograms)."""
        m = np.asarray(marginal, dtype=np.float64)
        if m.shape != (self.grid.n_rotations,):
            raise ValueError(f"marginal: expected shape ({self.grid.n_rotations},), got {m.shape}")
        m.setflags(write=False)
        self.__dict__["_marginal"] = m                # frozen: bypass __setattr__, not a field

    def orientation(self) -> Rotation:
        """The fused orientation estimate, else the best bin of the marginal histogram."""
        if self.rotation is not None:
            return Rotation.from_quat(np.array(self.rotation))
        return Rotation.from_matrix(self.bin_matrices(int(np.argmax(self.marginal_histogram()))))

    # -- moments ---------------------------------------------------------------------------
    def translation_mean(self) -> NDArray[np.float64]:
        return self.weights @ self.translations

    def translation_cov(self) -> NDArray[np.float64]:
        d = self.translations - self.translation_mean()
        return (self.weights[:, None] * d).T @ d

    def orientation_cov(self, reference: Rotation | None = None) -> NDArray[np.float64]:
        """Covariance of log(R_ref' R) over the ``N_COV_BINS`` heaviest bins, rad^2 (3, 3)."""
        ref = self.orientation() if reference is None else reference
        p = self.marginal_histogram()
        k = min(N_COV_BINS, p.size)
        top = np.argpartition(-p, k - 1)[:k]
        w = p[top] / p[top].sum()
        phi = (ref.inv() * Rotation.from_matrix(self.bin_matrices(top))).as_rotvec()
        return (w[:, None] * phi).T @ phi

    def mean(self) -> NDArray[np.float64]:
        """``(weighted mean translation, rotvec of the orientation estimate)``, shape (6,)."""
        return np.concatenate([self.translation_mean(), self.orientation().as_rotvec()])

    def cov(self) -> NDArray[np.float64]:
        """Block-diagonal (6, 6): translation covariance, orientation tangent covariance."""
        out = np.zeros((6, 6))
        out[:3, :3] = self.translation_cov()
        out[3:, 3:] = self.orientation_cov()
        return out

    def spread(self) -> float:
        return float(np.sqrt(max(np.trace(self.cov()), 0.0)))

    # -- densities -------------------------------------------------------------------------
    def orientation_log_prob(self, rotation) -> float:
        """log R_{i,j,k,t} of the bin of ``rotation`` plus ``log n_rotations``: the log density
        with respect to the normalised Haar measure (0 for a uniform histogram), bins taken
        as of equal volume. The paper's "log likelihood of the ground-truth orientation"."""
        k = self.bin_of(rotation if isinstance(rotation, Rotation)
                        else Rotation.from_matrix(np.asarray(rotation)) if np.shape(rotation) == (3, 3)
                        else Rotation.from_quat(np.array(rotation)))
        p = float(self.marginal_histogram()[k])
        return float(np.log(p) + np.log(self.grid.n_rotations)) if p > 0 else float("-inf")

    def _bandwidth(self) -> NDArray[np.float64]:
        ess = 1.0 / np.sum(self.weights ** 2)
        sd = np.sqrt(np.maximum(np.diag(self.translation_cov()), 0.0))
        return np.maximum(sd * ess ** (-1.0 / 7.0), 1e-4)    # Scott's rule, d = 3

    def log_prob(self, state: ArrayLike) -> float:
        """Log density at ``(t, rotvec)``: a Gaussian kernel estimate over the translation
        particles times each particle's histogram density at the rotation's bin,

            log sum_m w_m N(t; T_m, diag h^2) P_m(bin(R)) n_rotations
        """
        s = np.array(state, dtype=np.float64).reshape(-1)
        if s.shape != (6,) or not np.all(np.isfinite(s)):
            raise ValueError(f"state: expected 6 finite values (t, rotvec), got {np.shape(state)}")
        h = self._bandwidth()
        z = (self.translations - s[:3]) / h
        log_k = -0.5 * np.sum(z * z, axis=1) - np.sum(np.log(h)) - 1.5 * np.log(2 * np.pi)
        k = self.bin_of(Rotation.from_rotvec(s[3:]))
        col = self.histograms[:, k].astype(np.float64)
        with np.errstate(divide="ignore"):
            log_r = np.log(col) + np.log(self.grid.n_rotations)
        return float(logsumexp(self.log_weights + log_k + log_r))

    def is_normalized(self, atol: float = 1e-6) -> bool:
        rows = self.histograms.sum(axis=1, dtype=np.float64)
        return bool(abs(logsumexp(self.log_weights)) < 1e-9
                    and np.all(np.abs(rows - 1.0) < max(atol, 1e-4)))
