"""The Levenberg-Marquardt attempt of :class:`~probrob.arm.ik.MatrixErrorLM` compiled by numba.

One warm IK solve of the IRB 120 takes three to four LM iterations; written with numpy,
each iteration is some forty small-array calls (frames, eq. (2)'s error, its Jacobian, the
6 x 6 solve), and their call overhead, not the arithmetic, is the solve's time. This
module runs the whole attempt of :meth:`probrob.arm.ik.LMSolver._attempt` (eq. (1) with
the damping adaptation and the joint-limit projection) as one compiled function.

It performs the same floating-point operations as the numpy path, in the same order: the
4 x 4, 3 x 3 and 3 x n products and the matrix-vector products go to the same BLAS
routines (numba calls BLAS's gemm / gemv for ``@`` on float64 arrays), ``J'J`` is formed
with BLAS's gemm (numpy uses syrk, which fills the same entries with the same sums: held
against numpy in the tests), the 6 x 6 solve is LAPACK's gesv as in ``numpy.linalg.solve``,
and every elementwise expression is written as numpy evaluates it (no fast-math, no FMA
contraction). So the solutions are bit-identical to the numpy path's, which the tests
check on tracked trajectories and cold starts.

Reference: *Eye-In-Hand Pose Estimation of Industrial Robots*, sec. II-C, eqs. (1)-(2).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["lm_attempt_matrix", "link_frames_jit", "matrix_error_jit"]

_OPTS = dict(cache=True, nogil=True, boundscheck=False)

#: the modes of :class:`probrob.arm.ik.JointLimits`, as integers for the compiled loop
CLIP, RESTART, IGNORE = 0, 1, 2


@njit(**_OPTS)
def _project(q, lo, hi, mid):
    """:meth:`probrob.arm.ik.LMSolver._project`: wrap by 2 pi into the range, else clip."""
    n = q.shape[0]
    out = False
    for i in range(n):
        if q[i] < lo[i] or q[i] > hi[i]:
            out = True
    if not out:
        return q
    two_pi = 2.0 * np.pi
    res = np.empty(n)
    for i in range(n):
        qi = q[i]
        if qi < lo[i] or qi > hi[i]:
            w = qi + two_pi * np.rint((mid[i] - qi) / two_pi)
            if w >= lo[i] and w <= hi[i]:
                qi = w
        res[i] = min(max(qi, lo[i]), hi[i])
    return res


@njit(**_OPTS)
def link_frames_jit(B, offset, q):
    """:func:`probrob.geometry.dh._link_frames` for one q: frames (n + 1, 4, 4)."""
    n = q.shape[0]
    frames = np.empty((n + 1, 4, 4))
    frames[0] = np.eye(4)
    A = np.empty((4, 4))
    for i in range(n):
        th = q[i] + offset[i]
        ct = np.cos(th)
        st = np.sin(th)
        for c in range(4):
            b0 = B[i, 0, c]
            b1 = B[i, 1, c]
            A[0, c] = ct * b0 - st * b1
            A[1, c] = st * b0 + ct * b1
            A[2, c] = B[i, 2, c]
            A[3, c] = B[i, 3, c]
        frames[i + 1] = frames[i] @ A
    return frames


@njit(**_OPTS)
def matrix_error_jit(R_Dt, t_D, T_C):
    """:func:`probrob.arm.kernels.matrix_error` with ``R_Dt = R_D'`` given as the transpose of a
    C-contiguous R_D (Fortran order), so that ``R_Dt @ dt`` is BLAS's gemv on R_D's memory
    without transposing, as numpy calls it for the view ``T_D[:3, :3].T`` (gemv with and
    without the transpose flag sum in different orders)."""
    M = R_Dt @ np.ascontiguousarray(T_C[:3, :3])
    dt = T_C[:3, 3] - t_D
    v = R_Dt @ dt
    r = np.empty(12)
    for c in range(3):
        for i in range(3):
            r[3 * c + i] = M[i, c] - (1.0 if i == c else 0.0)
    for i in range(3):
        r[9 + i] = v[i]
    return r


@njit(**_OPTS)
def _jacobian(R_Dt, frames):
    """:func:`probrob.arm.kernels.matrix_error_jacobian` of the geometric Jacobian of ``frames``."""
    n = frames.shape[0] - 1
    Jg = np.empty((6, n))
    pn0, pn1, pn2 = frames[n, 0, 3], frames[n, 1, 3], frames[n, 2, 3]
    for i in range(n):
        z0, z1, z2 = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        r0, r1, r2 = pn0 - frames[i, 0, 3], pn1 - frames[i, 1, 3], pn2 - frames[i, 2, 3]
        Jg[0, i] = z1 * r2 - z2 * r1
        Jg[1, i] = z2 * r0 - z0 * r2
        Jg[2, i] = z0 * r1 - z1 * r0
        Jg[3, i] = z0
        Jg[4, i] = z1
        Jg[5, i] = z2
    U = R_Dt @ np.ascontiguousarray(Jg[3:])                      # (3, n): u_i = R_D' w_i
    V = R_Dt @ np.ascontiguousarray(Jg[:3])                      # R_D' dt_C/dq_i
    M = R_Dt @ np.ascontiguousarray(frames[n, :3, :3])
    J = np.empty((12, n))
    S = np.zeros((3, 3))
    for i in range(n):
        u0, u1, u2 = U[0, i], U[1, i], U[2, i]
        S[0, 1] = u2 * -1.0
        S[0, 2] = u1 * 1.0
        S[1, 0] = u2 * 1.0
        S[1, 2] = u0 * -1.0
        S[2, 0] = u1 * -1.0
        S[2, 1] = u0 * 1.0
        SM = S @ M
        for c in range(3):
            for rr in range(3):
                J[3 * c + rr, i] = SM[rr, c]
        for rr in range(3):
            J[9 + rr, i] = V[rr, i]
    return J


@njit(**_OPTS)
def _lm_step(J, r, lam):
    """:func:`probrob.arm.kernels.lm_step`."""
    Jt = np.ascontiguousarray(J.T)
    A = Jt @ J
    n = A.shape[0]
    for i in range(n):
        A[i, i] += lam
    return np.linalg.solve(A, Jt @ r)


@njit(**_OPTS)
def lm_attempt_matrix(B, offset, lo, hi, mid, T_D, q, mode, tol2, max_iterations, lambda_init,
                      lambda_factor, lambda_max):
    """One attempt of :meth:`probrob.arm.ik.LMSolver._attempt` with the matrix error.

    Returns (q, cost, iterations, outside): as the numpy method.
    """
    R_Dt = np.ascontiguousarray(T_D[:3, :3]).T                   # Fortran order (see matrix_error_jit)
    t_D = T_D[:3, 3].copy()
    if mode != IGNORE:
        q = _project(q, lo, hi, mid)
    frames = link_frames_jit(B, offset, q)
    r = matrix_error_jit(R_Dt, t_D, frames[-1])
    cost = r @ r
    have_J = False
    J = np.empty((12, q.shape[0]))
    lam = lambda_init
    it = 0
    while cost > tol2 and it < max_iterations:
        it += 1
        if not have_J:
            J = _jacobian(R_Dt, frames)
            have_J = True
        q_new = q - _lm_step(J, r, lam)
        if mode == CLIP:
            q_new = _project(q_new, lo, hi, mid)
        frames_new = link_frames_jit(B, offset, q_new)
        r_new = matrix_error_jit(R_Dt, t_D, frames_new[-1])
        cost_new = r_new @ r_new
        if cost_new < cost:
            q, frames, r, cost = q_new, frames_new, r_new, cost_new
            have_J = False
            lam /= lambda_factor
        else:
            lam = max(lam, 1e-12) * lambda_factor
            if lam > lambda_max or lambda_factor == 1.0:
                break
    outside = False
    if mode == RESTART:
        q_in = _project(q, lo, hi, mid)
        same = True
        for i in range(q.shape[0]):
            if q_in[i] != q[i]:
                same = False
        if not same:
            converged = cost <= tol2
            fr = link_frames_jit(B, offset, q_in)
            r = matrix_error_jit(R_Dt, t_D, fr[-1])
            cost = r @ r
            q = q_in
            outside = converged and cost > tol2
    return q, cost, it, outside
