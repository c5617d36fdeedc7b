"""The true nearest bin of the orientation grid, by the grid's rows and dot products.

The grid (:mod:`~probrob.tracking.rotations`, PoseRBPF: Deng et al., T-RO 2021, sec. IV-A)
has the rotations ``R_oc = F B Rz(theta)``, ``F = Rz(a) Ry(-e)``. With the columns
``u, Y, Z`` of F, that is

    u = (ce ca, ce sa, se),   Y = (-sa, ca, 0),   Z = (-se ca, -se sa, ce)

(``u`` the viewpoint's ray, ``Y = x_c`` and ``-Z = y_c`` the camera's axes at in-plane 0;
ce = cos e, sa = sin a, ...), and the rows ``x', y', z'`` of a query ``R_co`` (``v = -z'``
its ray), the trace of ``R_query' R_grid`` is

    tr = u . v + C cos(theta) + S sin(theta),   C = x' . Y - y' . Z,  S = -(x' . Z + y' . Y)

with ``C^2 + S^2 = (1 + u . v)^2`` for rotations. The geodesic angle decreases with the
trace, so the nearest bin maximises it, and ``tr <= 2 u . v + 1`` bounds a viewpoint
before its in-plane bins are looked at:

* per viewpoint the best in-plane bin is the one nearest the direction of (C, S): an
  octant reduction and a polynomial arctangent (error 0.09 degree) name three neighbours,
  their exact traces decide;
* over viewpoints: in a row of elevation e, ``u . v = ce rho cos(a - phi) + se v_z``
  (``rho, phi`` the ray's horizontal length and azimuth) falls as azimuth a moves away
  from phi, and the row's best, ``cos(e - elevation(v))``, falls as e moves away from the
  ray's elevation. The two rows around the ray and the two azimuths around phi in each
  are tried first; when their best trace beats ``2 u . v + 1`` of the next row on either
  side and of the next azimuth on either side in both rows, no other viewpoint can win
  (on the 5 degree grid: all but about 3 % of rotations, those near the poles); else every
  row is walked outwards from the ray, and in each row every azimuth outwards from phi,
  until the bound fails.

No trigonometric function is evaluated per rotation: the sines and cosines are the grid's,
in tables of a few hundred numbers. A pole's ``n_azimuth`` viewpoints are one ray, and
their bins repeat the same ``n_inplane`` rotations (``R_oc = Rz(a -+ theta) Ry(-+90 deg)
B``), so only its azimuth bin 0 is tried. Equal traces go to the lower flat index.

The products of :func:`nearest_of_products` without a right factor, ``L R_k``, need one
lookup per elevation row and in-plane bin, not per bin: the grid rotation of azimuth a is
the one of azimuth 0 times ``Rz(-a step)`` on the right, and so is the product, so its
nearest bin is the azimuth-0 product's moved by a in azimuth (a pole's bin to its
azimuth-0 twin, ``Rz(a +- theta)``). That holds in exact arithmetic; the move is taken
only where the azimuth-0 product's best trace is more than :data:`_MARGIN` above the
second best tried (far above the traces' float64 rounding, so the same bin as the
per-bin lookup finds), else every azimuth is looked up (products halfway between two bins,
such as a frame turned by half a bin about the optical axis). 1/72 of the work on the
5 degree grid.

The kernels are compiled by numba and release the GIL (the filter looks bins up in one
thread while others score).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["LookupTables", "build_tables", "nearest_of_rows", "nearest_of_products"]

_OPTS = dict(nogil=True, cache=True, boundscheck=False, error_model="numpy")
#: Slack of the bounds (in trace): the queries are rotations up to float rounding.
_SLACK = 1e-6
#: Margin (in trace) above which a product's nearest bin is moved along the azimuth instead
#: of looked up again: far above the float64 rounding of the traces (1e-15), so the bin
#: moved is the one the lookup finds.
_MARGIN = 1e-9
#: Bins of the table from the ray's z to the row below it (finer than the rows' spacing
#: in z near the poles, 1 - cos(step), so one step up corrects it).
_Z_BINS = 4096


@dataclass(frozen=True)
class LookupTables:
    """What the kernels read, for one grid.

    Attributes
    ----------
    ce, se : ndarray of float64, shape (n_elevation,)
        cos and sin of the elevations (cos exactly 0 on the poles).
    ca, sa : ndarray of float64, shape (n_azimuth,)
        cos and sin of the azimuths.
    row_below : ndarray of int32, shape (_Z_BINS,)
        For z in bin b of [-1, 1]: the row e with ``se[e] <= z`` at the bin's start
        (at most ``n_elevation - 2``).
    cos_p, sin_p, bin_p : ndarray, shape (n_inplane + 3,)
        cos and sin of in-plane bin ``(m - 1) mod n_inplane`` and that bin, at m.
    view0 : ndarray of float64, shape (n_views, 3, 3)
        The grid's ``R_co`` at in-plane 0, viewpoint ``e * n_azimuth + a``.
    """

    ce: NDArray[np.float64]
    se: NDArray[np.float64]
    ca: NDArray[np.float64]
    sa: NDArray[np.float64]
    row_below: NDArray[np.int32]
    cos_p: NDArray[np.float64]
    sin_p: NDArray[np.float64]
    bin_p: NDArray[np.intp]
    view0: NDArray[np.float64]

    @property
    def n_inplane(self) -> int:
        return self.cos_p.size - 3

    def args(self) -> tuple:
        """The kernels' table arguments."""
        return (self.ce, self.se, self.ca, self.sa, self.row_below, self.cos_p, self.sin_p,
                self.bin_p)


def build_tables(view0: NDArray[np.float64], elevations: NDArray[np.float64],
                 azimuths: NDArray[np.float64], inplanes: NDArray[np.float64]) -> LookupTables:
    """The tables of a grid from its in-plane-0 matrices ``view0`` (n_views, 3, 3) and its
    bin angles (radians)."""
    ce, se = np.cos(elevations), np.sin(elevations)
    ce[0] = ce[-1] = 0.0
    se[0], se[-1] = -1.0, 1.0
    z = -1.0 + 2.0 * np.arange(_Z_BINS) / _Z_BINS
    row_below = np.clip(np.searchsorted(se, z, side="right") - 1, 0, se.size - 2)
    ni = inplanes.size
    bins = np.arange(-1, ni + 2) % ni
    tables = (ce, se, np.cos(azimuths), np.sin(azimuths), row_below.astype(np.int32),
              np.cos(inplanes[bins]), np.sin(inplanes[bins]), bins.astype(np.intp),
              np.ascontiguousarray(view0, dtype=np.float64))
    for a in tables:
        a.setflags(write=False)
    return LookupTables(*tables)


@njit(inline="always", **_OPTS)
def _angle_bins(y, x, bins_per_rad, quarter):
    """``atan2(y, x)`` in bins, in [0, 4 quarter]: the octant's arctangent by the
    polynomial ``t (pi / 4 + (1 - t)(0.2447 + 0.0663 t))`` (error 0.0015 rad)."""
    ax, ay = abs(x), abs(y)
    big, small = max(ax, ay), min(ax, ay)
    t = small / big if big > 0 else 0.0
    f = t * (0.7853981633974483 + (1.0 - t) * (0.2447 + 0.0663 * t)) * bins_per_rad
    f = quarter - f if ay > ax else f
    f = 2.0 * quarter - f if x < 0 else f
    return 4.0 * quarter - f if y < 0 else f


@njit(inline="always", **_OPTS)
def _trace(e, a, x0, x1, x2, y0, y1, y2, v0, v1, v2, ce, se, ca, sa, cos_p, sin_p, bin_p):
    """The greatest trace over viewpoint (e, a)'s in-plane bins, its flat index and the
    second greatest of the three in-plane bins tried."""
    ni = cos_p.size - 3
    c_e, s_e, c_a, s_a = ce[e], se[e], ca[a], sa[a]
    uv = c_e * (c_a * v0 + s_a * v1) + s_e * v2
    xY, yY = x1 * c_a - x0 * s_a, y1 * c_a - y0 * s_a
    xZ = c_e * x2 - s_e * (x0 * c_a + x1 * s_a)
    yZ = c_e * y2 - s_e * (y0 * c_a + y1 * s_a)
    C, S = xY - yZ, -(xZ + yY)
    m = int(_angle_bins(S, C, ni / (2.0 * np.pi), ni / 4.0))   # best: bin m - 1, m, m + 1
    w0 = C * cos_p[m] + S * sin_p[m]
    w1 = C * cos_p[m + 1] + S * sin_p[m + 1]
    w2 = C * cos_p[m + 2] + S * sin_p[m + 2]
    i0, i1, i2 = bin_p[m], bin_p[m + 1], bin_p[m + 2]
    take = (w1 > w0) | ((w1 == w0) & (i1 < i0))
    best, i = (w1, i1) if take else (w0, i0)
    lose = w0 if take else w1
    take = (w2 > best) | ((w2 == best) & (i2 < i))
    second = max(lose, best) if take else max(lose, w2)
    best, i = (w2, i2) if take else (best, i)
    return uv + best, (e * ca.size + a) * ni + i, uv + second


@njit(inline="always", **_OPTS)
def _walk(x0, x1, x2, y0, y1, y2, v0, v1, v2, rho, e_lo, a_lo, best, best_k, second, ce, se,
          ca, sa, cos_p, sin_p, bin_p):
    """Every row outwards from rows e_lo, e_lo + 1 and in each every azimuth outwards from
    a_lo, a_lo + 1, while ``2 u . v + 1`` can reach the best trace so far; the best bin, its
    trace and the second best trace of the bins tried."""
    ne, na = ce.size, ca.size
    for side in range(2):
        e, de = (e_lo, -1) if side == 0 else (e_lo + 1, 1)
        while 0 <= e < ne:
            if 2.0 * (ce[e] * rho + se[e] * v2) + 1.0 + _SLACK < best:
                break                                        # this row and those beyond
            pole = e == 0 or e == ne - 1
            seen = 0
            for aside in range(1 if pole else 2):
                a, da = (a_lo, -1) if aside == 0 else (a_lo + 1 if a_lo + 1 < na else 0, 1)
                a = 0 if pole else a
                while seen < na:
                    uv = ce[e] * (ca[a] * v0 + sa[a] * v1) + se[e] * v2
                    if 2.0 * uv + 1.0 + _SLACK < best:
                        break                                # this azimuth and those beyond
                    tr, k, sec = _trace(e, a, x0, x1, x2, y0, y1, y2, v0, v1, v2, ce, se, ca,
                                        sa, cos_p, sin_p, bin_p)
                    if tr > best or (tr == best and k < best_k):
                        second = max(best, sec)
                        best, best_k = tr, k
                    elif k != best_k:                        # (not the best tried again)
                        second = max(second, tr)
                    seen += 1
                    a += da
                    a = a + na if a < 0 else (a - na if a >= na else a)
                    if pole:
                        break
            e += de
    return best_k, best, second


@njit(inline="always", **_OPTS)
def _nearest_one(x0, x1, x2, y0, y1, y2, v0, v1, v2, ce, se, ca, sa, row_below, cos_p,
                 sin_p, bin_p):
    """Flat index of the bin of greatest trace with the query of rows x', y' and ray v, and
    its margin: how far the best trace is above every other bin's that could come near it
    (the second best tried; the bins left out are more than ``_SLACK`` below)."""
    ne, na = ce.size, ca.size
    rho = np.sqrt(v0 * v0 + v1 * v1)
    a0 = int(_angle_bins(v1, v0, na / (2.0 * np.pi), na / 4.0))   # phi in [a0, a0 + 1]
    a0 = a0 - na if a0 >= na else a0
    a1 = a0 + 1 if a0 + 1 < na else 0
    zb = min(max(int((v2 + 1.0) * (0.5 * row_below.size)), 0), row_below.size - 1)
    e0 = row_below[zb]
    while e0 < ne - 2 and v2 >= se[e0 + 1]:                  # se[e0] <= v_z < se[e0 + 1]
        e0 += 1
    e1 = e0 + 1
    # the two rows and two azimuths around the ray, the nearer first
    es = e0 if ce[e0] * rho + se[e0] * v2 >= ce[e1] * rho + se[e1] * v2 else e1
    as_ = a0 if ca[a0] * v0 + sa[a0] * v1 >= ca[a1] * v0 + sa[a1] * v1 else a1
    as_ = 0 if es == 0 or es == ne - 1 else as_
    best, best_k, second = _trace(es, as_, x0, x1, x2, y0, y1, y2, v0, v1, v2, ce, se, ca, sa,
                                  cos_p, sin_p, bin_p)
    for c in range(4):
        e, a = (e0 if c < 2 else e1), (a0 if c % 2 == 0 else a1)
        a = 0 if e == 0 or e == ne - 1 else a
        if (e == es and a == as_) or 2.0 * (ce[e] * (ca[a] * v0 + sa[a] * v1) + se[e] * v2
                                           ) + 1.0 + _SLACK < best:
            continue
        tr, k, sec = _trace(e, a, x0, x1, x2, y0, y1, y2, v0, v1, v2, ce, se, ca, sa, cos_p,
                            sin_p, bin_p)
        if tr > best or (tr == best and k < best_k):
            second = max(best, sec)
            best, best_k = tr, k
        elif k != best_k:
            second = max(second, tr)
    # what the rest could reach: the next row on either side, the next azimuth on either
    # side in both rows (pole rows have no other azimuth)
    reach = -1.0
    if e0 > 0:
        reach = max(reach, ce[e0 - 1] * rho + se[e0 - 1] * v2)
    if e1 < ne - 1:
        reach = max(reach, ce[e1 + 1] * rho + se[e1 + 1] * v2)
    am, ap = (a0 - 1 if a0 > 0 else na - 1), (a1 + 1 if a1 + 1 < na else 0)
    side = max(ca[am] * v0 + sa[am] * v1, ca[ap] * v0 + sa[ap] * v1)
    for e in (e0, e1):
        if 0 < e < ne - 1:
            reach = max(reach, ce[e] * side + se[e] * v2)
    if best > 2.0 * reach + 1.0 + _SLACK:
        return best_k, best - second
    best_k, best, second = _walk(x0, x1, x2, y0, y1, y2, v0, v1, v2, rho, e0, a0, best, best_k,
                                 second, ce, se, ca, sa, cos_p, sin_p, bin_p)
    return best_k, best - second


@njit(**_OPTS)
def _rows_kernel(Q, ce, se, ca, sa, row_below, cos_p, sin_p, bin_p, out):
    for n in range(Q.shape[0]):
        out[n] = _nearest_one(Q[n, 0], Q[n, 1], Q[n, 2], Q[n, 3], Q[n, 4], Q[n, 5], -Q[n, 6],
                              -Q[n, 7], -Q[n, 8], ce, se, ca, sa, row_below, cos_p, sin_p,
                              bin_p)[0]


@njit(inline="always", **_OPTS)
def _product_nearest(A, H, i, w, ce, se, ca, sa, row_below, cos_p, sin_p, bin_p):
    """nearest(A[i] H[w]) and its margin (the product formed in float64, row by row)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = (A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4],
                                          A[i, 5], A[i, 6], A[i, 7], A[i, 8])
    h0, h1, h2, h3, h4, h5, h6, h7, h8 = (H[w, 0], H[w, 1], H[w, 2], H[w, 3], H[w, 4],
                                          H[w, 5], H[w, 6], H[w, 7], H[w, 8])
    return _nearest_one(a0 * h0 + a1 * h3 + a2 * h6,            # rows of A_i H_w
                        a0 * h1 + a1 * h4 + a2 * h7,
                        a0 * h2 + a1 * h5 + a2 * h8,
                        a3 * h0 + a4 * h3 + a5 * h6,
                        a3 * h1 + a4 * h4 + a5 * h7,
                        a3 * h2 + a4 * h5 + a5 * h8,
                        -(a6 * h0 + a7 * h3 + a8 * h6),         # v = -z'
                        -(a6 * h1 + a7 * h4 + a8 * h7),
                        -(a6 * h2 + a7 * h5 + a8 * h8),
                        ce, se, ca, sa, row_below, cos_p, sin_p, bin_p)


@njit(**_OPTS)
def _products_kernel(A, H, w, i, count, ce, se, ca, sa, row_below, cos_p, sin_p, bin_p, out):
    """out[n] = nearest(A[i] H[w]) for ``count`` bins from (w, i) on, in flat order."""
    ni = A.shape[0]
    for n in range(count):
        out[n] = _product_nearest(A, H, i, w, ce, se, ca, sa, row_below, cos_p, sin_p,
                                  bin_p)[0]
        i += 1
        if i == ni:
            i, w = 0, w + 1


@njit(**_OPTS)
def _azimuth_shift_kernel(A, H, e0, e1, ce, se, ca, sa, row_below, cos_p, sin_p, bin_p, out):
    """out = nearest(A[i] H[w]) for every bin of elevation rows e0 .. e1 - 1 (``H`` the
    in-plane-0 matrices of every viewpoint): per (row, in-plane bin) the azimuth-0 product
    looked up, and its bin moved by azimuth a for the product of azimuth a (the grid's
    symmetry; a pole bin moved to its azimuth-0 twin), unless its margin is at most
    :data:`_MARGIN`: then every azimuth is looked up."""
    ne, na, ni = ce.size, ca.size, A.shape[0]
    P = na * ni
    for e in range(e0, e1):
        for i in range(ni):
            base = (e - e0) * P + i
            k, margin = _product_nearest(A, H, i, e * na, ce, se, ca, sa, row_below, cos_p,
                                         sin_p, bin_p)
            out[base] = k
            if margin > _MARGIN:
                ke, ka, ki = k // P, (k % P) // ni, k % ni
                for a in range(1, na):
                    if ke == 0:                              # Rz(a + theta) at the poles
                        out[base + a * ni] = (ki + a) % ni
                    elif ke == ne - 1:                       # Rz(a - theta)
                        out[base + a * ni] = ke * P + (ki - a) % ni
                    else:
                        out[base + a * ni] = ke * P + ((ka + a) % na) * ni + ki
            else:
                for a in range(1, na):
                    out[base + a * ni] = _product_nearest(A, H, i, e * na + a, ce, se, ca, sa,
                                                          row_below, cos_p, sin_p, bin_p)[0]


def nearest_of_rows(tables: LookupTables, R_co: NDArray[np.float64]) -> NDArray[np.intp]:
    """The nearest bin of each rotation matrix of ``R_co`` (..., 3, 3), shape (n,)."""
    Q = np.ascontiguousarray(R_co, dtype=np.float64).reshape(-1, 9)
    out = np.empty(Q.shape[0], np.intp)
    _rows_kernel(Q, *tables.args(), out)
    return out


def nearest_of_products(tables: LookupTables, left: NDArray[np.float64],
                        right: NDArray[np.float64] | None, start: int, stop: int
                        ) -> NDArray[np.intp]:
    """``nearest(left R_k right)`` for k in ``start .. stop - 1``, shape (stop - start,):
    ``R_k = Rz(theta_i)' V_w`` (``V_w`` the in-plane-0 matrix of viewpoint w), so the
    product is ``A_i H_w`` with ``A_i = left Rz(theta_i)'`` (n_inplane of them) and
    ``H_w = V_w right`` (the viewpoints of the range), formed once per call."""
    t = tables
    ni = t.n_inplane
    L = np.asarray(left, dtype=np.float64)
    c, s = t.cos_p[1:ni + 1, None], t.sin_p[1:ni + 1, None]
    A = np.empty((ni, 3, 3))                                 # left Rz(theta)', column-wise:
    A[:, :, 0] = c * L[:, 0] - s * L[:, 1]                   # Rz(theta)' = [[c, s, 0],
    A[:, :, 1] = s * L[:, 0] + c * L[:, 1]                   #               [-s, c, 0],
    A[:, :, 2] = L[:, 2]                                     #               [0, 0, 1]]
    if right is None:                                        # by the azimuth symmetry
        P = t.ca.size * ni
        e0, e1 = start // P, -(-stop // P)
        out = np.empty((e1 - e0) * P, np.intp)
        _azimuth_shift_kernel(A.reshape(ni, 9), t.view0.reshape(-1, 9), e0, e1, *t.args(), out)
        return out[start - e0 * P:stop - e0 * P]
    w0, w1 = start // ni, -(-stop // ni)
    H = t.view0[w0:w1] @ np.asarray(right, np.float64)
    out = np.empty(stop - start, np.intp)
    _products_kernel(A.reshape(ni, 9), np.ascontiguousarray(H).reshape(-1, 9), 0,
                     start - w0 * ni, stop - start, *t.args(), out)
    return out
