"""2-D views of polyhedral models on a tessellated Gaussian sphere (Blessing, Lanser, Zierl, Fig. 4b).

Each triangle of an icosahedron subdivided twice (20 * 4^2 = 320 triangles) defines one
viewing direction, the unit vector through its centroid; the model is seen from there and
its visible edges projected. Visibility: a face is front-facing when its outward normal
points to the camera, ``n . (c - p) > 0``; an edge is a candidate when one of its two faces
is front-facing, which is the whole hidden-line test for convex parts. For non-convex parts
points along each edge are also tested against every front-facing face (ray-plane
intersection in front of the point and inside the face), and the occluded runs removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid, invert
from probrob.geometry.camera import project_from_pose
from probrob.recovery.camera import inside_polygon, look_at
from probrob.recovery.models import PolyhedralModel

__all__ = ["icosphere", "view_directions", "view_pose", "visible_edges", "project_edges",
           "ModelView", "model_views", "N_EDGE_SAMPLES"]

N_EDGE_SAMPLES = 24        # points per edge for the hidden-line test of non-convex parts


def icosphere(subdivisions: int = 2) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices on the unit sphere and triangles of a subdivided icosahedron.

    Every subdivision splits each triangle into four at its (re-normalised) edge midpoints:
    F = 20 * 4^s, V = 10 * 4^s + 2, E = 30 * 4^s.

    Returns
    -------
    vertices : ndarray of shape (10 * 4^s + 2, 3)
    faces : ndarray of shape (20 * 4^s, 3)
        Counter-clockwise seen from outside.
    """
    s = int(subdivisions)
    if s != subdivisions or not 0 <= s <= 5:
        raise ValueError(f"subdivisions: expected an integer in [0, 5], got {subdivisions!r}")
    g = (1 + np.sqrt(5)) / 2
    V = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g),
         (0, -1, -g), (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(v, float) / np.linalg.norm(v) for v in V]
    for _ in range(s):
        cache: dict[tuple[int, int], int] = {}

        def mid(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        F = [t for a, b, c in F for t in ((a, mid(a, b), mid(c, a)), (b, mid(b, c), mid(a, b)),
                                          (c, mid(c, a), mid(b, c)), (mid(a, b), mid(b, c), mid(c, a)))]
    return np.array(verts), np.array(F, dtype=np.int64)


def view_directions(subdivisions: int = 2) -> NDArray[np.float64]:
    """Unit directions through the triangle centroids of :func:`icosphere`, shape (20 * 4^s, 3)."""
    V, F = icosphere(subdivisions)
    c = V[F].mean(axis=1)
    return c / np.linalg.norm(c, axis=1, keepdims=True)


def view_pose(model: PolyhedralModel, direction: ArrayLike, distance: float,
              roll: float = 0.0) -> NDArray[np.float64]:
    """``T_camera_object`` of a camera at ``centre + distance * direction`` looking at the centre.

    ``roll`` (rad) turns the camera about its optical axis (the in-plane rotation of the view).
    """
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    if not distance > model.radius:
        raise ValueError(f"distance: expected more than the model radius {model.radius:.3f}, got {distance}")
    T_oc = look_at(model.centre + distance * d, model.centre)
    c, s = np.cos(roll), np.sin(roll)
    Rz = np.eye(4)
    Rz[:2, :2] = [[c, -s], [s, c]]
    return invert(T_oc @ Rz)


def _inside_faces(model: PolyhedralModel, X: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Whether points X (n, 3) lying in the planes of faces (n,) are inside them (crossing test)."""
    out = np.zeros(len(X), bool)
    for k in np.unique(faces):
        sel = faces == k
        loop = model.vertices[list(model.faces[k])]
        n = model.normals[k]
        u = loop[1] - loop[0]
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        P2 = np.column_stack([(loop - loop[0]) @ u, (loop - loop[0]) @ w])
        Q = np.column_stack([(X[sel] - loop[0]) @ u, (X[sel] - loop[0]) @ w])
        out[sel] = inside_polygon(Q, P2)
    return out


def visible_edges(model: PolyhedralModel, T_camera_object: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Visible parts of the model edges, in the object frame.

    Returns
    -------
    segments : ndarray of shape (n_visible, 2, 3)
        3-D endpoints of every visible (part of an) edge.
    edge_index : ndarray of shape (n_visible,)
        The model edge each segment belongs to.
    """
    T = check_rigid(T_camera_object, "T_camera_object")
    cam = invert(T)[:3, 3]                                         # camera centre, object frame
    V = model.vertices
    p0 = np.array([V[f[0]] for f in model.faces])
    front = np.einsum("ij,ij->i", model.normals, cam - p0) > 1e-12   # n . (c - p) > 0
    cand = np.flatnonzero(front[model.edge_faces].any(axis=1))
    E = model.edge_points()
    if model.convex:
        return E[cand], cand
    s = (np.arange(N_EDGE_SAMPLES) + 0.5) / N_EDGE_SAMPLES
    P = E[cand, 0, None, :] + s[None, :, None] * (E[cand, 1] - E[cand, 0])[:, None, :]   # (c, S, 3)
    P = P.reshape(-1, 3)
    owner = np.repeat(cand, N_EDGE_SAMPLES)
    occluded = np.zeros(len(P), bool)
    ray = P - cam                                                  # X = cam + lam (P - cam)
    for k in np.flatnonzero(front):
        n = model.normals[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (n @ p0[k] - cam @ n) / (ray @ n)
        own = (model.edge_faces[owner] == k).any(axis=1)           # an edge never hides itself
        hit = np.isfinite(lam) & (lam > 1e-9) & (lam < 1 - 1e-6) & ~own & ~occluded
        if hit.any():
            X = cam + lam[hit, None] * ray[hit]
            occluded[np.flatnonzero(hit)[_inside_faces(model, X, np.full(hit.sum(), k))]] = True
    vis = ~occluded.reshape(len(cand), N_EDGE_SAMPLES)
    segs, idx = [], []
    for e, v in zip(cand, vis):
        runs = np.flatnonzero(np.diff(np.concatenate([[0], v.astype(int), [0]])))
        for a, b in zip(runs[::2], runs[1::2]):                    # runs [a, b) of visible samples
            ta = 0.0 if a == 0 else s[a] - 0.5 / N_EDGE_SAMPLES
            tb = 1.0 if b == len(s) else s[b - 1] + 0.5 / N_EDGE_SAMPLES
            segs.append([E[e, 0] + ta * (E[e, 1] - E[e, 0]), E[e, 0] + tb * (E[e, 1] - E[e, 0])])
            idx.append(e)
    return np.array(segs, float).reshape(-1, 2, 3), np.array(idx, dtype=np.int64)


def project_edges(segments: NDArray[np.float64], T_camera_object: NDArray[np.float64],
                  K: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pixels of 3-D segments, shape (n, 2, 2)."""
    uv, _ = project_from_pose(T_camera_object, K, segments.reshape(-1, 3))
    return uv.reshape(-1, 2, 2)


@dataclass(frozen=True)
class ModelView:
    """One normalised perspective 2-D view of a model.

    Attributes
    ----------
    index : int
        Triangle of the Gaussian sphere.
    direction : ndarray of shape (3,)
        Unit vector from the model centre to the camera (object frame).
    T_camera_object : ndarray of shape (4, 4)
        The view's camera pose at the reference distance, roll 0.
    lines : ndarray of shape (n, 2, 2)
        Visible edges in normalised image coordinates ``(x/z, y/z)`` (K = I).
    edge_index : ndarray of shape (n,)
        Model edge of each line.
    """

    index: int
    direction: NDArray[np.float64]
    T_camera_object: NDArray[np.float64]
    lines: NDArray[np.float64]
    edge_index: NDArray[np.int64]


def model_views(model: PolyhedralModel, *, subdivisions: int = 2, distance: float | None = None,
                upper_hemisphere: bool = False) -> tuple[ModelView, ...]:
    """The normalised views of ``model`` from every triangle of the Gaussian sphere.

    Parameters
    ----------
    distance : float, optional
        Reference distance (default 8 model radii).
    upper_hemisphere : bool
        Keep only the views from above (direction z > 0): a workpiece lying on its base
        is never seen from below.
    """
    D = 8.0 * model.radius if distance is None else float(distance)
    out = []
    for i, d in enumerate(view_directions(subdivisions)):
        if upper_hemisphere and d[2] <= 0:
            continue
        T = view_pose(model, d, D)
        segs, idx = visible_edges(model, T)
        out.append(ModelView(i, d, T, project_edges(segs, T, np.eye(3)), idx))
    return tuple(out)
