"""The PoseRBPF orientation grid: viewpoints on a sphere times in-plane rotations.

PoseRBPF (Deng et al., T-RO 2021, sec. IV-A) discretises SO(3) by 5 degree bins in
elevation (37 values, both poles included), azimuth (72) and in-plane rotation (72):
191,808 rotations. Only the 37 x 72 = 2,664 viewpoints need rendering; the in-plane
rotation of the camera about its optical axis is a rotation of the crop
(:func:`rotate_crop`).

Conventions
-----------
* A grid rotation is ``R_co``, the object's orientation in the camera frame (OpenCV camera:
  x right, y down, z forward), as a scipy ``Rotation``.
* The camera of viewpoint (azimuth a, elevation e) sits on the ray
  ``v = (cos e cos a, cos e sin a, sin e)`` of the object frame and looks at the origin;
  then it turns by the in-plane angle theta about its optical axis::

      R_oc = Rz(a) Ry(-e) B Rz(theta),   B = [[0, 0, -1], [1, 0, 0], [0, -1, 0]]

  ``B`` is the camera on the +x axis looking back at the origin with image "down" = -z.
* Histograms are arrays of shape ``(n_elevation, n_azimuth, n_inplane)``; the flat index is
  ``(e * n_azimuth + a) * n_inplane + i`` (so one viewpoint's in-plane bins are adjacent).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import as_rotation
from probrob.tracking.grid_lookup import (LookupTables, build_tables, nearest_of_products,
                                          nearest_of_rows)

__all__ = ["RotationGrid", "FULL_GRID", "COARSE_GRID", "rotate_crop"]

_B = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])   # camera on +x


def _rz(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


def _ry(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)


@dataclass(frozen=True)
class RotationGrid:
    """Elevation x azimuth x in-plane grid over SO(3) with bins of ``step_deg`` degrees.

    Parameters
    ----------
    step_deg : float, default 5.0
        Bin size; must divide 180. 5 gives PoseRBPF's 37 x 72 x 72 = 191,808 rotations,
        15 gives 13 x 24 x 24 = 7,488 (CI), 30 gives 7 x 12 x 12 = 1,008 (unit tests).

    Examples
    --------
    >>> FULL_GRID.shape, FULL_GRID.n_rotations, FULL_GRID.n_views
    ((37, 72, 72), 191808, 2664)
    """

    step_deg: float = 5.0

    def __post_init__(self) -> None:
        step = float(self.step_deg)
        n = 180.0 / step if step > 0 else 0.0
        if not (np.isfinite(step) and step > 0 and abs(n - round(n)) < 1e-9 and round(n) >= 2):
            raise ValueError(f"step_deg: expected a positive divisor of 180 (5, 15, 30, ...), "
                             f"got {self.step_deg!r}")
        object.__setattr__(self, "step_deg", step)

    # -- sizes ---------------------------------------------------------------------------
    @property
    def n_elevation(self) -> int:
        return int(round(180.0 / self.step_deg)) + 1

    @property
    def n_azimuth(self) -> int:
        return int(round(360.0 / self.step_deg))

    @property
    def n_inplane(self) -> int:
        return int(round(360.0 / self.step_deg))

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_elevation, n_azimuth, n_inplane)``, the histogram shape."""
        return (self.n_elevation, self.n_azimuth, self.n_inplane)

    @property
    def n_views(self) -> int:
        """Number of viewpoints (renders needed): ``n_elevation * n_azimuth``."""
        return self.n_elevation * self.n_azimuth

    @property
    def n_rotations(self) -> int:
        return self.n_views * self.n_inplane

    @property
    def key(self) -> str:
        """A short name for cache keys, ``"so3grid-5deg"``."""
        return f"so3grid-{self.step_deg:g}deg"

    @property
    def step_rad(self) -> float:
        return float(np.deg2rad(self.step_deg))

    # -- bin values ----------------------------------------------------------------------
    def elevations(self) -> NDArray[np.float64]:
        """Elevation of each elevation bin, radians, from -pi/2 to pi/2, shape (n_elevation,)."""
        return np.deg2rad(-90.0 + self.step_deg * np.arange(self.n_elevation))

    def azimuths(self) -> NDArray[np.float64]:
        """Azimuth of each azimuth bin, radians in [0, 2 pi), shape (n_azimuth,)."""
        return np.deg2rad(self.step_deg * np.arange(self.n_azimuth))

    def inplanes(self) -> NDArray[np.float64]:
        """In-plane angle of each in-plane bin, radians in [0, 2 pi), shape (n_inplane,)."""
        return np.deg2rad(self.step_deg * np.arange(self.n_inplane))

    # -- indexing ------------------------------------------------------------------------
    def index(self, elevation_bin: ArrayLike, azimuth_bin: ArrayLike,
              inplane_bin: ArrayLike) -> NDArray[np.intp]:
        """Flat index ``(e * n_azimuth + a) * n_inplane + i`` (azimuth and in-plane wrap)."""
        e = np.asarray(elevation_bin, dtype=np.intp)
        if np.any((e < 0) | (e >= self.n_elevation)):
            raise ValueError(f"elevation_bin: expected values in [0, {self.n_elevation}), "
                             f"got {np.min(e)}..{np.max(e)}")
        a = np.mod(np.asarray(azimuth_bin, dtype=np.intp), self.n_azimuth)
        i = np.mod(np.asarray(inplane_bin, dtype=np.intp), self.n_inplane)
        return (e * self.n_azimuth + a) * self.n_inplane + i

    def unravel(self, index: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp],
                                                 NDArray[np.intp]]:
        """``(elevation_bin, azimuth_bin, inplane_bin)`` of flat indices."""
        k = self._check_index(index)
        e, a, i = np.unravel_index(k, self.shape)
        return e.astype(np.intp), a.astype(np.intp), i.astype(np.intp)

    def view_index(self, index: ArrayLike) -> NDArray[np.intp]:
        """Viewpoint index ``e * n_azimuth + a`` (the render a rotation's crop comes from)."""
        return self._check_index(index) // self.n_inplane

    def _check_index(self, index: ArrayLike) -> NDArray[np.intp]:
        k = np.asarray(index)
        if k.dtype.kind not in "iu" or np.any((k < 0) | (k >= self.n_rotations)):
            raise ValueError(f"index: expected integers in [0, {self.n_rotations}), got {index!r}")
        return k.astype(np.intp)

    def angles(self, index: ArrayLike | None = None) -> NDArray[np.float64]:
        """``(azimuth, elevation, inplane)`` in radians of flat indices, shape (..., 3)."""
        k = np.arange(self.n_rotations) if index is None else index
        e, a, i = self.unravel(k)
        return np.stack([self.azimuths()[a], self.elevations()[e], self.inplanes()[i]], -1)

    def matrices(self, index: ArrayLike | None = None) -> NDArray[np.float64]:
        """``R_co`` matrices of flat indices (all by default), shape (..., 3, 3)."""
        if index is None:
            return self._all_matrices
        ang = self.angles(index)
        return self._matrices_from_angles(ang[..., 0], ang[..., 1], ang[..., 2])

    @cached_property
    def _all_matrices(self) -> NDArray[np.float64]:
        ang = self.angles()
        out = self._matrices_from_angles(ang[:, 0], ang[:, 1], ang[:, 2])
        out.setflags(write=False)
        return out

    @staticmethod
    def _matrices_from_angles(azimuth, elevation, inplane) -> NDArray[np.float64]:
        R_oc = _rz(azimuth) @ _ry(-elevation) @ _B @ _rz(inplane)   # Rz(a) Ry(-e) B Rz(th)
        return np.swapaxes(R_oc, -1, -2)                             # R_co = R_oc'

    def rotations(self, index: ArrayLike | None = None) -> Rotation:
        """``R_co`` of flat indices (all by default) as a scipy ``Rotation``."""
        return Rotation.from_matrix(np.array(self.matrices(index)))

    def nearest(self, rotation) -> NDArray[np.intp]:
        """Flat index of the grid rotation nearest to ``rotation`` (``R_co``) by the geodesic
        angle, the true nearest (:mod:`~probrob.tracking.grid_lookup`: the viewpoints
        around the viewing ray, bounded by dot products, then exact traces; no
        trigonometry per rotation).

        Ties: equal traces (in float64) go to the lower flat index. On the poles the
        ``n_azimuth`` bins of a pole elevation are one viewpoint, and they repeat the same
        ``n_inplane`` rotations, so a rotation nearest a pole rotation gets azimuth bin 0
        (the lowest of the repeats); every other grid rotation is its own nearest bin.

        Parameters
        ----------
        rotation : Rotation, or matrices of shape (3, 3) / (..., 3, 3)

        Returns
        -------
        ndarray of intp, shape (...,) (0-d for one rotation)
        """
        if isinstance(rotation, np.ndarray) and rotation.shape[-2:] == (3, 3):
            R_co = rotation
            if not np.all(np.isfinite(R_co)):
                raise ValueError("rotation: expected finite rotation matrices, got NaN or inf")
        else:
            R_co = as_rotation(rotation).as_matrix()
        return nearest_of_rows(self._lookup_tables, R_co).reshape(np.shape(R_co)[:-2])

    def nearest_of_products(self, left: ArrayLike, right: ArrayLike | None = None, *,
                            start: int = 0, stop: int | None = None) -> NDArray[np.intp]:
        """``nearest(left R_k right)`` for every grid rotation k, shape (n_rotations,), or for
        k in ``start .. stop - 1`` only (shape (stop - start,); the same bins as the slice
        of the whole: each k's bin depends on R_k alone).

        The true nearest bins of the products (formed in float64 from per-call tables of
        ``left Rz(theta)'`` and ``R_k(in-plane 0) right``; ties as in :meth:`nearest`).
        ``right`` of ``None`` (or exactly the identity) skips the second product, and then
        one product per elevation row and in-plane bin is looked up, its bin moved along
        the azimuth for the others (the grid's symmetry; the same bins).
        """
        Lm = np.asarray(left, dtype=np.float64)
        Rm = None if right is None else np.asarray(right, dtype=np.float64)
        for name, X in (("left", Lm), ("right", Rm)):
            if X is not None and (X.shape != (3, 3) or not np.all(np.isfinite(X))):
                raise ValueError(f"{name}: expected a finite (3, 3) rotation matrix, got "
                                 f"shape {X.shape}")
        if Rm is not None and np.array_equal(Rm, np.eye(3)):
            Rm = None
        stop = self.n_rotations if stop is None else stop
        if not (isinstance(start, (int, np.integer)) and isinstance(stop, (int, np.integer))
                and 0 <= start <= stop <= self.n_rotations):
            raise ValueError(f"start, stop: expected 0 <= start <= stop <= "
                             f"{self.n_rotations}, got {start!r}, {stop!r}")
        return nearest_of_products(self._lookup_tables, Lm, Rm, int(start), int(stop))

    @property
    def _lookup_tables(self) -> LookupTables:
        return _tables(self.step_deg)

    def crop_angle_deg(self, inplane_bin: ArrayLike) -> NDArray[np.float64]:
        """The :func:`rotate_crop` angle that turns a viewpoint's crop (in-plane 0) into the
        crop of in-plane bin ``inplane_bin``.

        Turning the camera by theta about its optical axis turns the image by -theta; in
        OpenCV's convention (positive = counter-clockwise on screen, y down) that is
        ``+theta`` in degrees.
        """
        i = np.asarray(inplane_bin)
        return self.step_deg * np.mod(i, self.n_inplane).astype(np.float64)


@lru_cache(maxsize=4)
def _tables(step_deg: float) -> LookupTables:
    """The lookup tables of the grid of ``step_deg`` (one per bin size, however many
    ``RotationGrid`` instances there are)."""
    g = RotationGrid(step_deg)
    view0 = g.matrices(np.arange(g.n_views) * g.n_inplane)
    return build_tables(view0, g.elevations(), g.azimuths(), g.inplanes())


FULL_GRID = RotationGrid(5.0)
COARSE_GRID = RotationGrid(15.0)


def rotate_crop(crop: ArrayLike, angle_deg: float, *, border_value: float = 0.0
                ) -> NDArray[np.float32]:
    """Rotate a square crop about its centre by ``angle_deg`` (OpenCV sense), same size.

    Parameters
    ----------
    crop : array_like of shape (h, w) or (h, w, 3)
    angle_deg : float
        Counter-clockwise on screen (image y down), as ``cv2.getRotationMatrix2D``.
    border_value : float
        Fill value of the corners that come from outside the crop (the background).

    Returns
    -------
    ndarray of float32, same shape as ``crop``
    """
    a = np.asarray(crop, dtype=np.float32)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3)):
        raise ValueError(f"crop: expected shape (h, w) or (h, w, 3), got {a.shape}")
    if not np.isfinite(angle_deg):
        raise ValueError(f"angle_deg: expected a finite angle, got {angle_deg!r}")
    h, w = a.shape[:2]
    center = ((w - 1) / 2.0, (h - 1) / 2.0)
    M = cv2.getRotationMatrix2D(center, float(angle_deg), 1.0)
    out = cv2.warpAffine(a, M, (w, h), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=float(border_value))
    return out.reshape(a.shape)
