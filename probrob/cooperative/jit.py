"""Numba-compiled loops of the frame preparation and the projective association (used by
:class:`~probrob.cooperative.frames.DepthFrame` and :mod:`~probrob.cooperative.icp`).

The numpy forms in :mod:`~probrob.cooperative.kernels` make a dozen (H, W, 3) temporaries
per frame (differences, cross product, norms, masks) and, per association step, (m, 9, 3)
gathers; these loops visit each pixel or each sample once:

* :func:`points_into` -- :func:`~probrob.cooperative.kernels.depth_to_points`;
* :func:`normals_into` -- :func:`~probrob.cooperative.kernels.normals_from_vertices`;
* :func:`associate_walk` -- the "project and walk" of
  :func:`~probrob.cooperative.kernels.projective_associate` after the projection, and
  :func:`associate_points` -- the whole association (projection, walk, rejections) per point.

Both compute every value with the numpy form's operations in the same order (a 3-vector's
dot product as numpy's ``einsum`` adds it: ``(a0 b0 + a2 b2) + a1 b1``), no fast-math, so
their results equal the numpy forms' bit for bit; the tests hold them together.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["points_into", "normals_into", "associate_walk", "associate_points", "fast_depth_to_points",
           "fast_normals_from_vertices", "fast_projective_associate"]

_OPTS = dict(nogil=True, cache=True, boundscheck=False, error_model="numpy")

# (dv, du) of the 3x3 neighbourhood, centre first (as kernels._NEIGHBOURS)
_DV = np.array([0, -1, -1, -1, 0, 0, 1, 1, 1], dtype=np.intp)
_DU = np.array([0, -1, 0, 1, -1, 1, -1, 0, 1], dtype=np.intp)


@njit(inline="always")
def _dot3(a0, a1, a2, b0, b1, b2):
    """a . b in numpy einsum's order for a length-3 axis."""
    return (a0 * b0 + a2 * b2) + a1 * b1


@njit(**_OPTS)
def points_into(Z, fx, fy, cx, cy, min_depth, max_depth, vertices, valid):
    """Fill ``vertices`` (H, W, 3; NaN at holes) and ``valid`` from the depth ``Z``:
    x = (u - c_x) Z / f_x, y = (v - c_y) Z / f_y, z = Z for finite min_depth <= Z < max_depth."""
    H, W = Z.shape
    for v in range(H):
        for u in range(W):
            z = Z[v, u]
            good = np.isfinite(z) and z >= min_depth and z < max_depth
            valid[v, u] = good
            if good:
                vertices[v, u, 0] = (u - cx) * z / fx
                vertices[v, u, 1] = (v - cy) * z / fy
                vertices[v, u, 2] = z
            else:
                vertices[v, u, 0] = np.nan
                vertices[v, u, 1] = np.nan
                vertices[v, u, 2] = np.nan


@njit(**_OPTS)
def normals_into(V, valid, k, jump_factor, n, ok):
    """Fill ``n`` (H, W, 3; NaN where invalid) and ``ok`` (H, W) from the vertex map ``V``.

    n ~ (V(u+k) - V(u-k)) x (V(v+k) - V(v-k)), unit, oriented with n . x < 0; valid where
    the five stencil pixels are, both central depth steps are at most ``jump_factor * z``
    (``jump_factor = 2 k max_depth_jump``) and the cross product is not zero.
    """
    H, W = valid.shape
    nan = np.nan
    for v in range(H):
        for u in range(W):
            good = (k <= v < H - k) and (k <= u < W - k)
            if good:
                good = (valid[v, u] and valid[v, u + k] and valid[v, u - k]
                        and valid[v + k, u] and valid[v - k, u])
            if good:
                du0 = V[v, u + k, 0] - V[v, u - k, 0]
                du1 = V[v, u + k, 1] - V[v, u - k, 1]
                du2 = V[v, u + k, 2] - V[v, u - k, 2]
                dv0 = V[v + k, u, 0] - V[v - k, u, 0]
                dv1 = V[v + k, u, 1] - V[v - k, u, 1]
                dv2 = V[v + k, u, 2] - V[v - k, u, 2]
                c0 = du1 * dv2 - du2 * dv1
                c1 = du2 * dv0 - du0 * dv2
                c2 = du0 * dv1 - du1 * dv0
                jump = jump_factor * V[v, u, 2]
                norm = np.sqrt(_dot3(c0, c1, c2, c0, c1, c2))
                good = abs(du2) <= jump and abs(dv2) <= jump and norm > 0
            if good:
                facing = _dot3(c0, c1, c2, V[v, u, 0], V[v, u, 1], V[v, u, 2])
                sign = (-1.0 if facing > 0 else 1.0) / norm
                n[v, u, 0] = c0 * sign
                n[v, u, 1] = c1 * sign
                n[v, u, 2] = c2 * sign
            else:
                n[v, u, 0] = nan
                n[v, u, 1] = nan
                n[v, u, 2] = nan
            ok[v, u] = good


@njit(**_OPTS)
def associate_walk(x, rows, cols, vertices, valid, walk_steps, best):
    """The 3x3 walk from pixels (``rows``, ``cols``) for the points ``x`` (m, 3).

    Each step moves a point to the neighbour whose valid vertex is nearest in 3-D (the
    first of equals, the centre first) and stops it when that is the centre. ``rows``,
    ``cols`` are updated in place; ``best`` receives the squared distance of the last
    step's choice (``inf`` with no valid pixel around).
    """
    H, W = valid.shape
    for m in range(x.shape[0]):
        r0, c0 = rows[m], cols[m]
        x0, x1, x2 = x[m, 0], x[m, 1], x[m, 2]
        d_best = np.inf
        for _ in range(max(1, walk_steps)):
            k_best, d_best = 0, np.inf
            r_best, c_best = r0, c0
            for k in range(9):
                r = min(max(r0 + _DV[k], 0), H - 1)
                c = min(max(c0 + _DU[k], 0), W - 1)
                if k == 0:
                    r_best, c_best = r, c
                if not valid[r, c]:
                    continue
                e0 = vertices[r, c, 0] - x0
                e1 = vertices[r, c, 1] - x1
                e2 = vertices[r, c, 2] - x2
                d2 = _dot3(e0, e1, e2, e0, e1, e2)
                if d2 < d_best:
                    k_best, d_best, r_best, c_best = k, d2, r, c
            r0, c0 = r_best, c_best
            if k_best == 0:
                break
        rows[m], cols[m] = r0, c0
        best[m] = d_best


@njit(**_OPTS)
def associate_points(x, fx, fy, cx, cy, vertices, valid, walk_steps, max_distance,
                     test_normals, min_cos, nx, vertex_normals, index, distance):
    """Project, walk and accept, per point: the whole of
    :func:`~probrob.cooperative.kernels.projective_associate` (its projection
    ``u = f_x x / z + c_x``, rounding half to even, the walk of :func:`associate_walk` and
    :func:`~probrob.cooperative.kernels.accept_matches`), into ``index`` and ``distance``."""
    H, W = valid.shape
    rc = np.empty(1, dtype=np.intp)
    cc = np.empty(1, dtype=np.intp)
    best = np.empty(1)
    for m in range(x.shape[0]):
        index[m], distance[m] = -1, np.inf
        z = x[m, 2]
        zi = 1.0 / z if z > 0 else np.nan
        u = fx * x[m, 0] * zi + cx
        v = fy * x[m, 1] * zi + cy
        if not (np.isfinite(u) and u > -0.5 and u < W - 0.5 and v > -0.5 and v < H - 0.5):
            continue
        rc[0], cc[0] = np.intp(np.rint(v)), np.intp(np.rint(u))
        associate_walk(x[m:m + 1], rc, cc, vertices, valid, walk_steps, best)
        d = np.sqrt(best[0])
        if not d <= max_distance:
            continue
        k = rc[0] * W + cc[0]
        if test_normals:
            r, c = rc[0], cc[0]
            cos = _dot3(nx[m, 0], nx[m, 1], nx[m, 2], vertex_normals[r, c, 0],
                        vertex_normals[r, c, 1], vertex_normals[r, c, 2])
            if not cos >= min_cos:
                continue
        index[m], distance[m] = k, d


def fast_depth_to_points(depth, K, min_depth: float = 1e-3, max_depth: float = np.inf):
    """:func:`~probrob.cooperative.kernels.depth_to_points` in one compiled pass (same
    arguments, same results bit for bit)."""
    from probrob.cooperative.kernels import depth_mask
    from probrob.geometry.camera import intrinsics_parts

    Z = np.ascontiguousarray(depth, dtype=np.float64)
    if Z.ndim != 2 or Z.shape[0] < 3 or Z.shape[1] < 3 or not 0 <= min_depth < max_depth:
        depth_mask(Z, min_depth, max_depth)                    # raises the numpy form's error
    fx, fy, cx, cy = (float(a) for a in intrinsics_parts(K))
    vertices = np.empty((*Z.shape, 3))
    valid = np.empty(Z.shape, dtype=np.bool_)
    points_into(Z, fx, fy, cx, cy, float(min_depth), float(max_depth), vertices, valid)
    return vertices, valid


def fast_normals_from_vertices(vertices, valid, max_depth_jump: float = 0.05, step: int = 1):
    """:func:`~probrob.cooperative.kernels.normals_from_vertices` in one compiled pass (same
    arguments, same results bit for bit)."""
    if step < 1:
        raise ValueError(f"step: expected a positive integer, got {step}")
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    ok = np.ascontiguousarray(valid, dtype=np.bool_)
    n = np.empty_like(V)
    out_ok = np.empty_like(ok)
    normals_into(V, ok, int(step), 2 * step * max_depth_jump, n, out_ok)
    return n, out_ok


def fast_projective_associate(points, normals, vertices, vertex_normals, valid, K, *,
                              max_distance: float, max_normal_angle_deg: float = 180.0,
                              walk_steps: int = 3):
    """:func:`~probrob.cooperative.kernels.projective_associate` in one compiled pass (same
    signature, same results bit for bit on maps whose valid pixels have finite vertices, as
    :class:`~probrob.cooperative.frames.DepthFrame` makes them)."""
    from probrob.geometry.camera import intrinsics_parts

    fx, fy, cx, cy = intrinsics_parts(K)
    x = np.ascontiguousarray(points, dtype=np.float64)
    test_normals = (normals is not None and vertex_normals is not None
                    and max_normal_angle_deg < 180.0)
    nx = np.ascontiguousarray(normals if test_normals else x[:0], dtype=np.float64)
    vn = np.ascontiguousarray(vertex_normals if test_normals else vertices, dtype=np.float64)
    index = np.empty(len(x), dtype=np.intp)
    distance = np.empty(len(x))
    associate_points(x, fx, fy, cx, cy, np.ascontiguousarray(vertices, dtype=np.float64),
                     np.ascontiguousarray(valid, dtype=np.bool_), int(walk_steps),
                     float(max_distance), test_normals,
                     float(np.cos(np.deg2rad(max_normal_angle_deg))), nx, vn, index, distance)
    return index, distance
