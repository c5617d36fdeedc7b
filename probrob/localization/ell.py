"""The prediction's sparse matrix in ELLPACK form: every state's predecessors in one row of
fixed width, for a product whose rows the CPU can overlap.

In CSR, ``(T_a^T b)[s] = sum_{s'} T(s, s', a) b(s')`` is a chain of dependent additions per
state of varying length (six on the noisy forward move); at 3-4 cycles per addition that
chain, not memory, bounds the product (0.8 ms on 80,000 states here). Stored as rows of a
fixed width ``w`` (padded with zero entries, ``0 * b = +0`` changes no sum), the loop over
the width is unrolled and consecutive states' chains overlap: the same sums, added in the
same order as scipy's ``T_a.T @ b`` (each state's predecessors by increasing index), in
0.45 ms. The form is used where the rows are short and even (at most 12 predecessors, at
least half the slots filled); otherwise the CSR product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from probrob.localization.jit import ell_matvec

__all__ = ["EllMatrix"]

_BLOCK = 6          # the unrolled width of ell_matvec; rows are padded to a multiple of it
_MAX_WIDTH = 12


@dataclass(frozen=True, eq=False)
class EllMatrix:
    """``T_a^T`` with each row's entries in ``indices[s]``, ``data[s]`` (zeros padded).

    Attributes
    ----------
    shape : tuple of int
        The shape of ``T_a``.
    indices : ndarray of int32 of shape (n, w)
        Predecessors ``s'`` of each state ``s``, increasing; padding points at ``s``.
    data : ndarray of float64 of shape (n, w)
        ``T(s, s', a)``; 0 in the padding.
    """

    shape: tuple[int, int]
    indices: NDArray[np.int32]
    data: NDArray[np.float64]

    @classmethod
    def from_matrix(cls, T_a: sp.csr_matrix) -> "EllMatrix | None":
        """The form of the row-stochastic ``T_a`` (``T_a[s', s]``), or None where its
        transpose's rows are too long or too uneven for it."""
        TT = sp.csr_matrix(T_a, dtype=np.float64).T.tocsr()
        TT.sort_indices()
        n = TT.shape[0]
        lengths = np.diff(TT.indptr)
        width = -(-int(lengths.max(initial=0)) // _BLOCK) * _BLOCK
        if n == 0 or width == 0 or width > _MAX_WIDTH or TT.nnz < 0.5 * n * width:
            return None
        slot = np.arange(TT.nnz) - np.repeat(TT.indptr[:-1], lengths)
        rows = np.repeat(np.arange(n), lengths)
        indices = np.repeat(np.arange(n, dtype=np.int32)[:, None], width, axis=1)
        data = np.zeros((n, width))
        indices[rows, slot] = TT.indices
        data[rows, slot] = TT.data
        for a in (indices, data):
            a.setflags(write=False)
        return cls((int(T_a.shape[0]), int(T_a.shape[1])), indices, data)

    def transposed_matvec(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``T_a^T b``, shape (n,), bit for bit as scipy computes it (``b`` finite)."""
        return ell_matvec(self.indices, self.data, b, np.empty(self.shape[1]))
