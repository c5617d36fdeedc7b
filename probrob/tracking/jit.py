"""Numba-compiled inner loops of the RBPF's histogram kernels (used by
:mod:`~probrob.tracking.histograms`).

On the full 5 degree grid one histogram is 191,808 float32 (767 kB), larger than a core's L2
cache, so a kernel that runs one numpy / OpenCV pass per operation streams it through memory
once per pass. These loops do several operations per pass instead:

* :func:`blur_histogram` -- the separable 3-D blur one elevation plane (72 x 72 bins, 20 kB)
  at a time: the plane's elevation sum of the five input planes, the azimuth taps and the
  in-plane taps run while the plane sits in L1/L2; the input is read once (plus the sums of
  its planes, for the normalisation), the output written once.
* :func:`likelihood_times_prior` (one camera) or :func:`log_likelihood2` (two),
  :func:`log_likelihood3` (three), :func:`add_log_likelihood` (more) and
  :func:`exp_times_prior`, then :func:`normalise_accumulate` -- PoseRBPF's likelihood,
  the Bayes update and the marginal in two passes over a row instead of nine.

``exp`` is :func:`exp_nonpositive` (range reduction by ln 2, a degree-7 polynomial and
2^n from exponent bits, vectorised by LLVM; numba's own ``math.exp`` calls libm once per
element, 13 times slower here). It is held against ``numpy.exp`` to 3e-7 relative on
[-87, 0] in the tests. The likelihood kernels compute a chunk's products (fast-math,
vectorised), then add them to eta' in one fixed order (:data:`_STRICT`), so the sum does
not depend on how LLVM unrolls the loop.

Every kernel releases the GIL (``nogil``), so the filter's threads run them in parallel, and
is cached on disk by numba (``cache=True``) after its first compilation.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["blur_histogram", "exp_nonpositive", "likelihood_times_prior", "log_likelihood2",
           "log_likelihood3",
           "add_log_likelihood", "exp_times_prior", "normalise_accumulate"]

#: LLVM fast-math flags: reassociation (vectorised sums), contraction (FMA), no signed zeros,
#: reciprocal and approximate functions; *not* nnan/ninf, so a NaN similarity stays NaN and
#: the callers can report it.
_FASTMATH = {"reassoc", "contract", "nsz", "arcp", "afn"}
_OPTS = dict(nogil=True, cache=True, fastmath=_FASTMATH, boundscheck=False,
             error_model="numpy")

_LN2 = np.float32(np.log(2.0))
_LOG2E = np.float32(1.0 / np.log(2.0))


@intrinsic
def _pow2_neg(typingctx, m):
    """``2^-m`` of an int32 ``m`` in [0, 126], exact: the float32 whose exponent bits are
    ``127 - m`` (a shift and a bit cast, one vector instruction each)."""
    if m != types.int32:
        return None
    sig = types.float32(types.int32)

    def codegen(context, builder, signature, args):
        bits = builder.shl(builder.sub(ir.Constant(ir.IntType(32), 127), args[0]),
                           ir.Constant(ir.IntType(32), 23))
        return builder.bitcast(bits, ir.FloatType())

    return sig, codegen


@njit(inline="always", nogil=True, fastmath=_FASTMATH, boundscheck=False, error_model="numpy")
def exp_nonpositive(x):
    """``exp(x)`` of a float32 ``x`` in [-87, 0] (the callers clamp to [-60, 0]).

    x = n ln 2 + r with |r| <= ln 2 / 2, e^r by its Taylor polynomial of degree 7 (error
    below 3e-9), times 2^n built from its exponent bits (:func:`_pow2_neg`). The product
    is exact (a normal float32 times a power of two), so this is bit for bit the product
    by the binary digits of -n that it replaces, a quarter of the time (no per-digit
    select); NaN stays NaN.
    """
    n = np.floor(x * _LOG2E + np.float32(0.5))
    r = x - n * _LN2
    p = np.float32(1.0 / 5040.0)
    p = p * r + np.float32(1.0 / 720.0)
    p = p * r + np.float32(1.0 / 120.0)
    p = p * r + np.float32(1.0 / 24.0)
    p = p * r + np.float32(1.0 / 6.0)
    p = p * r + np.float32(0.5)
    p = p * r + np.float32(1.0)
    p = p * r + np.float32(1.0)
    return p * _pow2_neg(np.int32(-n))


@njit(**_OPTS)
def _exp_array(x, out):                                       # for the tests
    for j in range(x.size):
        out[j] = exp_nonpositive(x[j])


# -- blur ------------------------------------------------------------------------------------
@njit(**_OPTS)
def _taps5(dst, s0, s1, s2, s3, s4, k0, k1, k2, k3, k4, d):
    for j in range(dst.size):
        dst[j] = d + k0 * s0[j] + k1 * s1[j] + k2 * s2[j] + k3 * s3[j] + k4 * s4[j]


@njit(**_OPTS)
def _taps3(dst, s0, s1, s2, k0, k1, k2, d):
    for j in range(dst.size):
        dst[j] = d + k0 * s0[j] + k1 * s1[j] + k2 * s2[j]


@njit(**_OPTS)
def _tap(dst, src, kq, first, d):
    if first:
        for j in range(dst.size):
            dst[j] = d + kq * src[j]
    else:
        for j in range(dst.size):
            dst[j] += kq * src[j]


@njit(**_OPTS)
def _correlate(dst, src, starts, k, d):
    """``dst = d + sum_q k_q src[starts_q : starts_q + dst.size]`` (``dst`` not overlapping
    ``src``), all taps in one pass for the 3- and 5-tap kernels."""
    n = dst.size
    if k.size == 5:
        _taps5(dst, src[starts[0]:starts[0] + n], src[starts[1]:starts[1] + n],
               src[starts[2]:starts[2] + n], src[starts[3]:starts[3] + n],
               src[starts[4]:starts[4] + n], k[0], k[1], k[2], k[3], k[4], d)
    elif k.size == 3:
        _taps3(dst, src[starts[0]:starts[0] + n], src[starts[1]:starts[1] + n],
               src[starts[2]:starts[2] + n], k[0], k[1], k[2], d)
    else:
        for q in range(k.size):
            _tap(dst, src[starts[q]:starts[q] + n], k[q], q == 0, d)


@njit(**_OPTS)
def blur_histogram(h, out, k, n_e, n_a, n_i, floor):
    """One histogram (n_e n_a n_i,) float32 blurred by ``k`` along elevation (edge
    repeated), azimuth and in-plane (wrapped) into ``out`` (not overlapping ``h``),
    renormalised, with the uniform floor: ``(1 - floor) blur(h) / sum + floor / N``.

    The blurred mass is known before the blur (the wrapped axes keep it, the repeated
    elevation edge weights input plane e by the kernel taps that land on it), so the scale
    and the floor go into the in-plane taps and every plane is written once, finished.
    Any radius r <= min(n_a, n_i) (the callers check r < min(n_a, n_i)).
    """
    r = k.size // 2
    nk = k.size
    P = n_a * n_i
    N = n_e * P
    W = n_i + 2 * r
    ksum = 0.0
    for q in range(nk):
        ksum += k[q]
    c = np.zeros(n_e)                                         # taps landing on plane e
    for e in range(n_e):
        for q in range(nk):
            c[min(max(e + q - r, 0), n_e - 1)] += k[q]
    total = 0.0
    for e in range(n_e):                                      # sum of plane e, float32 lanes
        s = np.float32(0.0)
        he = h[e * P:(e + 1) * P]
        for j in range(P):
            s += he[j]
        total += c[e] * s
    total *= ksum * ksum
    scale = (1.0 - floor) / total
    d = np.float32(floor / N)
    zero = np.float32(0.0)
    ks = np.empty(nk, np.float32)
    for q in range(nk):
        ks[q] = np.float32(k[q] * scale)
    pe = np.empty(P, np.float32)                              # the plane blurred in elevation
    pa = np.empty(P, np.float32)                              # ... and in azimuth
    pad = np.empty(n_a * W, np.float32)                       # its rows wrap-padded in-plane
    z = np.empty(n_a * W, np.float32)
    starts = np.empty(nk, np.int64)
    L = n_a * W - 2 * r
    for e in range(n_e):
        for q in range(nk):                                   # elevation, edge repeated
            starts[q] = min(max(e + q - r, 0), n_e - 1) * P
        _correlate(pe, h, starts, k, zero)
        edge = n_a
        if n_a > 2 * r:                                       # azimuth: interior rows flat
            for q in range(nk):
                starts[q] = q * n_i
            _correlate(pa[r * n_i:(n_a - r) * n_i], pe, starts, k, zero)
            edge = 2 * r
        for t in range(edge):                                 # the rows next to the wrap
            a = t if (t < r or edge == n_a) else n_a - 2 * r + t
            for q in range(nk):
                starts[q] = ((a + q - r + r * n_a) % n_a) * n_i
            _correlate(pa[a * n_i:(a + 1) * n_i], pe, starts, k, zero)
        for a in range(n_a):
            row = pad[a * W:(a + 1) * W]
            src = pa[a * n_i:(a + 1) * n_i]
            for i in range(n_i):
                row[r + i] = src[i]
            for t in range(r):
                row[t] = src[(n_i - r + t) % n_i]
                row[r + n_i + t] = src[t % n_i]
        for q in range(nk):                                   # in-plane, flat over padded
            starts[q] = q                                     # rows (the 2 r bins between
        _correlate(z[:L], pad, starts, ks, d)                 # rows are never read)
        for a in range(n_a):
            y = out[(e * n_a + a) * n_i:(e * n_a + a + 1) * n_i]
            zz = z[a * W:a * W + n_i]
            for i in range(n_i):
                y[i] = zz[i]


# -- likelihood and Bayes update -------------------------------------------------------------
#: Bins per chunk of the likelihood kernels (8 kB of float32, in L1): each chunk's products
#: are computed (vectorised, fast-math), then added to the sum in a fixed order.
_CHUNK = 2048
#: The float64 sum eta' of a row's float32 products, in one fixed order: lane k = j mod 8
#: adds bins j = k, k + 8, ... in turn, then ((a0 + a4) + (a2 + a6)) + ((a1 + a5) + (a3 +
#: a7)), then the last n mod 8 bins one by one (the order LLVM's vectorised reduction of
#: 8 float32 lanes used before these kernels fixed it; without fast-math flags, so LLVM may
#: not change it with the loop around it).
_STRICT = dict(nogil=True, cache=True, boundscheck=False, error_model="numpy")


@njit(inline="always", **_STRICT)
def _lane_sums(x, start, stop, a0, a1, a2, a3, a4, a5, a6, a7):
    """The eight lanes' sums after bins ``start .. stop - 1`` (``stop - start`` a multiple
    of 8, ``start`` of lane 0)."""
    for j in range(start, stop, 8):
        a0 += np.float64(x[j])
        a1 += np.float64(x[j + 1])
        a2 += np.float64(x[j + 2])
        a3 += np.float64(x[j + 3])
        a4 += np.float64(x[j + 4])
        a5 += np.float64(x[j + 5])
        a6 += np.float64(x[j + 6])
        a7 += np.float64(x[j + 7])
    return a0, a1, a2, a3, a4, a5, a6, a7


@njit(inline="always", **_STRICT)
def _lanes_total(x, start, a0, a1, a2, a3, a4, a5, a6, a7):
    """The lanes combined, then bins ``start ..`` of ``x`` added one by one."""
    eta = ((a0 + a4) + (a2 + a6)) + ((a1 + a5) + (a3 + a7))
    for j in range(start, x.size):
        eta += np.float64(x[j])
    return eta


@njit(**_OPTS)
def _likelihood_chunk(L, prior, scale, top, best, lo):
    for j in range(L.size):
        v = L[j] - top
        x = scale * v * v - best
        x = lo if x < lo else x                              # (NaN stays NaN)
        L[j] = exp_nonpositive(x) * prior[j]


@njit(**_STRICT)
def likelihood_times_prior(L, prior, scale, top, best, lo):
    """``L_j <- exp(max(scale (L_j - top)^2 - best, lo)) prior_j`` in place, ``L`` holding
    one camera's similarities s_j on entry (PoseRBPF's likelihood relative to the row's
    best, times the prior); returns the sum (float64, in the order of :data:`_STRICT`). In
    place, as separate input and output rows that LLVM cannot prove apart would run its
    scalar loop."""
    n = L.size
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    n8 = n - n % 8 if n >= 8 else 0
    for j0 in range(0, n8, _CHUNK):                           # products, then their sums
        j1 = min(j0 + _CHUNK, n8)                             # (the chunk in L1)
        _likelihood_chunk(L[j0:j1], prior[j0:j1], scale, top, best, lo)
        a0, a1, a2, a3, a4, a5, a6, a7 = _lane_sums(L, j0, j1, a0, a1, a2, a3, a4, a5, a6,
                                                    a7)
    _likelihood_chunk(L[n8:], prior[n8:], scale, top, best, lo)
    return _lanes_total(L, n8, a0, a1, a2, a3, a4, a5, a6, a7)


@njit(**_OPTS)
def log_likelihood2(L, s, scale0, top0, scale, top):
    """``L_j <- scale0 (L_j - top0)^2 + scale (s_j - top)^2`` in place (``L`` holding camera
    0's similarities, ``s`` camera 1's); returns the maximum. Two cameras in one pass."""
    best = -np.inf
    for j in range(L.size):
        v = L[j] - top0
        u = s[j] - top
        x = scale0 * v * v + scale * u * u
        L[j] = x
        best = x if x > best else best
    return best


@njit(**_OPTS)
def log_likelihood3(L, s, t, scale0, top0, scale1, top1, scale2, top2):
    """:func:`log_likelihood2` of cameras 0 and 1 then :func:`add_log_likelihood` of camera
    2 in one pass (the float32 sum of the first two rounded as there, so the same bits);
    returns the maximum."""
    best = -np.inf
    for j in range(L.size):
        v = L[j] - top0
        u = s[j] - top1
        x = np.float32(scale0 * v * v + scale1 * u * u)
        w = t[j] - top2
        x = x + scale2 * w * w
        L[j] = x
        best = x if x > best else best
    return best


@njit(**_OPTS)
def add_log_likelihood(L, s, scale, top):
    """``L_j += scale (s_j - top)^2`` (another camera's term); returns the maximum."""
    best = -np.inf
    for j in range(L.size):
        v = s[j] - top
        x = L[j] + scale * v * v
        L[j] = x
        best = x if x > best else best
    return best


@njit(**_OPTS)
def _exp_chunk(L, prior, best, lo):
    for j in range(L.size):
        x = L[j] - best
        x = lo if x < lo else x
        L[j] = exp_nonpositive(x) * prior[j]


@njit(**_STRICT)
def exp_times_prior(L, prior, best, lo):
    """``L_j <- exp(max(L_j - best, lo)) prior_j`` in place; returns the sum (float64, in
    the order of :data:`_STRICT`)."""
    n = L.size
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    n8 = n - n % 8 if n >= 8 else 0
    for j0 in range(0, n8, _CHUNK):
        j1 = min(j0 + _CHUNK, n8)
        _exp_chunk(L[j0:j1], prior[j0:j1], best, lo)
        a0, a1, a2, a3, a4, a5, a6, a7 = _lane_sums(L, j0, j1, a0, a1, a2, a3, a4, a5, a6,
                                                    a7)
    _exp_chunk(L[n8:], prior[n8:], best, lo)
    return _lanes_total(L, n8, a0, a1, a2, a3, a4, a5, a6, a7)


@njit(**_OPTS)
def normalise_accumulate(row, inv, acc, w, accumulate):
    """``row *= inv`` and, with ``accumulate``, ``acc += w row`` in the same pass."""
    if accumulate:
        for j in range(row.size):
            p = row[j] * inv
            row[j] = p
            acc[j] += w * p
    else:
        for j in range(row.size):
            row[j] *= inv
