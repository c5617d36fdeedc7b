"""Kernels of cooperative RGB-D relative pose estimation, in the notation of Wang, Şekercioğlu
and Drummond (2015), Section 3.5 and Algorithm 1.

Notation
--------
Z_a          depth image of robot a, shape (H, W), metres along the optical axis
K            intrinsics [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]] (pixel centres at integers)
x = (x, y, z) a point in a camera frame (OpenCV: z forward, x right, y down)
M_ab         relative pose of robot b in robot a's camera frame: x_a = M_ab x_b
             (``T_ab`` in :mod:`probrob.core.se3`)
S_a, C_b     sample points on Z_a and their corresponding points on Z_b
n            surface normal (unit, pointing towards the camera)
w            weight of one correspondence
G_1..G_6     the 6-D motion generators: translations along x, y, z, rotations about x, y, z
alpha        6-D motion vector; the update is  M_ab <- exp(sum_k alpha_k G_k) M_ab

Equations
---------
back-projection   x = (u - c_x) Z / f_x,  y = (v - c_y) Z / f_y,  z = Z
projection        u = f_x x / z + c_x,    v = f_y y / z + c_y
smoothing         bilateral filter on 1/Z (exact on planes, keeps depth edges)
normal            n ~ (V(u+s, v) - V(u-s, v)) x (V(u, v+s) - V(u, v-s)),  n . x < 0
association       project x with K_b, walk to the 3-D nearest vertex in 3x3 neighbourhoods
weight            w_i = (1 - d_i / d_max) sigma_z(1)^2 / (sigma_z(z_a)^2 + sigma_z(z_b)^2)
residual          r_i = n_i . (M_ab q_i - p_i)             (p_i on Z_a, q_i on Z_b)
Jacobian          J_ik = n_i . (G_k x~_i)[:3] = [n_i, x_i x n_i]_k
GN step           alpha = -(J' W J)^-1 J' W r
Kabsch            R = V diag(1, 1, det V U') U',  t = p_bar - R q_bar,  U S V' = svd(sum w q~ p~')
free space        x violates b's free space if  x_z < Z_b(project(x)) - margin

The weight function is not in the outline of the paper that we hold; see
:func:`bidirectional_weights` for the one used here and why.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import exp_se3
from probrob.geometry.camera import intrinsics_parts

__all__ = ["depth_mask", "depth_to_points", "smooth_inverse_depth",
           "normals_from_vertices", "sample_pixels", "project_points", "projective_associate",
           "free_space_violations", "kdtree_associate", "kinect_depth_std",
           "bidirectional_weights", "motion_generators", "point_to_plane_residuals",
           "point_to_plane_jacobian", "gauss_newton_step", "point_to_plane_update", "kabsch"]

# pixel offsets (dv, du) of the 3x3 neighbourhood, centre first (ties keep the centre)
_NEIGHBOURS = np.array([(0, 0), (-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1),
                        (1, -1), (1, 0), (1, 1)], dtype=np.intp)


def depth_mask(depth: ArrayLike, min_depth: float = 1e-3, max_depth: float = np.inf
               ) -> NDArray[np.bool_]:
    """Pixels with a depth: finite and min_depth <= Z < max_depth (holes, NaN, 0, far masked)."""
    Z = np.asarray(depth, dtype=np.float64)
    if Z.ndim != 2 or Z.shape[0] < 3 or Z.shape[1] < 3:
        raise ValueError(f"depth: expected an (H, W) image with H, W >= 3, got shape {Z.shape}")
    if not (0 <= min_depth < max_depth):
        raise ValueError(f"min_depth/max_depth: expected 0 <= min_depth < max_depth, got "
                         f"{min_depth}, {max_depth}")
    with np.errstate(invalid="ignore"):
        return np.isfinite(Z) & (Z >= min_depth) & (Z < max_depth)


def depth_to_points(depth: ArrayLike, K: ArrayLike, min_depth: float = 1e-3,
                    max_depth: float = np.inf) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Back-project a depth image into a vertex map; holes, NaN, zeros and far pixels masked.

    x = (u - c_x) Z / f_x,  y = (v - c_y) Z / f_y,  z = Z   for min_depth <= Z < max_depth.

    Parameters
    ----------
    depth : array_like of shape (H, W)
        Metres along the optical axis; NaN, inf, 0 or negative are holes.
    K : array_like of shape (3, 3)
    min_depth, max_depth : float
        Valid range; ``max_depth`` masks the renderer's "nothing hit" value (``far``).

    Returns
    -------
    vertices : ndarray of shape (H, W, 3)
        Camera-frame points, NaN where invalid.
    valid : ndarray of shape (H, W), bool
    """
    Z = np.asarray(depth, dtype=np.float64)
    fx, fy, cx, cy = intrinsics_parts(K)
    valid = depth_mask(Z, min_depth, max_depth)
    Zv = np.where(valid, Z, np.nan)
    v, u = np.indices(Z.shape, dtype=np.float64)
    vertices = np.stack([(u - cx) * Zv / fx, (v - cy) * Zv / fy, Zv], axis=-1)
    return vertices, valid


def smooth_inverse_depth(depth: ArrayLike, valid: NDArray[np.bool_], window: int = 5,
                         sigma_px: float = 2.0, sigma_disparity: float = 0.01
                         ) -> NDArray[np.float64]:
    """Edge-preserving smoothing of a depth image: a bilateral filter on 1 / Z.

    1/Z' = sum_j g_s(|u_j - u|) g_r(|1/Z_j - 1/Z|) (1/Z_j) / sum_j g_s g_r   (cv2.bilateralFilter)

    A plane is linear in inverse depth (n . x = d gives 1/Z = n . K^-1 (u, v, 1) / d), so
    the filter leaves planes exact; Kinect noise is nearly constant in disparity
    (sigma_z / z^2 ~ 2e-3 per metre), so one range sigma ``sigma_disparity`` (1/m) fits all
    ranges, and depth edges (large steps in 1/Z) are kept. Holes (0 in 1/Z) get no weight
    from valid pixels and stay holes.

    Returns
    -------
    ndarray of shape (H, W): smoothed depth, NaN where ``valid`` is False
    """
    import cv2                                               # OpenCV only for this filter

    Z = np.asarray(depth, dtype=np.float64)
    inv = np.zeros(Z.shape, dtype=np.float32)
    inv[valid] = 1.0 / Z[valid]
    out = cv2.bilateralFilter(inv, window, sigma_disparity, sigma_px)
    with np.errstate(divide="ignore"):
        return np.where(valid & (out > 0), 1.0 / out.astype(np.float64), np.nan)


def normals_from_vertices(vertices: NDArray[np.float64], valid: NDArray[np.bool_],
                          max_depth_jump: float = 0.05, step: int = 1
                          ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Normals by the cross product of neighbour differences in the depth image.

    n ~ (V(u+s, v) - V(u-s, v)) x (V(u, v+s) - V(u, v-s)),  |n| = 1,  oriented with n . x < 0,
    s = ``step`` (1: the nearest neighbours; larger is smoother on noisy depth).
    A normal is invalid at the border, next to a hole, or across a depth jump
    |Z(u+s) - Z(u-s)| > 2 s max_depth_jump Z (likewise in v): an occluding edge, not a surface.

    Parameters
    ----------
    vertices : ndarray of shape (H, W, 3)
    valid : ndarray of shape (H, W), bool
    max_depth_jump : float
        Relative depth step per pixel beyond which neighbours are not on one surface.
    step : int
        Half-width of the difference stencil, in pixels.

    Returns
    -------
    normals : ndarray of shape (H, W, 3), NaN where invalid
    valid_normals : ndarray of shape (H, W), bool (a subset of ``valid``)
    """
    if step < 1:
        raise ValueError(f"step: expected a positive integer, got {step}")
    V, k = vertices, step
    H, W = valid.shape
    inner = (slice(k, H - k), slice(k, W - k))
    ok = np.zeros_like(valid)
    ok[inner] = (valid[inner] & valid[k:H - k, 2 * k:] & valid[k:H - k, :W - 2 * k]
                 & valid[2 * k:, k:W - k] & valid[:H - 2 * k, k:W - k])
    du = V[k:H - k, 2 * k:] - V[k:H - k, :W - 2 * k]      # V(u+s, v) - V(u-s, v)
    dv = V[2 * k:, k:W - k] - V[:H - 2 * k, k:W - k]      # V(u, v+s) - V(u, v-s)
    z = V[inner][..., 2]
    c = np.empty_like(du)                                 # c = du x dv
    c[..., 0] = du[..., 1] * dv[..., 2] - du[..., 2] * dv[..., 1]
    c[..., 1] = du[..., 2] * dv[..., 0] - du[..., 0] * dv[..., 2]
    c[..., 2] = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        # an occluding edge: a central difference larger than the allowed jump on each side
        jump = 2 * k * max_depth_jump * z
        ok[inner] &= (np.abs(du[..., 2]) <= jump) & (np.abs(dv[..., 2]) <= jump)
        norm = np.sqrt(np.einsum("...i,...i->...", c, c))
        sign = np.where(np.einsum("...i,...i->...", c, V[inner]) > 0, -1.0, 1.0) / norm
    ok[inner] &= norm > 0
    n = np.full_like(V, np.nan)
    n[inner] = c * sign[..., None]                        # unit, n . x < 0
    n[~ok] = np.nan
    return n, ok


def sample_pixels(mask: NDArray[np.bool_], n_samples: int, rng: np.random.Generator,
                  candidates: NDArray[np.intp] | None = None) -> NDArray[np.intp]:
    """Flat indices of ``min(n_samples, mask.sum())`` pixels drawn uniformly without replacement.

    S_a = {x_i | i ~ U(valid pixels of Z_a)}  (Algorithm 1, steps 5-6). ``candidates``, if
    given, is ``np.flatnonzero(mask)`` computed once (a frame's valid pixels).
    """
    if n_samples < 1:
        raise ValueError(f"n_samples: expected a positive integer, got {n_samples}")
    if candidates is None:
        candidates = np.flatnonzero(mask)
    if candidates.size <= n_samples:
        return candidates
    return np.sort(rng.choice(candidates, size=n_samples, replace=False))


def project_points(points: NDArray[np.float64], K: ArrayLike
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixel coordinates ``(u, v)`` of camera-frame points; NaN for points with z <= 0.

    u = f_x x / z + c_x,  v = f_y y / z + c_y: the pinhole of
    :func:`probrob.geometry.camera.project` written per coordinate, as the association
    (the exercise's kernel) uses it, with NaN rather than a meaningless pixel behind the
    camera (a test holds the two together).
    """
    fx, fy, cx, cy = intrinsics_parts(K)
    z = points[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        zi = np.where(z > 0, 1.0 / z, np.nan)
    return fx * points[:, 0] * zi + cx, fy * points[:, 1] * zi + cy


def projective_associate(points: NDArray[np.float64], normals: NDArray[np.float64] | None,
                         vertices: NDArray[np.float64], vertex_normals: NDArray[np.float64] | None,
                         valid: NDArray[np.bool_], K: ArrayLike, *, max_distance: float,
                         max_normal_angle_deg: float = 180.0, walk_steps: int = 3
                         ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Projective data association by "project and walk" in a 3x3 neighbourhood.

    Each point (already in the destination camera frame) is projected with ``K`` to pixel
    (round(v), round(u)); then, up to ``walk_steps`` times, it moves to the pixel of its 3x3
    neighbourhood whose vertex is nearest in 3-D, and stops when the centre is nearest.
    A match is rejected if it is farther than ``max_distance`` or its normal differs by
    more than ``max_normal_angle_deg``. Per point, the loop it replaces is::

        v, u = round(project(x));  repeat: (v, u) = argmin_{3x3 around (v, u)} |V[v', u'] - x|

    Parameters
    ----------
    points : ndarray of shape (n, 3)
        Source points in the destination camera frame (``M^-1 p``).
    normals : ndarray of shape (n, 3) or None
        Their normals in the same frame (None: no angle test).
    vertices, vertex_normals : ndarrays of shape (H, W, 3)
        Destination vertex and normal maps (vertex_normals may be None).
    valid : ndarray of shape (H, W), bool
        Destination pixels that may be matched.
    K : array_like of shape (3, 3)
        Destination intrinsics.

    Returns
    -------
    index : ndarray of shape (n,), intp
        Flat destination pixel of each match, -1 where none.
    distance : ndarray of shape (n,)
        3-D distance to the match, inf where none.
    """
    H, W = valid.shape
    u, v = project_points(points, K)
    inside = np.isfinite(u) & (u > -0.5) & (u < W - 0.5) & (v > -0.5) & (v < H - 0.5)
    rows = np.rint(v[inside]).astype(np.intp)
    cols = np.rint(u[inside]).astype(np.intp)
    x = points[inside]
    flatV = vertices.reshape(-1, 3)
    flat_ok = valid.reshape(-1)
    best = np.full(len(x), np.inf)
    active = np.arange(len(x))                      # points still walking
    for _ in range(max(1, walk_steps)):
        r = np.clip(rows[active, None] + _NEIGHBOURS[:, 0], 0, H - 1)   # (m, 9)
        c = np.clip(cols[active, None] + _NEIGHBOURS[:, 1], 0, W - 1)
        idx = r * W + c
        diff = np.take(flatV, idx, axis=0) - x[active, None, :]   # take: 5x faster than []
        d2 = np.einsum("mkj,mkj->mk", diff, diff)                      # |V[v', u'] - x|^2
        d2[~np.take(flat_ok, idx)] = np.inf
        k = np.argmin(d2, axis=1)
        m = np.arange(len(active))
        best[active] = d2[m, k]
        rows[active], cols[active] = r[m, k], c[m, k]
        active = active[k != 0]                      # the centre was nearest: stop there
        if active.size == 0:
            break
    return accept_matches(inside, rows * W + cols, best, normals, vertex_normals,
                          max_distance, max_normal_angle_deg)


def accept_matches(inside: NDArray[np.bool_], pixel: NDArray[np.intp], d2: NDArray[np.float64],
                   normals: NDArray[np.float64] | None,
                   vertex_normals: NDArray[np.float64] | None, max_distance: float,
                   max_normal_angle_deg: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """The rejections of :func:`projective_associate` after the walk: the flat pixels
    ``pixel`` and squared distances ``d2`` of the points ``inside`` the image, kept where
    the distance is at most ``max_distance`` and the normals differ by at most
    ``max_normal_angle_deg``; -1 and inf elsewhere."""
    index = np.full(len(inside), -1, dtype=np.intp)
    index[inside] = pixel
    d_all = np.full(len(inside), np.inf)
    d_all[inside] = d2
    distance = np.sqrt(d_all)
    ok = distance <= max_distance
    if normals is not None and vertex_normals is not None and max_normal_angle_deg < 180.0:
        cos_ij = np.einsum("ij,ij->i", normals, vertex_normals.reshape(-1, 3)[np.maximum(index, 0)])
        with np.errstate(invalid="ignore"):
            ok &= cos_ij >= np.cos(np.deg2rad(max_normal_angle_deg))
    return np.where(ok, index, -1), np.where(ok, distance, np.inf)


def free_space_violations(points: NDArray[np.float64], vertices: NDArray[np.float64],
                          valid: NDArray[np.bool_], K: ArrayLike, margin: float
                          ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Points that the destination camera should have seen but looked through (beam test).

    A point x (destination frame) that projects onto a pixel with measured depth Z_b is
    consistent if it lies on that surface or behind it (occluded); it violates free space
    if  x_z < Z_b(round(u), round(v)) - margin,  i.e. b's ray passed through where the point
    should be. Misaligned views produce many violations, correct ones almost none (the
    beam-based view of the authors' earlier relative pose work).

    Returns
    -------
    violates : ndarray of shape (n,), bool
    checked : ndarray of shape (n,), bool
        Points in front of the camera, inside the image, on a pixel with depth.
    """
    H, W = valid.shape
    u, v = project_points(points, K)
    checked = np.isfinite(u) & (u > -0.5) & (u < W - 0.5) & (v > -0.5) & (v < H - 0.5)
    flat = (np.rint(np.where(checked, v, 0)).astype(np.intp) * W
            + np.rint(np.where(checked, u, 0)).astype(np.intp))
    checked &= np.take(valid.reshape(-1), flat)
    Z_b = np.take(vertices.reshape(-1, 3)[:, 2], flat)
    with np.errstate(invalid="ignore"):
        violates = checked & (points[:, 2] < Z_b - margin)
    return violates, checked


def kdtree_associate(points: NDArray[np.float64], normals: NDArray[np.float64] | None, tree,
                     tree_indices: NDArray[np.intp], vertex_normals: NDArray[np.float64] | None,
                     *, max_distance: float, max_normal_angle_deg: float = 180.0
                     ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Nearest-neighbour association in 3-D with a ``scipy.spatial.cKDTree`` (the baseline).

    Same outputs and rejections as :func:`projective_associate`; ``tree`` is built on the
    destination's valid vertices and ``tree_indices`` maps tree rows to flat pixels.
    """
    distance, row = tree.query(points, k=1, distance_upper_bound=max_distance)
    ok = np.isfinite(distance)
    index = np.where(ok, tree_indices[np.minimum(row, len(tree_indices) - 1)], -1)
    if normals is not None and vertex_normals is not None and max_normal_angle_deg < 180.0:
        cos_ij = np.sum(normals * vertex_normals.reshape(-1, 3)[np.maximum(index, 0)], axis=-1)
        with np.errstate(invalid="ignore"):
            ok &= cos_ij >= np.cos(np.deg2rad(max_normal_angle_deg))
    return np.where(ok, index, -1), np.where(ok, distance, np.inf)


def kinect_depth_std(z: ArrayLike, sigma_0: float = 0.0012, k: float = 0.0019,
                     z_0: float = 0.4) -> NDArray[np.float64]:
    """Axial depth noise of a Kinect:  sigma_z(z) = sigma_0 + k (z - z_0)^2  (metres).

    Defaults from C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect sensor noise for
    improved 3D reconstruction and tracking", 3DIMPVT 2012, eq. 2 (angle term dropped).
    """
    z = np.asarray(z, dtype=np.float64)
    return sigma_0 + k * (z - z_0) ** 2


def bidirectional_weights(distance: NDArray[np.float64], z_a: NDArray[np.float64],
                          z_b: NDArray[np.float64], max_distance: float) -> NDArray[np.float64]:
    """Weight of each correspondence, applied alike to both directions (Algorithm 1, step 8).

    w_i = (1 - d_i / d_max) * sigma_z(1 m)^2 / (sigma_z(z_a,i)^2 + sigma_z(z_b,i)^2)

    The same function weights the forward set w(S_a, C_b) and the backward set
    w(S_b, C_a), so the cost is  E = sum_fwd w r^2 + sum_bwd w r^2.  The paper's own
    weight function is not in the outline we hold; this one combines the linear distance
    weight of Rusinkiewicz & Levoy ("Efficient variants of the ICP algorithm", 3DIM 2001)
    with the inverse depth variance of both measurements (the paper's Section 2.2: Kinect
    depth noise grows with range), so far, noisy points count less.

    Parameters
    ----------
    distance : ndarray of shape (n,)
        3-D distance of each correspondence (<= max_distance).
    z_a, z_b : ndarrays of shape (n,)
        Depth of the two points in their own cameras.
    max_distance : float

    Returns
    -------
    ndarray of shape (n,), in [0, 1] up to the variance ratio
    """
    linear = np.clip(1.0 - distance / max_distance, 0.0, 1.0)           # 1 - d / d_max
    var = kinect_depth_std(z_a) ** 2 + kinect_depth_std(z_b) ** 2       # sigma_a^2 + sigma_b^2
    return linear * (float(kinect_depth_std(1.0)) ** 2 / var)


def motion_generators() -> NDArray[np.float64]:
    """The six generators G_k of SE(3), shape (6, 4, 4): translations x, y, z; rotations x, y, z.

    exp(sum_k alpha_k G_k) is :func:`probrob.core.se3.exp_se3` of ``alpha`` (rho, phi).
    """
    G = np.zeros((6, 4, 4))
    G[0, 0, 3] = G[1, 1, 3] = G[2, 2, 3] = 1.0
    G[3, 2, 1], G[3, 1, 2] = 1.0, -1.0           # rotation about x
    G[4, 0, 2], G[4, 2, 0] = 1.0, -1.0           # rotation about y
    G[5, 1, 0], G[5, 0, 1] = 1.0, -1.0           # rotation about z
    return G


def point_to_plane_residuals(M: NDArray[np.float64], p: NDArray[np.float64],
                             q: NDArray[np.float64], n: NDArray[np.float64]
                             ) -> NDArray[np.float64]:
    """r_i = n_i . (M q_i - p_i), shape (n,): p on Z_a, q on Z_b, n in a's frame."""
    Mq = q @ M[:3, :3].T + M[:3, 3]
    return np.sum(n * (Mq - p), axis=1)


def point_to_plane_jacobian(x: NDArray[np.float64], n: NDArray[np.float64]
                            ) -> NDArray[np.float64]:
    """J_ik = n_i . (G_k x~_i)[:3] for M <- exp(sum alpha_k G_k) M, shape (n, 6).

    ``x`` is the point the update moves, in a's frame: M q_i when the plane is a's (the
    sample came from b), p_i when the plane is b's rotated into a (the sample came from
    a; then r_i = n_i . (M q_i - p_i) with n_i = R n_b,i). Written in the closed form
    [n_i, x_i x n_i]; a test holds it against the generators and a numerical derivative.
    """
    J = np.empty((len(x), 6))
    J[:, :3] = n                                                   # G_1..3: translations
    J[:, 3] = x[:, 1] * n[:, 2] - x[:, 2] * n[:, 1]                # G_4..6: rotations,
    J[:, 4] = x[:, 2] * n[:, 0] - x[:, 0] * n[:, 2]                # n . (e_k x x) = (x x n)_k
    J[:, 5] = x[:, 0] * n[:, 1] - x[:, 1] * n[:, 0]
    return J


def gauss_newton_step(J: NDArray[np.float64], r: NDArray[np.float64], w: NDArray[np.float64],
                      rcond: float = 1e-10) -> NDArray[np.float64] | None:
    """alpha = -(J' W J)^-1 J' W r, shape (6,); None when J' W J is (near) singular.

    Singular means the geometry does not constrain all six motions (for example a single
    plane), so there is no unique update.
    """
    JW = J * w[:, None]
    A = JW.T @ J                                          # J' W J
    b = JW.T @ r                                          # J' W r
    eig = np.linalg.eigvalsh(A)
    if not np.all(np.isfinite(eig)) or eig[-1] <= 0 or eig[0] < rcond * eig[-1]:
        return None
    return -np.linalg.solve(A, b)


def point_to_plane_update(M: NDArray[np.float64], p: NDArray[np.float64],
                          q: NDArray[np.float64], n: NDArray[np.float64],
                          x: NDArray[np.float64], w: NDArray[np.float64]
                          ) -> NDArray[np.float64] | None:
    """One point-to-plane Gauss-Newton update of M_ab (Algorithm 1, step 9).

    r_i = n_i . (M q_i - p_i),  J_ik = n_i . (G_k x~_i)[:3],
    alpha = -(J' W J)^-1 J' W r,  M <- exp(sum_k alpha_k G_k) M.

    Parameters
    ----------
    M : ndarray of shape (4, 4)
    p, q, n, x : ndarrays of shape (m, 3)
        Points on Z_a, points on Z_b, plane normals in a's frame and the points the update
        moves (see :func:`point_to_plane_jacobian`).
    w : ndarray of shape (m,)

    Returns
    -------
    ndarray of shape (4, 4), or None when J'WJ is singular
    """
    r = point_to_plane_residuals(M, p, q, n)                  # r_i = n_i . (M q_i - p_i)
    alpha = gauss_newton_step(point_to_plane_jacobian(x, n), r, w)
    return None if alpha is None else exp_se3(alpha) @ M       # exp(sum alpha_k G_k) M


def kabsch(P: ArrayLike, Q: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """Rigid transform T (4, 4) minimising sum_i w_i |P_i - (R Q_i + t)|^2 (Kabsch / Umeyama).

    H = sum_i w_i (Q_i - q_bar)(P_i - p_bar)',  U S V' = svd(H),
    R = V diag(1, 1, det(V U')) U',  t = p_bar - R q_bar.

    Parameters
    ----------
    P, Q : array_like of shape (m, 3), m >= 3
        Corresponding points; the result maps Q onto P (``T_ab`` for P in a, Q in b).
    weights : array_like of shape (m,), optional
        Non-negative, positive sum.
    """
    P = np.asarray(P, dtype=np.float64)
    Q = np.asarray(Q, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape != Q.shape or P.shape[0] < 3:
        raise ValueError(f"P/Q: expected two (m, 3) arrays with m >= 3, got {P.shape}, {Q.shape}")
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (len(P),) or np.any(w < 0) or not w.sum() > 0:
        raise ValueError(f"weights: expected {len(P)} non-negative weights with positive sum")
    w = w / w.sum()
    p_bar, q_bar = w @ P, w @ Q
    H = (Q - q_bar).T @ ((P - p_bar) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0])
    T = np.eye(4)
    T[:3, :3] = Vt.T @ D @ U.T
    T[:3, 3] = p_bar - T[:3, :3] @ q_bar
    return T
