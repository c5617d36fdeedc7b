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

__all__ = ["confidences_views"]


@njit(cache=True, nogil=True, boundscheck=False)
def confidences_views(v_mid, v_phi, v_len, img_mid, img_phi, img_len, theta, two_sm2, two_sa2):
    """c_a of shape (V, t, m, n); ``two_sm2`` = 2 sigma_m^2, ``two_sa2`` = 2 sigma_phi^2 (rad)."""
    V, m = v_phi.shape
    n = img_phi.shape[0]
    T = theta.shape[0]
    half_pi = np.pi / 2
    out = np.empty((V, T, m, n))
    lr = np.empty((m, n))
    for v in range(V):
        for i in range(m):
            for j in range(n):
                a, b = v_len[v, i], img_len[j]
                lr[i, j] = math.sqrt(min(a, b) / max(a, b))
        for t in range(T):
            c = math.cos(theta[t])
            s = math.sin(theta[t])
            ms = -s
            for i in range(m):
                m0 = c * v_mid[v, i, 0] + ms * v_mid[v, i, 1]
                m1 = s * v_mid[v, i, 0] + c * v_mid[v, i, 1]
                base = v_phi[v, i] + theta[t]
                for j in range(n):
                    e0 = m0 - img_mid[j, 0]
                    e1 = m1 - img_mid[j, 1]
                    d2 = e0 * e0 + e1 * e1
                    dphi = (base - img_phi[j] + half_pi) % np.pi - half_pi
                    out[v, t, i, j] = math.exp(-d2 / two_sm2 - dphi * dphi / two_sa2) * lr[i, j]
    return out
