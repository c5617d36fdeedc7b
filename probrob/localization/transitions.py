"""Transition model T[s' | s, a], estimated from executions of the robot's moves.

The paper takes T from "data from various real robots" (Section 6); here it is estimated
from samples ``(s, a, s')`` of executed moves (the PyBullet robot, or the pure-numpy
:class:`~probrob.localization.executor.NoisyGridExecutor` in tests), never typed in.

Estimate (posterior mean under a Dirichlet prior that puts ``alpha`` pseudo-counts on the
nominal successor ``nu(s, a)``)::

    T[s' | s, a] = (N(s, a, s') + alpha * [s' == nu(s, a)]) / (N(s, a) + alpha)

``alpha`` pulls rarely tried pairs towards the nominal move; a pair ``(s, a)`` never tried
(``N(s, a) = 0``) is an error unless asked for (:class:`Unseen`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from os import PathLike
from typing import Iterable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from probrob.localization.ell import EllMatrix
from probrob.localization.states import ACTIONS, Action, GridStateSpace

_FORMAT = "probrob.localization.TransitionModel/1"


class Unseen(Enum):
    """What :func:`estimate_transitions` does with a pair ``(s, a)`` that has no sample."""

    RAISE = "raise"
    NOMINAL = "nominal"  # T[. | s, a] = one-hot on the nominal successor


@dataclass(frozen=True, eq=False)
class TransitionModel:
    """Row-stochastic transition matrices, one per action.

    Attributes
    ----------
    state_space : GridStateSpace
    matrices : tuple of scipy.sparse.csr_matrix of shape (n_states, n_states)
        ``matrices[i][s, s'] = T[s' | s, ACTIONS[i]]``; every row sums to one.
    counts : tuple of scipy.sparse.csr_matrix of int64 of shape (n_states, n_states)
        The sample counts ``N(s, a, s')`` the estimate came from (zeros when built from
        exact probabilities).
    alpha : float
        Dirichlet pseudo-count on the nominal successor.
    """

    state_space: GridStateSpace
    matrices: tuple[sp.csr_matrix, ...]
    counts: tuple[sp.csr_matrix, ...]
    alpha: float = 0.0

    def __post_init__(self) -> None:
        n = self.state_space.n_states
        if len(self.matrices) != len(ACTIONS) or len(self.counts) != len(ACTIONS):
            raise ValueError(f"matrices/counts: expected one per action {len(ACTIONS)}")
        mats = []
        for a, m in zip(ACTIONS, self.matrices):
            m = sp.csr_matrix(m, dtype=np.float64)
            if m.shape != (n, n):
                raise ValueError(f"matrices[{a.value}]: expected shape ({n}, {n}), got {m.shape}")
            if m.nnz and (not np.all(np.isfinite(m.data)) or m.data.min() < 0):
                raise ValueError(f"matrices[{a.value}]: expected non-negative finite entries")
            if not np.allclose(np.asarray(m.sum(axis=1)).ravel(), 1.0, atol=1e-9):
                raise ValueError(f"matrices[{a.value}]: expected rows summing to one")
            m.sort_indices()
            mats.append(m)
        object.__setattr__(self, "matrices", tuple(mats))
        object.__setattr__(self, "counts", tuple(sp.csr_matrix(c, dtype=np.int64)
                                                 for c in self.counts))
        # T_a transposed, as CSR, for the prediction sum_{s'} T(s, s', a) B(s'):
        object.__setattr__(self, "_predict_matrices", tuple(m.T.tocsr() for m in mats))
        object.__setattr__(self, "_ell", tuple(EllMatrix.from_matrix(m) for m in mats))

    def __repr__(self) -> str:
        return (f"TransitionModel(n_states={self.state_space.n_states}, alpha={self.alpha}, "
                f"samples={sum(int(c.sum()) for c in self.counts)})")

    @classmethod
    def from_probabilities(cls, state_space: GridStateSpace,
                           matrices: Iterable[sp.spmatrix]) -> "TransitionModel":
        """A model from known probabilities (e.g. an executor's exact ones), no counts."""
        n = state_space.n_states
        zero = sp.csr_matrix((n, n), dtype=np.int64)
        return cls(state_space, tuple(matrices), (zero,) * len(ACTIONS), 0.0)

    def matrix(self, action: Action | str) -> sp.csr_matrix:
        """``T_a[s, s'] = T[s' | s, a]``, shape (n_states, n_states)."""
        return self.matrices[ACTIONS.index(Action.parse(action, "action"))]

    def fast_matrix(self, action: Action | str) -> "EllMatrix | sp.csr_matrix":
        """:meth:`matrix` in the form of the fastest product: its
        :class:`~probrob.localization.ell.EllMatrix` where the rows allow it, else the CSR
        matrix itself (the linear-space kernels take either, with the same result)."""
        i = ACTIONS.index(Action.parse(action, "action"))
        return self.matrices[i] if self._ell[i] is None else self._ell[i]

    def predict_matrix(self, action: Action | str) -> sp.csr_matrix:
        """The transpose of :meth:`matrix` as CSR: ``(T_a^T @ b)[s] = sum_s' T[s|s',a] b[s']``."""
        return self._predict_matrices[ACTIONS.index(Action.parse(action, "action"))]

    def probability(self, state: int, action: Action | str, next_state: int) -> float:
        s = self.state_space.check_state(state)
        s2 = self.state_space.check_state(next_state, "next_state")
        return float(self.matrix(action)[s, s2])

    # -- files --------------------------------------------------------------------------
    def save(self, path: str | PathLike) -> None:
        """Write an ``.npz`` (no pickled objects)."""
        arrays: dict[str, NDArray] = {"format": np.array(_FORMAT), "alpha": np.array(self.alpha)}
        arrays.update(self.state_space.to_arrays())
        for a, m, c in zip(ACTIONS, self.matrices, self.counts):
            for tag, x in (("T", m), ("N", c)):
                arrays[f"{tag}_{a.value}_data"] = x.data
                arrays[f"{tag}_{a.value}_indices"] = x.indices
                arrays[f"{tag}_{a.value}_indptr"] = x.indptr
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | PathLike,
             state_space: GridStateSpace | None = None) -> "TransitionModel":
        """Read a file written by :meth:`save`.

        Raises
        ------
        ValueError
            If it is not a transition model file, or ``state_space`` is given and differs
            from the one the file was made for.
        """
        with np.load(path, allow_pickle=False) as f:
            if "format" not in f or str(f["format"]) != _FORMAT:
                raise ValueError(f"path: {path} is not a {_FORMAT} file")
            space = GridStateSpace.from_arrays(f)
            if state_space is not None and not space.same_as(state_space):
                raise ValueError(f"state_space: the file was made for {space!r}, "
                                 f"got {state_space!r}")
            n = space.n_states

            def csr(tag: str, a: Action, dtype) -> sp.csr_matrix:
                return sp.csr_matrix((f[f"{tag}_{a.value}_data"].astype(dtype),
                                      f[f"{tag}_{a.value}_indices"],
                                      f[f"{tag}_{a.value}_indptr"]), shape=(n, n))

            mats = tuple(csr("T", a, np.float64) for a in ACTIONS)
            counts = tuple(csr("N", a, np.int64) for a in ACTIONS)
            alpha = float(f["alpha"])
        return cls(state_space if state_space is not None else space, mats, counts, alpha)


def _as_sample_arrays(state_space: GridStateSpace, samples) -> tuple[NDArray, NDArray, NDArray]:
    if isinstance(samples, tuple) and len(samples) == 3 and all(
            isinstance(x, np.ndarray) for x in samples):
        s, a, s2 = samples
    else:
        rows = list(samples)
        if rows and any(len(r) != 3 for r in rows):
            raise ValueError("samples: expected (state, action, next_state) triples")
        s = np.array([r[0] for r in rows], dtype=np.int64)
        a = np.array([r[1] for r in rows], dtype=object)
        s2 = np.array([r[2] for r in rows], dtype=np.int64)
    s, s2 = np.asarray(s).reshape(-1), np.asarray(s2).reshape(-1)
    a = np.asarray(a).reshape(-1)
    if not (s.shape == a.shape == s2.shape):
        raise ValueError(f"samples: expected three arrays of equal length, got "
                         f"{s.shape}, {a.shape}, {s2.shape}")
    if s.size == 0:
        raise ValueError("samples: expected at least one (state, action, next_state)")
    for name, x in (("state", s), ("next_state", s2)):
        if not np.issubdtype(x.dtype, np.integer) or x.min() < 0 or x.max() >= state_space.n_states:
            raise ValueError(f"samples: expected {name} indices in [0, {state_space.n_states}), "
                             f"got range [{x.min()}, {x.max()}]")
    if np.issubdtype(a.dtype, np.integer):
        if a.min() < 0 or a.max() >= len(ACTIONS):
            raise ValueError(f"samples: expected action indices in [0, {len(ACTIONS)})")
        ai = a.astype(np.int64)
    else:
        lookup = {}
        ai = np.empty(a.size, dtype=np.int64)
        for i, x in enumerate(a):
            key = x if isinstance(x, Action) else str(x)
            if key not in lookup:
                lookup[key] = ACTIONS.index(Action.parse(x, f"samples[{i}] action"))
            ai[i] = lookup[key]
    return s.astype(np.int64), ai, s2.astype(np.int64)


def estimate_transitions(state_space: GridStateSpace, samples, *, alpha: float = 1.0,
                         unseen: Unseen = Unseen.RAISE) -> TransitionModel:
    """Estimate T[s' | s, a] from executed moves.

    Parameters
    ----------
    state_space : GridStateSpace
    samples : iterable of (int, Action or str, int), or tuple of three ndarrays
        ``(s, a, s_next)`` per execution. The three-array form (actions as indices into
        :data:`~probrob.localization.states.ACTIONS`, or names) is the fast path.
    alpha : float, default 1.0
        Dirichlet pseudo-count on the nominal successor (0: maximum likelihood).
    unseen : Unseen, default Unseen.RAISE
        What to do with a pair ``(s, a)`` without samples.

    Returns
    -------
    TransitionModel

    Raises
    ------
    ValueError
        Bad sample indices or actions, negative ``alpha``, or (with ``Unseen.RAISE``) a pair
        ``(s, a)`` that was never executed; the message says how many and names a few.
    """
    if not (np.isfinite(alpha) and alpha >= 0):
        raise ValueError(f"alpha: expected a non-negative pseudo-count, got {alpha}")
    if not isinstance(unseen, Unseen):
        raise ValueError(f"unseen: expected an Unseen member, got {unseen!r}")
    s, a, s2 = _as_sample_arrays(state_space, samples)
    n = state_space.n_states
    idx = np.arange(n)
    counts, mats = [], []
    for i, action in enumerate(ACTIONS):
        sel = a == i
        # N(s, a, s'): duplicates are summed when converting COO -> CSR.
        N = sp.csr_matrix((np.ones(int(sel.sum()), dtype=np.int64), (s[sel], s2[sel])),
                          shape=(n, n))
        N.sum_duplicates()
        n_sa = np.asarray(N.sum(axis=1)).ravel()
        missing = np.flatnonzero(n_sa == 0)
        if missing.size and unseen is Unseen.RAISE:
            few = [state_space.unravel(int(m)) for m in missing[:5]]
            raise ValueError(f"samples: {missing.size} of {n} states were never executed with "
                             f"action {action.value!r} (e.g. (row, col, heading) {few}); "
                             "sample more or pass unseen=Unseen.NOMINAL")
        a_eff = np.where(n_sa == 0, 1.0, alpha)           # unseen: one-hot on nu(s, a)
        prior = sp.csr_matrix((a_eff, (idx, state_space.successors(action))), shape=(n, n))
        denom = n_sa + a_eff
        if np.any(denom == 0):
            raise ValueError("alpha: with alpha = 0 every (s, a) needs a sample")
        T = sp.diags(1.0 / denom) @ (N.astype(np.float64) + prior)
        T = sp.csr_matrix(T)
        T.eliminate_zeros()
        counts.append(N)
        mats.append(T)
    return TransitionModel(state_space, tuple(mats), tuple(counts), float(alpha))
