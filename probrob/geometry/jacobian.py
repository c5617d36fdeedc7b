"""The geometric Jacobian of a DH arm, analytic and numerical.

The geometric Jacobian J(q) of shape (6, n) maps joint rates to the flange's linear and
angular velocity, both expressed in the base frame, in the order of ``probrob.core.se3``
twists (translation first)::

    [v; w] = J(q) dq/dt,    J_i = [z_{i-1} x (p_n - p_{i-1});  z_{i-1}]   (revolute joint i)

with z_{i-1} and p_{i-1} the z axis and origin of DH frame i - 1 and p_n the flange origin
(Spong, Hutchinson, Vidyasagar, *Robot Modeling and Control*, sec. 4.6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import log_se3
from probrob.geometry.dh import DHTable, forward_kinematics, link_frames

__all__ = ["geometric_jacobian", "jacobian_from_frames", "numerical_jacobian"]


def jacobian_from_frames(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """Geometric Jacobian from the link frames of :func:`probrob.geometry.dh.link_frames`.

    Parameters
    ----------
    frames : ndarray of shape (n + 1, 4, 4) or (m, n + 1, 4, 4)
        T_00 = I, T_01, ..., T_0n.

    Returns
    -------
    ndarray of shape (6, n) or (m, 6, n)
        Rows (v_x, v_y, v_z, w_x, w_y, w_z).
    """
    z = frames[..., :-1, :3, 2]                      # z_{i-1}, shape (..., n, 3)
    p = frames[..., :-1, :3, 3]                      # p_{i-1}
    p_n = frames[..., -1:, :3, 3]                    # flange origin, broadcast over i
    r = p_n - p
    J = np.empty(z.shape[:-1] + (6,))
    # z_{i-1} x (p_n - p_{i-1}), written out (np.cross costs more than the rest here)
    J[..., 0] = z[..., 1] * r[..., 2] - z[..., 2] * r[..., 1]
    J[..., 1] = z[..., 2] * r[..., 0] - z[..., 0] * r[..., 2]
    J[..., 2] = z[..., 0] * r[..., 1] - z[..., 1] * r[..., 0]
    J[..., 3:] = z
    return np.swapaxes(J, -1, -2)


def geometric_jacobian(dh: DHTable, q: ArrayLike) -> NDArray[np.float64]:
    """Analytic geometric Jacobian J(q) of the flange in the base frame.

    Parameters
    ----------
    dh : DHTable
    q : array_like of shape (n_joints,) or (m, n_joints)

    Returns
    -------
    ndarray of shape (6, n_joints) or (m, 6, n_joints)
        ``[v; w] = J dq``: rows linear velocity of the flange origin, then angular velocity,
        both in base coordinates.
    """
    return jacobian_from_frames(link_frames(dh, q))


def numerical_jacobian(dh: DHTable, q: ArrayLike, step: float = 1e-6) -> NDArray[np.float64]:
    """Central finite-difference geometric Jacobian, through the SE(3) logarithm.

    For each joint, the body twist  xi_b = (log(T^-1 T(q + h e_i)) - log(T^-1 T(q - h e_i))) / 2h
    (``probrob.core.se3.log_se3``) is rotated into the base frame,  [v; w] = diag(R, R) xi_b,
    which is the flange's velocity and angular velocity (the body twist's translation part
    is the flange origin's velocity in flange coordinates). Independent of
    :func:`geometric_jacobian`, which a test holds it against.

    Parameters
    ----------
    dh : DHTable
    q : array_like of shape (n_joints,)
    step : float
        Finite-difference step h (rad).

    Returns
    -------
    ndarray of shape (6, n_joints)
    """
    q = dh.check_q(q)
    if q.ndim != 1:
        raise ValueError(f"q: expected shape ({dh.n_joints},), got {q.shape}")
    if not step > 0:
        raise ValueError(f"step: expected a positive step, got {step}")
    T = forward_kinematics(dh, q)
    T_inv = np.linalg.inv(T)
    R = T[:3, :3]
    J = np.empty((6, dh.n_joints))
    for i in range(dh.n_joints):
        dq = np.zeros(dh.n_joints)
        dq[i] = step
        xi_plus = log_se3(T_inv @ forward_kinematics(dh, q + dq))
        xi_minus = log_se3(T_inv @ forward_kinematics(dh, q - dq))
        xi_b = (xi_plus - xi_minus) / (2 * step)
        J[:3, i] = R @ xi_b[:3]
        J[3:, i] = R @ xi_b[3:]
    return J
