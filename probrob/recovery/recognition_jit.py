"""The association confidences c_a of many views in one compiled pass (numba).

The hypothesis generation compares every normalised view of the model with the image
lines at every in-plane rotation theta (Blessing, Lanser, Zierl, sec. 2, "Object
Recognition"): c_a for (view, theta, model line, image line), about a million values per
image. :func:`probrob.recovery.recognition._confidences` computes them with numpy, one
view at a time; here one loop computes them for a batch of views without temporaries.

Bit-identical to the numpy path: the same operations in the same order on each element
(the einsum's two products and their sum, ``%`` with numpy's floor-modulo semantics, which
numba's float ``%`` shares, libm's ``exp`` that numpy calls for float64 on machines without
AVX-512F, no fast-math, no FMA contraction); the tests compare both on real views.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["confidences_views", "max_confidences_views", "confidences_at"]


@njit(cache=True, nogil=True, boundscheck=False)
def confidences_views(v_mid, v_phi, v_len, img_mid, img_phi, img_len, theta, two_sm2, two_sa2):
    """c_a of shape (V, t, m, n); ``two_sm2`` = 2 sigma_m^2, ``two_sa2`` = 2 sigma_phi^2 (rad)."""
    V, m = v_phi.shape
    n = img_phi.shape[0]
    T = theta.shape[0]
    out = np.empty((V, T, m, n))
    lr = np.empty((m, n))
    for v in range(V):
        _length_ratios(v_len[v], img_len, lr)
        for t in range(T):
            _rows(v_mid[v], v_phi[v], img_mid, img_phi, theta[t], lr, two_sm2, two_sa2, out[v, t])
    return out


@njit(inline="always", boundscheck=False)
def _length_ratios(v_len, img_len, lr):
    """sqrt(min(L_i, L_j) / max(L_i, L_j)) (m, n) of one view's lines into ``lr``."""
    for i in range(v_len.shape[0]):
        for j in range(img_len.shape[0]):
            a, b = v_len[i], img_len[j]
            lr[i, j] = math.sqrt(min(a, b) / max(a, b))


@njit(inline="always", boundscheck=False)
def _rows(v_mid, v_phi, img_mid, img_phi, th, lr, two_sm2, two_sa2, out):
    """c_a (m, n) of one view at one rotation ``th`` into ``out``."""
    c = math.cos(th)
    s = math.sin(th)
    ms = -s
    half_pi = np.pi / 2
    for i in range(v_phi.shape[0]):
        m0 = c * v_mid[i, 0] + ms * v_mid[i, 1]
        m1 = s * v_mid[i, 0] + c * v_mid[i, 1]
        base = v_phi[i] + th
        for j in range(img_phi.shape[0]):
            e0 = m0 - img_mid[j, 0]
            e1 = m1 - img_mid[j, 1]
            d2 = e0 * e0 + e1 * e1
            dphi = _mod_pi(base - img_phi[j] + half_pi) - half_pi
            out[i, j] = math.exp(-d2 / two_sm2 - dphi * dphi / two_sa2) * lr[i, j]


@njit(cache=True, nogil=True, boundscheck=False)
def confidences_at(v_mid, v_phi, v_len, img_mid, img_phi, img_len, theta_of_view, two_sm2, two_sa2):
    """c_a (V, m, n) of each view at its own rotation ``theta_of_view[v]`` (its best one)."""
    V, m = v_phi.shape
    n = img_phi.shape[0]
    out = np.empty((V, m, n))
    lr = np.empty((m, n))
    for v in range(V):
        _length_ratios(v_len[v], img_len, lr)
        _rows(v_mid[v], v_phi[v], img_mid, img_phi, theta_of_view[v], lr, two_sm2, two_sa2, out[v])
    return out


@njit(inline="always", boundscheck=False)
def _mod_pi(x):
    """``x % pi`` (Python's floor modulo, numpy's too) without fmod where a subtraction is exact.

    For pi/2 <= |x| <= 4 pi, ``x - pi``, ``x - 2 pi`` and ``x + pi`` are exact (Sterbenz), so
    they are fmod's own result when they land in [0, pi); a negative remainder is then
    shifted by pi with one rounding, as Python does. Everything else takes ``%``.
    """
    pi = np.pi
    if x > 0.0:
        if x < pi:
            return x
        if x <= 2.0 * pi:
            r = x - pi
            if r < pi:
                return r
        elif x <= 4.0 * pi:
            r = x - 2.0 * pi
            if r < pi:
                return r
    elif x < 0.0:
        if x > -pi:
            return x + pi
        if x >= -2.0 * pi:
            r = x + pi
            if r < 0.0:
                return r + pi
    return x % pi


#: keys (log c_a) this far below the largest of a row are not evaluated: their c_a cannot be
#: the row's maximum (the keys' rounding is some 1e-14 at most)
_KEY_MARGIN = 1e-6


@njit(cache=True, nogil=True, boundscheck=False)
def max_confidences_views(v_mid, v_phi, v_len, img_mid, img_phi, img_len, theta, two_sm2, two_sa2):
    """``confidences_views(...).max(axis=-1)``, shape (V, t, m), bit-identical.

    Of every row (view, theta, model line) only the image lines whose key
    ``E + log(lr)`` (``c_a = exp(E) lr``) comes within :data:`_KEY_MARGIN` of the row's
    largest are evaluated with ``exp``; a row near underflow (largest key below -700) or with
    a NaN is evaluated whole (and NaN propagates, as in numpy's ``max``).
    """
    V, m = v_phi.shape
    n = img_phi.shape[0]
    T = theta.shape[0]
    half_pi = np.pi / 2
    out = np.empty((V, T, m))
    lr = np.empty((m, n))
    log_lr = np.empty((m, n))
    E = np.empty(n)
    for v in range(V):
        _length_ratios(v_len[v], img_len, lr)
        for i in range(m):
            for j in range(n):
                log_lr[i, j] = math.log(lr[i, j])
        for t in range(T):
            c = math.cos(theta[t])
            s = math.sin(theta[t])
            ms = -s
            for i in range(m):
                m0 = c * v_mid[v, i, 0] + ms * v_mid[v, i, 1]
                m1 = s * v_mid[v, i, 0] + c * v_mid[v, i, 1]
                base = v_phi[v, i] + theta[t]
                kmax = -np.inf
                nan = False
                for j in range(n):
                    e0 = m0 - img_mid[j, 0]
                    e1 = m1 - img_mid[j, 1]
                    d2 = e0 * e0 + e1 * e1
                    dphi = _mod_pi(base - img_phi[j] + half_pi) - half_pi
                    E[j] = -d2 / two_sm2 - dphi * dphi / two_sa2
                    key = E[j] + log_lr[i, j]
                    nan |= key != key
                    kmax = max(kmax, key)
                cut = -np.inf if (nan or kmax < -700.0) else kmax - _KEY_MARGIN
                best = -np.inf
                for j in range(n):
                    if nan or E[j] + log_lr[i, j] >= cut:
                        val = math.exp(E[j]) * lr[i, j]
                        if val != val:                            # numpy's max propagates NaN
                            best = val
                            break
                        best = max(best, val)
                out[v, t, i] = best
    return out
