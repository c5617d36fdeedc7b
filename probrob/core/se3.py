"""SE(3) helpers on 4x4 homogeneous matrices and ``scipy.spatial.transform.Rotation``.

Conventions
-----------
* A transform ``T = [[R, t], [0, 1]]`` maps points of frame B into frame A (``T_AB``);
  ``compose(T_AB, T_BC) = T_AC``. Batches are arrays of shape (n, 4, 4).
* A twist ``xi = (rho, phi)`` is a 6-vector, translation part first, with
  ``T = exp(xi^)`` and ``xi^ = [[phi_x, rho], [0, 0]]`` (Barfoot's and Sola's ordering).
* A pose vector is ``(t, rotvec)``: translation, then rotation vector (axis * angle).
* Quaternions are scalar-last ``(x, y, z, w)``, as in scipy.

References
----------
T. D. Barfoot, *State Estimation for Robotics*, Cambridge 2017, sec. 7.1 (exp, log, adjoint).
J. Sola, J. Deray, D. Atchuthan, "A micro Lie theory for state estimation in robotics",
arXiv:1812.01537, app. D.
F. L. Markley, Y. Cheng, J. L. Crassidis, Y. Oshman, "Averaging quaternions", J. Guidance,
Control and Dynamics 30(4), 2007.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.weights import check_weights

__all__ = ["as_rotation", "skew", "make_transform", "invert", "compose", "transform_points",
           "is_rigid", "check_rigid", "exp_se3", "log_se3", "adjoint", "pose_to_vector",
           "vector_to_pose", "so3_left_jacobian", "average_quaternions"]

_SMALL_ANGLE = 1e-2   # below this the series expansions of the V-matrix coefficients are used


def as_rotation(rotation, name: str = "rotation") -> Rotation:
    """A scipy ``Rotation`` from a ``Rotation``, 3x3 matrices or quaternions.

    Parameters
    ----------
    rotation : Rotation, array_like of shape (3, 3) / (n, 3, 3), or (4,) / (n, 4)
        Quaternions are scalar-last ``(x, y, z, w)``. Matrices must be orthonormal with
        determinant +1 (within 1e-6).
    name : str
        Argument name for error messages.
    """
    if isinstance(rotation, Rotation):
        return rotation
    a = np.array(rotation, dtype=np.float64)      # a copy: scipy's Rotation rejects read-only input
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    if a.shape[-2:] == (3, 3) and a.ndim in (2, 3):
        eye_err = np.abs(np.swapaxes(a, -1, -2) @ a - np.eye(3)).max()
        if eye_err > 1e-6 or np.any(np.linalg.det(a) < 0):
            raise ValueError(f"{name}: expected rotation matrices (orthonormal, det +1)")
        return Rotation.from_matrix(a)
    if a.shape[-1:] == (4,) and a.ndim in (1, 2):
        if np.any(np.linalg.norm(a, axis=-1) < 1e-12):
            raise ValueError(f"{name}: expected non-zero quaternions")
        return Rotation.from_quat(a)
    raise ValueError(f"{name}: expected a scipy Rotation, matrices of shape (3, 3) or "
                     f"(n, 3, 3), or quaternions (x, y, z, w) of shape (4,) or (n, 4); "
                     f"got shape {a.shape}")


def skew(v: ArrayLike) -> NDArray[np.float64]:
    """The cross-product matrix ``[v]x`` (``skew(a) @ b == cross(a, b)``), shape (..., 3, 3)."""
    v = np.asarray(v, dtype=np.float64)
    if v.shape[-1:] != (3,):
        raise ValueError(f"v: expected shape (..., 3), got {v.shape}")
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1),
                     np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def make_transform(rotation=None, translation: ArrayLike | None = None) -> NDArray[np.float64]:
    """``[[R, t], [0, 1]]`` from a rotation (see :func:`as_rotation`) and a translation.

    Either may be a batch of n (the other is then repeated); missing parts are the
    identity. Returns shape (4, 4) or (n, 4, 4).
    """
    R = np.eye(3) if rotation is None else as_rotation(rotation).as_matrix()
    t = np.zeros(3) if translation is None else np.asarray(translation, dtype=np.float64)
    if t.shape[-1:] != (3,) or t.ndim > 2:
        raise ValueError(f"translation: expected shape (3,) or (n, 3), got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("translation: expected finite values, got NaN or inf")
    try:
        batch = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    except ValueError:
        raise ValueError(f"rotation/translation: batch sizes {R.shape[:-2]} and "
                         f"{t.shape[:-1]} differ") from None
    return _assemble(np.broadcast_to(R, batch + (3, 3)), np.broadcast_to(t, batch + (3,)))


def _assemble(R: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def _as_transforms(T: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(T, dtype=np.float64)
    if a.shape[-2:] != (4, 4) or a.ndim not in (2, 3):
        raise ValueError(f"{name}: expected shape (4, 4) or (n, 4, 4), got {a.shape}")
    return a


def is_rigid(T: ArrayLike, atol: float = 1e-6):
    """Whether ``T`` is a rigid transform: R'R = I, det R = +1, last row (0, 0, 0, 1).

    Returns a bool, or a bool array of shape (n,) for a batch.
    """
    a = _as_transforms(T, "T")
    ok = np.all(np.isfinite(a), axis=(-2, -1))
    R = np.where(ok[..., None, None], a[..., :3, :3], np.eye(3))   # no NaN warnings in det
    ok &= np.all(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)) <= atol, axis=(-2, -1))
    ok &= np.abs(np.linalg.det(R) - 1.0) <= atol
    ok &= np.all(np.abs(a[..., 3, :] - [0.0, 0.0, 0.0, 1.0]) <= atol, axis=-1)
    return bool(ok) if ok.ndim == 0 else ok


def check_rigid(T: ArrayLike, name: str = "T", atol: float = 1e-6) -> NDArray[np.float64]:
    """Return ``T`` as a float array, or raise ``ValueError`` naming ``name`` if not rigid."""
    a = _as_transforms(T, name)
    ok = np.atleast_1d(is_rigid(a, atol))
    if not ok.all():
        which = "" if a.ndim == 2 else f" (index {int(np.flatnonzero(~ok)[0])})"
        raise ValueError(f"{name}: expected a rigid 4x4 transform [[R, t], [0, 1]] with "
                         f"orthonormal R, det R = +1{which}")
    return a


def invert(T: ArrayLike) -> NDArray[np.float64]:
    """T^-1 = [[R', -R' t], [0, 1]], for one transform or a batch."""
    a = check_rigid(T, "T")
    Rt = np.swapaxes(a[..., :3, :3], -1, -2)
    out = np.zeros_like(a)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, a[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def compose(*transforms: ArrayLike) -> NDArray[np.float64]:
    """Product ``T_1 T_2 ... T_k`` (broadcast over batches); ``compose(T_AB, T_BC) = T_AC``."""
    if not transforms:
        raise ValueError("transforms: expected at least one transform")
    out = _as_transforms(transforms[0], "transforms[0]")
    for k, T in enumerate(transforms[1:], start=1):
        out = out @ _as_transforms(T, f"transforms[{k}]")
    return out


def transform_points(T: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """``R p + t`` for points of shape (3,) or (m, 3); a batch T (n, 4, 4) needs m == n."""
    a = _as_transforms(T, "T")
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (3,) or p.ndim > 2:
        raise ValueError(f"points: expected shape (3,) or (m, 3), got {p.shape}")
    if a.ndim == 3 and p.ndim == 2 and p.shape[0] != a.shape[0]:
        raise ValueError(f"points: expected {a.shape[0]} points for {a.shape[0]} transforms, "
                         f"got {p.shape[0]}")
    return np.einsum("...ij,...j->...i", a[..., :3, :3], p) + a[..., :3, 3]


def _v_matrix(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Left Jacobian of SO(3):  V = I + (1 - cos th)/th^2 K + (th - sin th)/th^3 K^2."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = skew(phi)
    small = theta < _SMALL_ANGLE
    th = np.where(small, 1.0, theta)                  # avoid 0/0 in the unused branch
    t2 = theta * theta
    b = np.where(small, 0.5 - t2 / 24 + t2 * t2 / 720, (1 - np.cos(th)) / th**2)
    c = np.where(small, 1 / 6 - t2 / 120 + t2 * t2 / 5040, (th - np.sin(th)) / th**3)
    return np.eye(3) + b * K + c * (K @ K)


def so3_left_jacobian(phi: ArrayLike) -> NDArray[np.float64]:
    """Left Jacobian ``J_l(phi)`` of SO(3), shape (3, 3) or (n, 3, 3):
    ``Exp(phi + d) = Exp(J_l(phi) d) Exp(phi)`` to first order in d; the right Jacobian is
    ``J_r(phi) = J_l(phi)'`` (Barfoot, "State Estimation for Robotics", sec. 7.1.3)."""
    return _v_matrix(np.asarray(phi, dtype=np.float64))


def _as_twists(xi: ArrayLike, name: str) -> NDArray[np.float64]:
    x = np.array(xi, dtype=np.float64)            # a copy: scipy's Rotation rejects read-only input
    if x.shape[-1:] != (6,) or x.ndim > 2:
        raise ValueError(f"{name}: expected shape (6,) or (n, 6), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    return x


def exp_se3(xi: ArrayLike) -> NDArray[np.float64]:
    """Exponential map  T = exp(xi^) = [[exp(phi^), V(phi) rho], [0, 1]].

    Parameters
    ----------
    xi : array_like of shape (6,) or (n, 6)
        Twists ``(rho, phi)``.

    Returns
    -------
    ndarray of shape (4, 4) or (n, 4, 4)
    """
    x = _as_twists(xi, "xi")
    rho, phi = x[..., :3], x[..., 3:]
    R = Rotation.from_rotvec(phi).as_matrix()                     # exp(phi^)
    t = np.einsum("...ij,...j->...i", _v_matrix(phi), rho)        # V(phi) rho
    return _assemble(R, t)


def log_se3(T: ArrayLike) -> NDArray[np.float64]:
    """Logarithm map  xi = log(T) = (V(phi)^-1 t, phi),  phi = log(R),  |phi| <= pi.

    Parameters
    ----------
    T : array_like of shape (4, 4) or (n, 4, 4)
        Rigid transforms.

    Returns
    -------
    ndarray of shape (6,) or (n, 6)
        Twists ``(rho, phi)``.
    """
    a = check_rigid(T, "T")
    phi = Rotation.from_matrix(a[..., :3, :3]).as_rotvec()
    rho = np.linalg.solve(_v_matrix(phi), a[..., :3, 3, None])[..., 0]   # V^-1 t
    return np.concatenate([rho, phi], axis=-1)


def adjoint(T: ArrayLike) -> NDArray[np.float64]:
    """Adjoint  Ad_T = [[R, [t]x R], [0, R]],  so that  T exp(xi^) T^-1 = exp((Ad_T xi)^).

    Shape (6, 6) or (n, 6, 6), for twists ordered ``(rho, phi)``.
    """
    a = check_rigid(T, "T")
    R, t = a[..., :3, :3], a[..., :3, 3]
    out = np.zeros(a.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., :3, 3:] = skew(t) @ R
    out[..., 3:, 3:] = R
    return out


def pose_to_vector(T: ArrayLike) -> NDArray[np.float64]:
    """``(t, rotvec)`` of shape (6,) or (n, 6) from rigid transforms (not the twist log)."""
    a = check_rigid(T, "T")
    rotvec = Rotation.from_matrix(a[..., :3, :3]).as_rotvec()
    return np.concatenate([a[..., :3, 3], rotvec], axis=-1)


def vector_to_pose(vector: ArrayLike) -> NDArray[np.float64]:
    """Rigid transforms from ``(t, rotvec)`` vectors of shape (6,) or (n, 6)."""
    v = _as_twists(vector, "vector")
    return _assemble(Rotation.from_rotvec(v[..., 3:]).as_matrix(), v[..., :3])


def average_quaternions(quaternions, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """Weighted average rotation by Markley's eigenvector method.

    q_avg = argmax_{|q| = 1} q' M q,  M = sum_i w_i q_i q_i'  (eigenvector of the largest
    eigenvalue of M). Invariant to the sign of each q_i (q and -q are the same rotation).

    Parameters
    ----------
    quaternions : array_like of shape (n, 4), or a scipy Rotation (batch)
        Scalar-last ``(x, y, z, w)``; normalised here.
    weights : array_like of shape (n,), optional
        Non-negative weights (uniform by default).

    Returns
    -------
    ndarray of shape (4,)
        Unit quaternion with ``w >= 0``.
    """
    if isinstance(quaternions, Rotation):
        q = np.atleast_2d(quaternions.as_quat())
    else:
        q = np.asarray(quaternions, dtype=np.float64)
        if q.ndim == 1:
            q = q[None, :]
    if q.ndim != 2 or q.shape[1] != 4 or q.shape[0] == 0:
        raise ValueError(f"quaternions: expected shape (n, 4), got {np.shape(quaternions)}")
    if not np.all(np.isfinite(q)):
        raise ValueError("quaternions: expected finite values, got NaN or inf")
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ValueError("quaternions: expected non-zero quaternions")
    q = q / norm
    w = np.full(q.shape[0], 1.0 / q.shape[0]) if weights is None else check_weights(weights)
    if w.shape != (q.shape[0],):
        raise ValueError(f"weights: expected shape ({q.shape[0]},), got {w.shape}")
    M = (w[:, None] * q).T @ q                          # M = sum_i w_i q_i q_i'
    _, vectors = np.linalg.eigh(M)
    avg = vectors[:, -1]                                # largest eigenvalue
    if avg[3] < 0 or (avg[3] == 0 and avg[np.flatnonzero(avg)[0]] < 0):
        avg = -avg
    return avg
