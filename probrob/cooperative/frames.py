"""One robot's depth view, prepared once: vertex map, normal map and the mask of usable pixels."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.cooperative.jit import fast_depth_to_points, fast_normals_from_vertices
from probrob.cooperative.kernels import depth_mask, smooth_inverse_depth
from probrob.geometry.camera import check_camera_matrix

__all__ = ["DepthFrame"]


@dataclass(frozen=True, eq=False)
class DepthFrame:
    """A depth image with its back-projection (Algorithm 1, step 1), ready for association.

    Attributes
    ----------
    depth : ndarray of shape (H, W)
        Metres along the optical axis, as given.
    K : ndarray of shape (3, 3)
    vertices : ndarray of shape (H, W, 3)
        Camera-frame points, NaN at holes.
    normals : ndarray of shape (H, W, 3)
        Unit normals towards the camera, NaN where not estimable.
    valid : ndarray of shape (H, W), bool
        Pixels with a point and a normal: the only ones sampled or matched.
    """

    depth: NDArray[np.float64]
    K: NDArray[np.float64]
    vertices: NDArray[np.float64]
    normals: NDArray[np.float64]
    valid: NDArray[np.bool_]

    @classmethod
    def from_depth(cls, depth: ArrayLike, K: ArrayLike, *, min_depth: float = 0.1,
                   max_depth: float = 10.0, max_depth_jump: float = 0.05,
                   smoothing_window: int = 5, normal_step: int = 2) -> "DepthFrame":
        """Back-project ``depth`` with ``K``; NaN, zero, negative and ``>= max_depth`` masked.

        As in KinectFusion, the vertices and normals come from the depth smoothed by a
        bilateral filter (here on 1/Z, exact on planes: see
        :func:`~probrob.cooperative.kernels.smooth_inverse_depth`); ``depth`` keeps the
        raw image.

        Parameters
        ----------
        depth : array_like of shape (H, W)
        K : array_like of shape (3, 3)
        min_depth, max_depth : float
            Metres; set ``max_depth`` to (or below) the renderer's ``far`` value.
        max_depth_jump : float
            Relative depth step per pixel treated as an occluding edge (no normal there).
        smoothing_window : int
            Bilateral filter diameter in pixels; 0 or 1 for no smoothing.
        normal_step : int
            Half-width of the normal stencil in pixels.
        """
        K = check_camera_matrix(K)
        if smoothing_window > 1:
            smooth = smooth_inverse_depth(depth, depth_mask(depth, min_depth, max_depth),
                                          smoothing_window)
            vertices, has_point = fast_depth_to_points(np.nan_to_num(smooth, nan=0.0), K, min_depth,
                                                  max_depth)
        else:
            vertices, has_point = fast_depth_to_points(depth, K, min_depth, max_depth)
        normals, has_normal = fast_normals_from_vertices(vertices, has_point, max_depth_jump,
                                                         normal_step)   # kernels' form, compiled
        for a in (vertices, normals, has_normal):
            a.setflags(write=False)
        d = np.array(depth, dtype=np.float64)
        d.setflags(write=False)
        K = K.copy()
        K.setflags(write=False)
        return cls(d, K, vertices, normals, has_normal)

    def __repr__(self) -> str:
        H, W = self.shape
        return f"DepthFrame({W}x{H}, valid={self.n_valid}, f_x={self.K[0, 0]:.1f})"

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.valid.shape

    @cached_property
    def valid_pixels(self) -> NDArray[np.intp]:
        """Flat indices of the usable pixels, ``np.flatnonzero(valid)`` (computed once)."""
        i = np.flatnonzero(self.valid)
        i.setflags(write=False)
        return i

    @property
    def n_valid(self) -> int:
        """Number of usable pixels."""
        return int(self.valid.sum())
