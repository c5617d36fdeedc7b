"""Polyhedral object models (B-reps) of CAD-like workpieces (Blessing, Lanser, Zierl, sec. 2).

A model is vertices, faces (vertex loops, counter-clockwise seen from outside, so the
outward normal follows the right-hand rule) and the feature edges between faces that are
not coplanar. Workpieces are prisms: a 2-D profile extruded, then turned so that they rest
on the ground plane z = 0 of the object frame, centred in x and y.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

__all__ = ["PolyhedralModel", "prism", "box", "plate", "wedge", "l_block", "hex_prism", "WORKPIECES",
           "face_normal", "face_flips", "symmetry_rotations"]


def face_normal(loop: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit normal of a planar polygon (Newell's method, right for non-convex loops).

    n = sum_i (p_i - p_{i+1}) x (p_i + p_{i+1}) / 2, normalised.
    """
    p, q = loop, np.roll(loop, -1, axis=0)
    n = 0.5 * np.cross(p - q, p + q).sum(axis=0)
    return n / np.linalg.norm(n)


@dataclass(frozen=True)
class PolyhedralModel:
    """A closed polyhedron.

    Attributes
    ----------
    name : str
    vertices : ndarray of shape (n_vertices, 3)
        Object frame, metres.
    faces : tuple of tuple of int
        Vertex loops, counter-clockwise seen from outside.
    convex : bool
        Whether the solid is convex (then back-face culling alone is the hidden-line test).
    edges : ndarray of shape (n_edges, 2), derived
        Feature edges (vertex index pairs) between non-coplanar faces.
    edge_faces : ndarray of shape (n_edges, 2), derived
        The two faces adjacent to each edge.
    normals : ndarray of shape (n_faces, 3), derived
        Outward unit normals.
    """

    name: str
    vertices: NDArray[np.float64]
    faces: tuple[tuple[int, ...], ...]
    convex: bool
    edges: NDArray[np.int64] = field(init=False, repr=False)
    edge_faces: NDArray[np.int64] = field(init=False, repr=False)
    normals: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self):
        V = np.asarray(self.vertices, dtype=np.float64)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 4 or not np.all(np.isfinite(V)):
            raise ValueError(f"vertices: expected a finite array of shape (n >= 4, 3), got {V.shape}")
        faces = tuple(tuple(int(i) for i in f) for f in self.faces)
        if any(len(f) < 3 or min(f) < 0 or max(f) >= len(V) for f in faces):
            raise ValueError("faces: expected loops of >= 3 valid vertex indices")
        normals = np.stack([face_normal(V[list(f)]) for f in faces])
        adjacent: dict[tuple[int, int], list[int]] = {}
        for k, f in enumerate(faces):
            for a, b in zip(f, f[1:] + f[:1]):
                adjacent.setdefault((min(a, b), max(a, b)), []).append(k)
        if any(len(v) != 2 for v in adjacent.values()):
            raise ValueError("faces: expected a closed surface (every edge shared by two faces)")
        keep = [(e, fs) for e, fs in sorted(adjacent.items())
                if abs(float(normals[fs[0]] @ normals[fs[1]])) < 1 - 1e-9]   # crease, not coplanar
        V.setflags(write=False)
        object.__setattr__(self, "vertices", V)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "edges", np.array([e for e, _ in keep], dtype=np.int64))
        object.__setattr__(self, "edge_faces", np.array([fs for _, fs in keep], dtype=np.int64))
        object.__setattr__(self, "normals", normals)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def centre(self) -> NDArray[np.float64]:
        """Centre of the bounding box, shape (3,) (the point the views look at)."""
        return 0.5 * (self.vertices.min(axis=0) + self.vertices.max(axis=0))

    @property
    def radius(self) -> float:
        """Largest distance of a vertex from :attr:`centre`."""
        return float(np.linalg.norm(self.vertices - self.centre, axis=1).max())

    def edge_points(self) -> NDArray[np.float64]:
        """Edge endpoints, shape (n_edges, 2, 3)."""
        return self.vertices[self.edges]


def prism(name: str, profile: ArrayLike, depth: float, rotation: Rotation | None = None,
          convex: bool = True) -> PolyhedralModel:
    """A 2-D profile (counter-clockwise in the xy-plane) extruded by ``depth`` along z.

    Faces: bottom (reversed profile), top, and one quad (p_i, p_i+1, p_i+1 + h, p_i + h) per
    profile edge, whose Newell normal (p_i+1 - p_i) x z points outwards for a CCW profile.
    The solid is then turned by ``rotation`` and shifted to rest on z = 0, centred in x, y.
    """
    P = np.asarray(profile, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
        raise ValueError(f"profile: expected shape (n >= 3, 2), got {P.shape}")
    if not depth > 0:
        raise ValueError(f"depth: expected > 0, got {depth}")
    area2 = np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    if area2 <= 0:
        raise ValueError("profile: expected a counter-clockwise polygon")
    n = len(P)
    V = np.vstack([np.column_stack([P, np.zeros(n)]), np.column_stack([P, np.full(n, depth)])])
    faces = [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    faces += [(i, (i + 1) % n, (i + 1) % n + n, i + n) for i in range(n)]
    if rotation is not None:
        V = rotation.apply(V)
    lo, hi = V.min(axis=0), V.max(axis=0)
    V = V - [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]]
    return PolyhedralModel(name, V, tuple(faces), convex)


_LAY_DOWN = Rotation.from_euler("x", 90, degrees=True)   # profile in xz, extruded along -y


def box(length: float = 0.12, width: float = 0.08, height: float = 0.05) -> PolyhedralModel:
    """A cuboid length x width x height (x, y, z)."""
    return prism("box", [[0, 0], [length, 0], [length, width], [0, width]], height)


def plate(length: float = 0.16, width: float = 0.10, thickness: float = 0.004) -> PolyhedralModel:
    """A thin plate: from above only (nearly) coplanar features, the paper's unstable case."""
    m = box(length, width, thickness)
    return PolyhedralModel("plate", m.vertices, m.faces, True)


def wedge(length: float = 0.12, width: float = 0.07, height: float = 0.06) -> PolyhedralModel:
    """A right-triangular prism: profile (0, 0), (length, 0), (0, height) in xz, width along y."""
    return prism("wedge", [[0, 0], [length, 0], [0, height]], width, _LAY_DOWN)


def l_block(length: float = 0.12, width: float = 0.06, height: float = 0.09,
            thickness: float = 0.03) -> PolyhedralModel:
    """An L-shaped block (non-convex): a foot ``length`` long and an upright ``height`` high."""
    t = thickness
    if not (0 < t < min(length, height)):
        raise ValueError(f"thickness: expected 0 < thickness < min(length, height), got {t}")
    profile = [[0, 0], [length, 0], [length, t], [t, t], [t, height], [0, height]]
    return prism("l_block", profile, width, _LAY_DOWN, convex=False)


def hex_prism(radius: float = 0.04, height: float = 0.06) -> PolyhedralModel:
    """A regular hexagonal prism (circumradius ``radius``) standing on a hexagon."""
    a = np.arange(6) * np.pi / 3
    return prism("hex_prism", np.column_stack([radius * np.cos(a), radius * np.sin(a)]), height)


#: the CAD-like workpieces of the toolbox, by name
WORKPIECES = {"box": box, "wedge": wedge, "l_block": l_block, "hex_prism": hex_prism, "plate": plate}


def _maps_onto(P: NDArray[np.float64], Q: NDArray[np.float64], tol: float) -> bool:
    """Whether every point of P has a point of Q within ``tol`` (same number of points)."""
    return len(P) == len(Q) and bool(np.all(np.linalg.norm(P[:, None] - Q[None], axis=2).min(axis=1) <= tol))


def face_flips(model: PolyhedralModel, tol: float = 1e-6) -> NDArray[np.float64]:
    """Half turns about face normals that map a face onto itself but not the solid.

    For a centrally symmetric face f (a rectangle: its vertices reflected through their
    centroid c are its vertices again) the half turn about its normal n through c,

        F(x) = R_n(pi) (x - c) + c,

    leaves the face where it is, so a pose ``T`` and ``T F`` project that face onto the
    same image lines. When f fills most of the view (a wedge seen along the normal of its
    slope) the two poses explain nearly the same edges: the 180 deg ambiguity that
    verification must decide. Half turns that map the whole solid onto itself (a box, a
    hexagonal prism) are symmetric equivalents, not rivals, and are left out.

    Returns
    -------
    ndarray of shape (n_flips, 4, 4)
        Object-frame transforms F (a pose's partner is ``T @ F``), one per distinct flip.
    """
    V = model.vertices
    out: list[NDArray[np.float64]] = []
    for f, n in zip(model.faces, model.normals):
        P = V[list(f)]
        c = P.mean(axis=0)
        if not _maps_onto(2 * c - P, P, tol):
            continue
        R = 2.0 * np.outer(n, n) - np.eye(3)                 # R_n(pi) = 2 n n' - I
        F = np.eye(4)
        F[:3, :3], F[:3, 3] = R, c - R @ c
        if _maps_onto(V @ R.T + F[:3, 3], V, 1e-6 * max(model.radius, 1.0)):
            continue                                           # a symmetry of the solid
        if any(np.allclose(F, G, atol=1e-9) for G in out):
            continue
        out.append(F)
    return np.array(out).reshape(-1, 4, 4)


def symmetry_rotations(model: PolyhedralModel, tol: float = 1e-6) -> NDArray[np.float64]:
    """The proper rotations about :attr:`~PolyhedralModel.centre` that map the solid onto itself.

    A pose ``T`` and ``T S`` (``S`` one of these, as a 4 x 4 transform about the centre) show
    the same image: symmetric equivalents, one hypothesis, not two. Found by aligning two
    anchor vertices a, b (a farthest from the centre c, b the one least collinear with a)
    with every vertex pair (i, j) of the same distances (Kabsch on a - c, b - c, their cross
    product) and keeping the rotations that map every vertex onto a vertex.

    Returns
    -------
    ndarray of shape (n_symmetries, 3, 3)
        The identity first; a box has 4 (half turns about its three axes), the hexagonal
        prism 12, the wedge and the L-block 1.
    """
    c = model.centre
    V = model.vertices - c
    scale = max(model.radius, 1e-12)
    eps = tol * max(scale, 1.0)
    rad = np.linalg.norm(V, axis=1)
    a = int(np.argmax(rad))
    cross = np.linalg.norm(np.cross(V[a], V), axis=1)
    b = int(np.argmax(cross))
    out = [np.eye(3)]
    if cross[b] <= eps * scale:                                  # all vertices on one line
        return np.array(out)

    def frame(p, q):
        n = np.cross(p, q)
        return np.column_stack([p, q, n / np.linalg.norm(n) * scale])

    A = frame(V[a], V[b])
    dab = np.linalg.norm(V[a] - V[b])
    for i in np.flatnonzero(np.abs(rad - rad[a]) <= eps):
        for j in np.flatnonzero((np.abs(rad - rad[b]) <= eps) & (np.abs(np.linalg.norm(V - V[i], axis=1) - dab) <= eps)):
            if i == j:
                continue
            U, _, Wt = np.linalg.svd(frame(V[i], V[j]) @ A.T)         # Kabsch: R A ~ B
            R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Wt)]) @ Wt
            if (_maps_onto(V @ R.T, V, 10 * eps) and not any(np.allclose(R, S, atol=1e-6) for S in out)):
                out.append(R)
    return np.array(out)
