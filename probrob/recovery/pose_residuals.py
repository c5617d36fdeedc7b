"""The line residuals of the pose refinement and their forward-difference Jacobian, fast.

:func:`probrob.recovery.pose.refine_pose` minimises the signed distances of the image
segments' endpoints to the projected model lines (Blessing, Lanser, Zierl, sec. 2,
"Object Localization", after Lowe 1991) with ``scipy.optimize.least_squares``, whose
default Jacobian is the forward difference ("2-point"): six further residual evaluations
per Jacobian. One evaluation through the general helpers (input checks, scipy's
``Rotation``, the model's edge points gathered anew) costs far more than its arithmetic
on some twenty edges, and the refinement evaluates a few thousand per image.

:class:`LineResiduals` evaluates the same residuals with the per-solve work done once (the
edge endpoints of the matches, the square roots of the weights) and without the checks,
and :meth:`LineResiduals.jacobian` is scipy's forward difference itself (the steps of
``scipy.optimize._numdiff.approx_derivative``: ``h = sqrt(eps) sign(x) max(1, |x|)``, the
column ``(f(x + h_i e_i) - f(x)) / ((x_i + h_i) - x_i)``, the same memory layout) reusing
the residuals at x that the solver has just evaluated. Every floating-point operation is
the one the general path performs, in the same order (:func:`rotvec_matrix` is scipy's
rotation-vector formula, quaternion and all), so the solver takes the same steps and
returns bit-identical poses; the tests hold both against the general path.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["LineResiduals", "rotvec_matrix"]

_REL_STEP = np.finfo(np.float64).eps ** 0.5          # scipy's relative step of "2-point"


def rotvec_matrix(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Rotation.from_rotvec(r).as_matrix()`` for one rotation vector, as scipy computes it.

    q = (sin(theta / 2) / theta r, cos(theta / 2)) (the series 1/2 - theta^2/48 +
    theta^4/3840 for theta <= 1e-3), then the matrix of the unit quaternion.
    """
    x, y, z = float(r[0]), float(r[1]), float(r[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 0.5 - a2 / 48 + a2 * a2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    qx, qy, qz, qw = scale * x, scale * y, scale * z, math.cos(angle / 2)
    x2, y2, z2, w2 = qx * qx, qy * qy, qz * qz, qw * qw
    xy, zw, xz, yw, yz, xw = qx * qy, qz * qw, qx * qz, qy * qw, qy * qz, qx * qw
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


def _pose(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``vector_to_pose(x)`` of probrob.core.se3 for one finite ``(t, rotvec)``."""
    T = np.zeros((4, 4))
    T[:3, :3] = rotvec_matrix(x[3:])
    T[:3, 3] = x[:3]
    T[3, 3] = 1.0
    return T


class LineResiduals:
    """The residuals of :func:`probrob.recovery.pose.refine_pose` for fixed matches.

    Parameters
    ----------
    edge_points : ndarray of shape (n_edges, 2, 3)
        The model's edge endpoints.
    K : ndarray of shape (3, 3)
        A checked float64 camera matrix.
    views : sequence of (T_ci_c1, edges, segments, weights)
        Per image: the camera motion, the matched model edges (k,), image segments
        (k, 2, 2) and weights (k,).
    points : (model_points (m, 3), image_points (m, 2), weights (m,)) or None
    """

    def __init__(self, edge_points, K, views, points=None):
        self.KT = K.T
        self.views = [(Tc, edge_points[e].reshape(-1, 3), s[:, 0], s[:, 1], np.sqrt(w))
                      for Tc, e, s, w in views]
        self.points = None if points is None else (points[0], points[1], np.sqrt(points[2])[:, None])
        self._last: tuple[bytes, NDArray[np.float64]] | None = None

    def _project(self, T, P):
        """Pixels of P under each pose of the batch T (b, 4, 4): shape (b, len(P), 2)."""
        p = P @ np.swapaxes(T[:, :3, :3], 1, 2) + T[:, None, :3, 3]     # R P + t
        uvw = p @ self.KT                                                # K p
        with np.errstate(divide="ignore", invalid="ignore"):
            return uvw[..., :2] / uvw[..., 2:3]

    def batch(self, xs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The residuals at each row of ``xs`` (b, 6), shape (b, m).

        numpy's stacked matmul multiplies each pose as the two-dimensional product does
        (one BLAS call per pose), and the rest is elementwise, so every row is what
        :func:`probrob.recovery.pose._residuals` gives for that pose (tests).
        """
        T = np.stack([_pose(x) for x in xs])
        out = []
        for Tc, P, q0, q1, sw in self.views:
            pe = self._project(Tc @ T, P).reshape(len(xs), -1, 4)        # (u_a, v_a, u_b, v_b)
            ua, va, ub, vb = pe[..., 0], pe[..., 1], pe[..., 2], pe[..., 3]
            # l = [p_a, 1] x [p_b, 1] as numpy's cross computes it (products by 1 are exact)
            l0, l1, l2 = va - vb, ub - ua, ua * vb - va * ub
            norm = np.maximum(np.sqrt(l0 * l0 + l1 * l1), 1e-12)
            l0, l1, l2 = l0 / norm, l1 / norm, l2 / norm
            for q in (q0, q1):                                           # l . [q_k, 1]
                out.append(sw * ((l0 * q[:, 0] + l1 * q[:, 1]) + l2))
        if self.points is not None:
            Pm, q, sw = self.points
            out.append((sw * (self._project(T, Pm) - q)).reshape(len(xs), -1))
        return np.concatenate(out, axis=1)

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        f = self.batch(x[None])[0]
        self._last = (x.tobytes(), f)
        return f

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """scipy's "2-point" Jacobian at x (see the module docstring), shape (m, 6)."""
        last = self._last
        f0 = last[1] if last is not None and last[0] == x.tobytes() else self(x)
        sign = (x >= 0).astype(float) * 2 - 1
        h = _REL_STEP * sign * np.maximum(1.0, np.abs(x))
        n = x.size
        xs = np.repeat(x[None], n, axis=0)
        xs[np.arange(n), np.arange(n)] = x + h                           # x + h_i e_i, all at once
        F = self.batch(xs)
        J_transposed = np.empty((n, f0.size))
        for i in range(n):
            J_transposed[i] = (F[i] - f0) / ((x[i] + h[i]) - x[i])
        return J_transposed.T
