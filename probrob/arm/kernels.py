"""Inverse-kinematics kernels in the paper's notation (the exercise targets).

Notation of *Eye-In-Hand Pose Estimation of Industrial Robots*,
sec. II-C:

======================  =========================================================
``T_D``                 desired flange pose (from the camera), 4x4, base frame
``T_C`` = T_C(q_C)      flange pose of the kinematic model at the current joints q_C
``Delta_e``             error vector, eq. (2): vec(T_D^-1 T_C(q_C) - I)
``J``                   Jacobian of ``Delta_e`` with respect to q_C
``lam``                 damping factor lambda of eq. (1)
``Delta_q``             LM update of eq. (1): (J'J + lam I)^-1 J' Delta_e
======================  =========================================================

``vec`` stacks the columns of the top three rows of the 4x4 matrix (its last row,
(0, 0, 0, 0), carries no information), so ``Delta_e`` has 12 entries: the 9 of
R_D' R_C - I, then R_D' (t_C - t_D). ``Delta_e`` is a residual (model minus target) and its
Gauss-Newton / LM correction is *subtracted*: q_C <- q_C - Delta_q. The paper writes the step
without a sign.

The common alternative (robotics-toolbox-python's ``IK_LM``, Wampler's and Chan's damped
least squares) uses a 6-vector pose error in the base frame and the geometric Jacobian:
:func:`twist_error`, added: q <- q + Delta_q.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation


__all__ = ["matrix_error", "matrix_error_jacobian", "twist_error", "rotation_vector", "lm_step"]

# [u]x = [[0, -u3, u2], [u3, 0, -u1], [-u2, u1, 0]]: rows, columns, source entry, sign
_EYE3 = np.eye(3)
_SKEW_ROW = np.array([0, 0, 1, 1, 2, 2])
_SKEW_COL = np.array([1, 2, 0, 2, 0, 1])
_SKEW_SRC = np.array([2, 1, 2, 0, 1, 0])
_SKEW_SIGN = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0])


def matrix_error(T_D: NDArray[np.float64], T_C: NDArray[np.float64]) -> NDArray[np.float64]:
    """Delta_e = vec(T_D^-1 T_C - I), eq. (2), shape (12,).

    Parameters
    ----------
    T_D : ndarray of shape (4, 4)
        Desired (estimated) flange pose, rigid.
    T_C : ndarray of shape (4, 4)
        Flange pose of the model at the current joints.

    Returns
    -------
    ndarray of shape (12,)
        Column-major entries of the top 3x4 block:
        vec([R_D' R_C - I | R_D' (t_C - t_D)]).
    """
    R_Dt = T_D[:3, :3].T
    E = np.empty((3, 4))
    E[:, :3] = R_Dt @ T_C[:3, :3] - _EYE3                # rotation block of T_D^-1 T_C - I
    E[:, 3] = R_Dt @ (T_C[:3, 3] - T_D[:3, 3])           # translation block
    return E.reshape(-1, order="F")                      # vec(): stack the columns


def matrix_error_jacobian(T_D: NDArray[np.float64], T_C: NDArray[np.float64],
                          J_geo: NDArray[np.float64]) -> NDArray[np.float64]:
    """J = d Delta_e / d q_C, the (12, n) Jacobian of eq. (2)'s error vector.

    d(T_D^-1 T_C)/dq_i = T_D^-1 dT_C/dq_i, and for a revolute joint with axis w_i (the
    angular rows of the geometric Jacobian) and flange velocity v_i (its linear rows)::

        dR_C/dq_i = [w_i]x R_C,   dt_C/dq_i = v_i

    Parameters
    ----------
    T_D, T_C : ndarray of shape (4, 4)
    J_geo : ndarray of shape (6, n)
        Geometric Jacobian at q_C (``probrob.geometry.jacobian``).

    Returns
    -------
    ndarray of shape (12, n)
    """
    R_Dt = T_D[:3, :3].T
    n = J_geo.shape[1]
    # R_D' [w_i]x R_C = [u_i]x M  with  u_i = R_D' w_i,  M = R_D' R_C
    u = (R_Dt @ J_geo[3:]).T                                         # (n, 3)
    M = R_Dt @ T_C[:3, :3]
    S = np.zeros((n, 3, 3))                                          # [u_i]x
    S[:, _SKEW_ROW, _SKEW_COL] = u[:, _SKEW_SRC] * _SKEW_SIGN
    blocks = np.empty((n, 4, 3))                                     # column-major (n, 4, 3)
    blocks[:, :3, :] = np.swapaxes(S @ M, -1, -2)                    # R_D' dR_C/dq_i
    blocks[:, 3, :] = (R_Dt @ J_geo[:3]).T                           # R_D' dt_C/dq_i
    return blocks.reshape(n, 12).T


def twist_error(T_D: NDArray[np.float64], T_C: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pose error e = [t_D - t_C; rotvec(R_D R_C')] in the base frame, shape (6,).

    To first order e = J_geo(q) Delta_q for the joint change Delta_q that takes T_C to T_D,
    so the geometric Jacobian is this error's (negated) Jacobian and its LM step is added.
    """
    e = np.empty(6)
    e[:3] = T_D[:3, 3] - T_C[:3, 3]
    e[3:] = rotation_vector(T_D[:3, :3] @ T_C[:3, :3].T)
    return e


def rotation_vector(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector (axis * angle) of one rotation matrix, shape (3,).

    theta = atan2(|v|, (tr R - 1) / 2),  v = (R_32 - R_23, R_13 - R_31, R_21 - R_12) / 2,
    rotvec = theta v / |v| (= 2 sin(theta) * axis / 2); series for small angles, scipy
    near pi where v vanishes.
    """
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = float(np.sqrt(v @ v))                               # sin(theta)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)           # cos(theta)
    if c < -0.99:                                           # theta near pi: v is ill-defined
        return Rotation.from_matrix(R).as_rotvec()
    theta = np.arctan2(s, c)
    scale = 1.0 + theta * theta / 6.0 if s < 1e-8 else theta / s   # theta / sin(theta)
    return scale * v


def lm_step(J: NDArray[np.float64], Delta_e: NDArray[np.float64], lam: float) -> NDArray[np.float64]:
    """Levenberg-Marquardt step, eq. (1): Delta_q = (J'J + lam I)^-1 J' Delta_e.

    Parameters
    ----------
    J : ndarray of shape (k, n)
        Jacobian of the error vector.
    Delta_e : ndarray of shape (k,)
        Error vector.
    lam : float
        Damping factor lambda >= 0.

    Returns
    -------
    ndarray of shape (n,)
        For the residual of eq. (2) the new joints are q_C - Delta_q.

    Examples
    --------
    >>> lm_step(np.eye(2), np.array([1.0, 2.0]), 1.0).tolist()
    [0.5, 1.0]
    """
    A = J.T @ J                                      # J'J
    A.flat[:: A.shape[0] + 1] += lam                 # + lambda I
    return np.linalg.solve(A, J.T @ Delta_e)         # (J'J + lambda I)^-1 J' Delta_e
