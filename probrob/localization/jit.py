"""Numba-compiled inner loops of the grid POMDP step (used by :mod:`~probrob.localization.kernels`
and the estimator classes).

On 80,000 states a float64 belief is 640 kB; a numpy pass per operation (exp, matvec, log,
max, sum, divide, the checks) streams it through memory once per operation and, on a CPU
without AVX-512, spends 5-7 ns per element in every ``exp`` and ``log`` (numpy's float64
transcendentals are vectorised for AVX-512 only). These loops do the step in linear space
(no ``exp`` or ``log`` per state) and in two passes:

* :func:`scatter_matvec` -- ``out = T_a^T b`` from the CSR arrays of the row-stochastic
  ``T_a`` (row ``s'`` = where the move starts), the loop of scipy's CSC matrix-vector
  product: for each ``s'`` in order, ``out[s] += T_a[s', s] b[s']``. The sums are therefore
  added in the same order as ``T_a.T @ b``, bit for bit.
* :func:`ell_matvec` -- the same product from the ELLPACK form of
  :class:`~probrob.localization.ell.EllMatrix` (fixed-width rows, the same order).
* :func:`scale_normalise` -- ``out *= o`` (optional), the sum, and ``out /= sum``.
* :func:`inverse_likelihood` -- ``O = 1 / max(d, d_min)`` with the checks of
  :func:`~probrob.localization.kernels.observation_inverse` (NaN and negative distances
  reported, ``inf`` replaced by the largest finite distance) in two passes.
* :func:`eigenspace_distances` -- ``||w - w_j||`` for every database vector in one pass
  over the (n_images, k) float32 database (9.6 MB at 80,000 x 30: the step's memory-bound
  part), in numpy's summation order.
* :func:`weighted_pose_cov` -- the belief's covariance about one state, heading
  differences wrapped, in one pass.

Every kernel releases the GIL and is cached on disk by numba after its first compilation.
No fast-math: every value is the IEEE result of the written expression.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["scatter_matvec", "ell_matvec", "scale_normalise", "inverse_likelihood", "eigenspace_distances",
           "weighted_pose_cov"]

_OPTS = dict(nogil=True, cache=True, boundscheck=False, error_model="numpy")


@njit(**_OPTS)
def scatter_matvec(indptr, indices, data, b, out):
    """``out[s] = sum_{s'} data[s', s] b[s']`` (``T_a^T b``) from ``T_a``'s CSR arrays.

    ``out`` is overwritten. States ``s'`` with ``b[s'] == 0`` are skipped (their products
    are zeros; adding them changes no sum).
    """
    out[:] = 0.0
    for s0 in range(b.size):
        bs = b[s0]
        if bs == 0.0:
            continue
        for k in range(indptr[s0], indptr[s0 + 1]):
            out[indices[k]] += data[k] * bs
    return out


@njit(**_OPTS)
def ell_matvec(indices, data, b, out):
    """``out[s] = sum_j data[s, j] b[indices[s, j]]`` for an (n, w) ELLPACK matrix, ``w`` a
    multiple of 6, each row added from ``j = 0`` in order (six terms unrolled per block, so
    that consecutive rows' addition chains overlap)."""
    w = indices.shape[1]
    for s in range(out.size):
        acc = 0.0
        for j in range(0, w, 6):
            acc += data[s, j] * b[indices[s, j]]
            acc += data[s, j + 1] * b[indices[s, j + 1]]
            acc += data[s, j + 2] * b[indices[s, j + 2]]
            acc += data[s, j + 3] * b[indices[s, j + 3]]
            acc += data[s, j + 4] * b[indices[s, j + 4]]
            acc += data[s, j + 5] * b[indices[s, j + 5]]
        out[s] = acc
    return out


@njit(**_OPTS)
def scale_normalise(out, o, use_o):
    """``out *= o`` where ``use_o``, then ``out /= sum(out)``; returns the sum before the
    division (0.0 and ``out`` unchanged after the product if the sum is not positive)."""
    total = 0.0
    if use_o:
        for s in range(out.size):
            v = out[s] * o[s]
            out[s] = v
            total += v
    else:
        for s in range(out.size):
            total += out[s]
    if not total > 0.0:
        return total
    inv = 1.0 / total
    for s in range(out.size):
        out[s] *= inv
    return total


@njit(**_OPTS)
def inverse_likelihood(d, d_min, out):
    """``out = 1 / max(d, d_min)``, an ``inf`` distance taken as the largest finite one.

    Returns a code: 0 ok, 1 a NaN distance, 2 a negative distance (``out`` then undefined).
    With no finite distance at all every state gets ``1 / max(1, d_min)``.
    """
    far = -1.0
    for s in range(d.size):
        x = d[s]
        if x != x:
            return 1
        if x < 0.0:
            return 2
        if x != np.inf and x > far:
            far = x
    if far < 0.0:
        far = 1.0
    for s in range(d.size):
        x = d[s]
        if x == np.inf:
            x = far
        out[s] = 1.0 / max(x, d_min)
    return 0


@njit(**_OPTS)
def eigenspace_distances(W, w, out):
    """``out[j] = ||W[j] - w||`` in float32, shape (n_images,), without the (n_images, k)
    difference array.

    The sum of squares is added in the order of numpy's ``einsum("ij,ij->i", diff, diff)``
    for float32 (its SSE loop: four lanes, lane ``l`` summing the components ``l, l + 4,
    ...``, a block of 16 added highest quarter first, then ``(l0 + l1) + (l2 + l3)``), so
    the distances equal the numpy form's bit for bit where numpy's einsum is that loop
    (x86-64 wheels, whose baseline is SSE; an FMA or NEON build rounds differently at 1e-7);
    a test holds the two together.
    """
    n, k = W.shape
    k16 = k - k % 16
    for i in range(n):
        row = W[i]
        a0 = np.float32(0.0)
        a1 = np.float32(0.0)
        a2 = np.float32(0.0)
        a3 = np.float32(0.0)
        for j in range(0, k16, 16):
            for q in range(12, -1, -4):
                d0 = row[j + q] - w[j + q]
                d1 = row[j + q + 1] - w[j + q + 1]
                d2 = row[j + q + 2] - w[j + q + 2]
                d3 = row[j + q + 3] - w[j + q + 3]
                a0 = d0 * d0 + a0
                a1 = d1 * d1 + a1
                a2 = d2 * d2 + a2
                a3 = d3 * d3 + a3
        j = k16
        while j + 4 <= k:
            d0 = row[j] - w[j]
            d1 = row[j + 1] - w[j + 1]
            d2 = row[j + 2] - w[j + 2]
            d3 = row[j + 3] - w[j + 3]
            a0 = d0 * d0 + a0
            a1 = d1 * d1 + a1
            a2 = d2 * d2 + a2
            a3 = d3 * d3 + a3
            j += 4
        if j < k:                              # the zero-padded last quarter
            d0 = row[j] - w[j]
            a0 = d0 * d0 + a0
        if j + 1 < k:
            d1 = row[j + 1] - w[j + 1]
            a1 = d1 * d1 + a1
        if j + 2 < k:
            d2 = row[j + 2] - w[j + 2]
            a2 = d2 * d2 + a2
        out[i] = np.sqrt((a0 + a1) + (a2 + a3))
    return out


@njit(**_OPTS)
def weighted_pose_cov(p, centers, i, two_pi):
    """``sum_s p(s) d(s) d(s)^T`` with ``d(s) = centers[s] - centers[i]``, the heading
    difference wrapped into [-pi, pi) by one shift of ``two_pi``; shape (3, 3)."""
    c0, c1, c2 = centers[i, 0], centers[i, 1], centers[i, 2]
    half = 0.5 * two_pi
    s00 = s01 = s02 = s11 = s12 = s22 = 0.0
    for s in range(p.size):
        w = p[s]
        if w == 0.0:
            continue
        d0 = centers[s, 0] - c0
        d1 = centers[s, 1] - c1
        d2 = centers[s, 2] - c2
        if d2 >= half:
            d2 -= two_pi
        elif d2 < -half:
            d2 += two_pi
        s00 += w * d0 * d0
        s01 += w * d0 * d1
        s02 += w * d0 * d2
        s11 += w * d1 * d1
        s12 += w * d1 * d2
        s22 += w * d2 * d2
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = s00, s01, s02
    out[1, 0], out[1, 1], out[1, 2] = s01, s11, s12
    out[2, 0], out[2, 1], out[2, 2] = s02, s12, s22
    return out
