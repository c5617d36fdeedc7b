"""The robot dependency graph (Wang et al. 2015, Section 3.4): overlap ratios as edge
weights, a maximum-weight spanning tree rooted at a reference robot, and global poses
composed along the tree.

Robots are nodes; an edge (a, b) carries the overlap ratio w_ab of their depth views, so
relative poses are taken where the views share the most. Robots the tree does not reach
are reported as disconnected and get no pose.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

from probrob.cooperative.frames import DepthFrame
from probrob.cooperative.jit import fast_projective_associate
from probrob.core.se3 import check_rigid, invert

__all__ = ["overlap_ratio", "edge_overlap", "overlap_matrix", "DependencyTree",
           "dependency_tree", "GlobalPoses", "compose_global_poses"]


def overlap_ratio(frame_a: DepthFrame, frame_b: DepthFrame, T_ab: ArrayLike, *,
                  max_distance: float = 0.05, stride: int = 4) -> float:
    """Fraction of a's valid pixels that robot b also sees, given M_ab.

    w_ab = |{x in Z_a : |M_ab^-1 x - nearest of Z_b in 3x3 around its projection| <= d}| / |Z_a|,
    on every ``stride``-th pixel in each direction. Points that project outside b's image,
    behind b, or onto a different (occluding or occluded) surface do not count.
    """
    T = check_rigid(T_ab, "T_ab")
    if stride < 1:
        raise ValueError(f"stride: expected a positive integer, got {stride}")
    sub = np.zeros(frame_a.shape, dtype=bool)
    sub[::stride, ::stride] = True
    i = np.flatnonzero(frame_a.valid & sub)
    if i.size == 0:
        return 0.0
    T_ba = invert(T)
    x = np.take(frame_a.vertices.reshape(-1, 3), i, axis=0) @ T_ba[:3, :3].T + T_ba[:3, 3]
    j, _ = fast_projective_associate(x, None, frame_b.vertices, None, frame_b.valid, frame_b.K,
                                max_distance=max_distance, walk_steps=1)
    return float(np.mean(j >= 0))


def edge_overlap(frame_a: DepthFrame, frame_b: DepthFrame, T_ab: ArrayLike, **options) -> float:
    """Symmetric edge weight  (w_ab + w_ba) / 2  (options as :func:`overlap_ratio`)."""
    T = check_rigid(T_ab, "T_ab")
    return 0.5 * (overlap_ratio(frame_a, frame_b, T, **options)
                  + overlap_ratio(frame_b, frame_a, invert(T), **options))


def overlap_matrix(frames: Sequence[DepthFrame],
                   relative_poses: Mapping[tuple[int, int], ArrayLike], **options
                   ) -> NDArray[np.float64]:
    """Symmetric (n, n) matrix of :func:`edge_overlap` for the pairs with a pose M_ij.

    Pairs without an entry (not neighbours: no initial pose) get weight 0.
    """
    n = len(frames)
    W = np.zeros((n, n))
    for (i, j), T in relative_poses.items():
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(f"relative_poses: expected pairs of distinct robots in "
                             f"[0, {n}), got {(i, j)}")
        W[i, j] = W[j, i] = edge_overlap(frames[i], frames[j], T, **options)
    return W


@dataclass(frozen=True)
class DependencyTree:
    """Maximum-weight spanning tree of the robot graph, rooted at the reference robot.

    Attributes
    ----------
    root : int
    parent : tuple of int
        ``parent[i]`` is the robot i's pose is taken from; -1 for the root and for
        disconnected robots.
    order : tuple of int
        Robots reachable from the root, parents before children.
    disconnected : tuple of int
        Robots with no path to the root (no pose can be given to them).
    edges : tuple of (int, int, float)
        Tree edges (parent, child, weight) in ``order``.
    """

    root: int
    parent: tuple[int, ...]
    order: tuple[int, ...]
    disconnected: tuple[int, ...]
    edges: tuple[tuple[int, int, float], ...]

    @property
    def total_weight(self) -> float:
        return float(sum(w for _, _, w in self.edges))


def dependency_tree(weights: ArrayLike, root: int = 0, min_weight: float = 0.0) -> DependencyTree:
    """Maximum-weight spanning tree of the overlap graph (scipy MST of the negated weights).

    Parameters
    ----------
    weights : array_like of shape (n, n)
        Overlap ratios w_ij >= 0; an asymmetric matrix is symmetrised as (W + W') / 2.
        0 (or <= ``min_weight``) means no edge.
    root : int
        The reference robot, whose frame the global poses are expressed in.
    min_weight : float
        Edges with weight <= this are dropped (too little overlap to trust).
    """
    W = np.asarray(weights, dtype=np.float64)
    if W.ndim != 2 or W.shape[0] != W.shape[1] or W.shape[0] == 0:
        raise ValueError(f"weights: expected a square (n, n) matrix, got shape {W.shape}")
    if not np.all(np.isfinite(W)) or np.any(W < 0):
        raise ValueError("weights: expected finite, non-negative overlap ratios")
    n = W.shape[0]
    if not (isinstance(root, (int, np.integer)) and 0 <= root < n):
        raise ValueError(f"root: expected a robot index in [0, {n}), got {root}")
    W = 0.5 * (W + W.T)
    W[W <= min_weight] = 0.0
    np.fill_diagonal(W, 0.0)
    mst = minimum_spanning_tree(csr_matrix(-W))            # max-weight tree = MST of -w
    order, pred = breadth_first_order(mst, int(root), directed=False, return_predecessors=True)
    parent = [-1] * n
    for child in order[1:]:
        parent[int(child)] = int(pred[child])
    reached = set(int(i) for i in order)
    edges = tuple((parent[c], int(c), float(W[parent[c], c])) for c in order[1:])
    return DependencyTree(int(root), tuple(parent), tuple(int(i) for i in order),
                          tuple(i for i in range(n) if i not in reached), edges)


@dataclass(frozen=True, eq=False)
class GlobalPoses:
    """Poses of the robots' cameras in the reference robot's camera frame.

    Attributes
    ----------
    root : int
    poses : dict of int -> ndarray of shape (4, 4)
        ``T_root_i`` for every robot connected to the root (``T_root_root`` = I).
    disconnected : tuple of int
        Robots without a pose.
    """

    root: int
    poses: dict[int, NDArray[np.float64]]
    disconnected: tuple[int, ...]

    def pose(self, robot: int) -> NDArray[np.float64]:
        """``T_root_robot``; ``ValueError`` for a disconnected robot (it has no pose)."""
        if robot not in self.poses:
            raise ValueError(f"robot: robot {robot} is disconnected from the reference robot "
                             f"{self.root}; it has no pose")
        return self.poses[robot]


def compose_global_poses(tree: DependencyTree,
                         relative_poses: Mapping[tuple[int, int], ArrayLike]) -> GlobalPoses:
    """T_root_c = T_root_parent M_parent,c along the tree (M_ji = M_ij^-1 if only (i, j) is given).

    Parameters
    ----------
    tree : DependencyTree
    relative_poses : mapping (i, j) -> array_like of shape (4, 4)
        M_ij, the pose of robot j's camera in robot i's camera frame; every tree edge needs
        one direction.
    """
    poses = {tree.root: np.eye(4)}
    for parent, child, _ in tree.edges:
        if (parent, child) in relative_poses:
            M = check_rigid(relative_poses[(parent, child)], f"relative_poses[{parent, child}]")
        elif (child, parent) in relative_poses:
            M = invert(relative_poses[(child, parent)])
        else:
            raise ValueError(f"relative_poses: expected a pose for tree edge {(parent, child)}")
        poses[child] = poses[parent] @ M
    return GlobalPoses(tree.root, poses, tree.disconnected)
