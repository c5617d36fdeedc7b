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
from functools import cached_property

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import as_rotation

__all__ = ["RotationGrid", "FULL_GRID", "COARSE_GRID", "rotate_crop"]

#: Rotations per block of :meth:`RotationGrid.nearest_of_products` (its temporaries, 64 kB
#: each, stay in cache: the whole grid at once was 2x slower, mostly page faults).
_CHUNK = 16384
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


def _combine(a, x, b, y, c, z) -> NDArray[np.float32]:
    """``a x + b y + c z`` of float32 arrays (scalars a, b, c), rounded as numpy rounds the
    expression, with one temporary."""
    out = np.multiply(x, a)
    tmp = np.multiply(y, b)
    out += tmp
    np.multiply(z, c, out=tmp)
    out += tmp
    return out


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
        """Flat index of the grid rotation nearest to ``rotation`` (``R_co``).

        The viewpoint bin is rounded from the viewing ray ``v = -R_oc e_z``, then the
        in-plane bin from ``Rz(theta) = (Rz(a) Ry(-e) B)' R_oc`` at the rounded viewpoint,
        so the result is within half a bin per angle (the true nearest up to the grid's
        uneven spacing near the poles). Elementwise (no batched matrix products): the
        camera axes of viewpoint (a, e) at in-plane 0 are, in the object frame,

            x_c = (-sin a, cos a, 0),   y_c = (sin e cos a, sin e sin a, -cos e)

        and ``theta = atan2(y_c . x', x_c . x')`` with ``x' = R_oc e_x`` (row 0 of R_co).

        Parameters
        ----------
        rotation : Rotation, or matrices of shape (3, 3) / (n, 3, 3)
        """
        if isinstance(rotation, np.ndarray) and rotation.shape[-2:] == (3, 3):
            R_co = rotation
            if not np.all(np.isfinite(R_co)):
                raise ValueError("rotation: expected finite rotation matrices, got NaN or inf")
        else:
            R_co = as_rotation(rotation).as_matrix()
        return self._nearest_from_rows(R_co[..., 0, :], R_co[..., 2, :])

    def _nearest_from_rows(self, row0: NDArray[np.float64], row2: NDArray[np.float64]
                           ) -> NDArray[np.intp]:
        """:meth:`nearest` from rows 0 and 2 of R_co (shape (..., 3) each); shape (...,)
        (a single matrix gives a 0-d index: ``np.ascontiguousarray`` makes it 1-d, so the
        result is reshaped back)."""
        flat = self._nearest_from_entries(tuple(np.ascontiguousarray(row0[..., j])
                                                for j in range(3)),
                                          tuple(np.ascontiguousarray(row2[..., j])
                                                for j in range(3)))
        return flat.reshape(np.shape(row2)[:-1])

    @staticmethod
    def _wrap(x: NDArray, n: int) -> NDArray:
        """``np.mod(x, n)`` of integer-valued floats in (-n, n) in place, as ``x + n [x < 0]``
        (exact, -0 becomes +0 as with ``np.mod``; numpy's float mod is a scalar loop, 5 ms
        per 191,808 values here). Rounded ``atan2 / step`` lies in [-n / 2, n / 2]."""
        x += np.float32(n) * (x < 0) if x.dtype == np.float32 else float(n) * (x < 0)
        return x

    def _nearest_from_entries(self, row0: tuple, row2: tuple) -> NDArray[np.intp]:
        """:meth:`nearest` from the entries of rows 0 and 2 of R_co, three contiguous arrays
        of one shape each (they may be overwritten). The same float operations in the same
        order as the direct formulas (so the same bins), without strided views, float
        ``mod`` or a validating :meth:`index`: the bins are in range by construction."""
        dtype = row2[0].dtype
        step = np.float32(self.step_rad) if dtype == np.float32 else self.step_rad
        vx, vy, vz = (np.negative(c) for c in row2)                        # v = -R_oc e_z
        quarter_turn = np.asarray(np.pi / 2, dtype=dtype)
        e = np.arcsin(np.clip(vz, -1, 1, out=vz), out=vz)
        e += quarter_turn
        e /= step
        e = np.clip(np.rint(e, out=e), 0, self.n_elevation - 1, out=e)    # elevation bin
        a = np.arctan2(vy, vx, out=vx)
        a /= step
        a = self._wrap(np.rint(a, out=a), self.n_azimuth)                 # azimuth bin
        az, el = a * step, e * step - np.pi / 2
        ca, sa, ce, se = np.cos(az), np.sin(az), np.cos(el), np.sin(el)
        x0, x1, x2 = row0                                                   # x' = R_oc e_x
        cos_t = -sa * x0 + ca * x1                                          # x_c . x'
        sin_t = se * ca * x0 + se * sa * x1 - ce * x2                       # y_c . x'
        i = np.arctan2(sin_t, cos_t, out=sin_t)
        i /= step
        i = self._wrap(np.rint(i, out=i), self.n_inplane)                 # in-plane bin
        flat = e * self.n_azimuth                                           # exact in float32:
        flat += a                                                           # < 2^24 bins
        flat *= self.n_inplane
        flat += i                                  # (e * n_azimuth + a) * n_inplane + i
        return flat.astype(np.intp)

    def nearest_of_products(self, left: ArrayLike, right: ArrayLike | None = None, *,
                            start: int = 0, stop: int | None = None) -> NDArray[np.intp]:
        """``nearest(left R_k right)`` for every grid rotation k, shape (n_rotations,), or for
        k in ``start .. stop - 1`` only (shape (stop - start,); the same bins as the slice
        of the whole: each k's bin depends on R_k alone).

        Only rows 0 and 2 of the products are formed, elementwise in float32 over the stored
        matrix entries (no batched 3x3 products); a rotation within 1e-5 rad of a bin border
        may round to either neighbour. ``right`` of ``None`` (or exactly the identity) skips
        the second product (multiplying by the identity is exact, so the bins are the same).
        """
        Lm = np.asarray(left, dtype=np.float32)             # float32: bins of >= 1 degree
        Rm = None if right is None else np.asarray(right, dtype=np.float32)
        for name, X in (("left", Lm), ("right", Rm)):
            if X is not None and (X.shape != (3, 3) or not np.all(np.isfinite(X))):
                raise ValueError(f"{name}: expected a finite (3, 3) rotation matrix, got "
                                 f"shape {X.shape}")
        if Rm is not None and np.array_equal(Rm, np.eye(3, dtype=np.float32)):
            Rm = None
        stop = self.n_rotations if stop is None else stop
        if not (isinstance(start, (int, np.integer)) and isinstance(stop, (int, np.integer))
                and 0 <= start <= stop <= self.n_rotations):
            raise ValueError(f"start, stop: expected 0 <= start <= stop <= "
                             f"{self.n_rotations}, got {start!r}, {stop!r}")
        out = np.empty(stop - start, np.intp)
        for a in range(start, stop, _CHUNK):                    # blocks in cache
            s = slice(a, min(a + _CHUNK, stop))
            m = [[col[s] for col in row] for row in self._matrix_entries]   # M[s, k, l]
            rows = []
            for r in (0, 2):                                  # rows 0 and 2 of left M right
                u = [_combine(Lm[r, 0], m[0][l], Lm[r, 1], m[1][l], Lm[r, 2], m[2][l])
                     for l in range(3)]                       # (left M)[r, l]
                if Rm is not None:                            # (left M right)[r, j]
                    u = [_combine(Rm[0, j], u[0], Rm[1, j], u[1], Rm[2, j], u[2])
                         for j in range(3)]
                rows.append(tuple(u))
            out[s.start - start:s.stop - start] = self._nearest_from_entries(rows[0], rows[1])
        return out

    @cached_property
    def _matrix_entries(self) -> tuple[tuple[NDArray[np.float32], ...], ...]:
        M = self.matrices()
        return tuple(tuple(np.ascontiguousarray(M[:, k, l], dtype=np.float32) for l in range(3))
                     for k in range(3))

    def crop_angle_deg(self, inplane_bin: ArrayLike) -> NDArray[np.float64]:
        """The :func:`rotate_crop` angle that turns a viewpoint's crop (in-plane 0) into the
        crop of in-plane bin ``inplane_bin``.

        Turning the camera by theta about its optical axis turns the image by -theta; in
        OpenCV's convention (positive = counter-clockwise on screen, y down) that is
        ``+theta`` in degrees.
        """
        i = np.asarray(inplane_bin)
        return self.step_deg * np.mod(i, self.n_inplane).astype(np.float64)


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
