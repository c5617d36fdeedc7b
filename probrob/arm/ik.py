"""Levenberg-Marquardt inverse kinematics: a solver base that owns the loop, two error forms.

:class:`LMSolver` owns everything but the error: iterations, tolerance, the adaptation of the
damping factor lambda, joint limits (:class:`JointLimits`: every iterate projected onto
the limits, or solutions outside them rejected), restarts from random configurations drawn
from an explicit ``rng``, the reachability pre-check and the :class:`IKResult`. Subclasses write the error: ``residual(T_D, frames) -> r`` and
``jacobian(T_D, frames) -> dr/dq`` from the link frames at q; every step is eq. (1),

    Delta_q = (J'J + lambda I)^-1 J' r,      q <- clip(q - Delta_q)

accepted when it lowers |r|^2 (then lambda <- lambda / factor) and rejected otherwise
(lambda <- lambda * factor), as in robotics-toolbox-python's ``IK_LM``.

* :class:`MatrixErrorLM` -- the paper's form, eqs. (1)-(2): r = vec(T_D^-1 T_C(q) - I),
  12 entries, with its exact (12, n) Jacobian.
* :class:`TwistErrorLM` -- the common form: r = -[t_D - t_C; rotvec(R_D R_C')] (6 entries)
  with the geometric Jacobian.

An unreachable target is reported (``success=False`` with a reason), never returned as a
silent wrong pose; an invalid target raises ``ValueError``.

References
----------
*Eye-In-Hand Pose Estimation of Industrial Robots*, sec. II-C,
eqs. (1)-(2). P. Corke, J. Haviland, "Not your grandmother's toolbox -- the Robotics
Toolbox reinvented for Python", ICRA 2021 (``roboticstoolbox/robot/IK.py``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.arm.kernels import lm_step, matrix_error, matrix_error_jacobian, twist_error
from probrob.arm.lm_jit import CLIP, IGNORE, RESTART, lm_attempt_matrix
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.dh import DHTable, _link_frames
from probrob.geometry.jacobian import jacobian_from_frames

__all__ = ["JointLimits", "IKReason", "IKResult", "LMSolver", "MatrixErrorLM", "TwistErrorLM"]

_TWO_PI = 2.0 * np.pi
_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _identity(q):
    return q


def _check_target(target) -> NDArray[np.float64]:
    """One finite rigid 4x4 transform (orthonormal R, det +1, last row 0 0 0 1), or ValueError.

    The checks of ``probrob.core.se3.check_rigid`` (atol 1e-6) for a single transform,
    written for the per-solve budget.
    """
    T = np.asarray(target, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"target: expected one 4x4 transform, got shape {T.shape}")
    if not np.isfinite(T).all():
        raise ValueError("target: expected finite values, got NaN or inf")
    R = T[:3, :3]
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if (np.abs(R.T @ R - _EYE3).max() > 1e-6 or abs(det - 1.0) > 1e-6
            or np.abs(T[3] - _LAST_ROW).max() > 1e-6):
        raise ValueError("target: expected a rigid 4x4 transform [[R, t], [0, 1]] with "
                         "orthonormal R, det R = +1")
    return T


class JointLimits(str, Enum):
    """How the solver keeps to the joint limits."""

    CLIP = "clip"
    """Project every iterate onto the limits (wrap by 2 pi where that brings a joint into
    its range, clip otherwise). Stays on the warm start's branch: for tracking."""
    RESTART = "restart"
    """Iterate freely; wrap a converged solution by 2 pi into the limits and count the
    attempt as failed (and restart) when it stays outside, as robotics-toolbox-python's
    ``IK_LM`` does. Tells "reachable only outside the limits" apart (``OUTSIDE_LIMITS``);
    from cold starts on the IRB 120 it succeeds about as often as ``CLIP`` (99 % of 200
    random targets, 10 restarts) in fewer iterations (about 40 against 65)."""
    IGNORE = "ignore"
    """No limits."""


class IKReason(str, Enum):
    """Why a solve ended."""

    CONVERGED = "converged"
    """|r| <= tolerance."""
    OUT_OF_REACH = "out_of_reach"
    """The target position is farther from frame 1's origin (the IRB 120's shoulder) than
    the links after it can reach: no iterations are run."""
    OUTSIDE_LIMITS = "outside_limits"
    """Attempts converged, but only to joints outside the limits (``JointLimits.RESTART``)."""
    NOT_CONVERGED = "not_converged"
    """No attempt reached the tolerance (iteration limit, lambda limit or a stalled step):
    the target is out of reach, outside the joint limits or at a singularity."""


@dataclass(frozen=True)
class IKResult:
    """The outcome of one inverse-kinematics solve.

    Attributes
    ----------
    q : ndarray of shape (n_joints,)
        Joints of the lowest residual found (within the limits when they are respected);
        for ``OUT_OF_REACH`` the (projected) start. Only a solution when ``success``.
    success : bool
        Whether ``residual <= tolerance``.
    iterations : int
        LM iterations over all attempts (accepted and rejected steps).
    residual : float
        |r(q)|, the norm of the solver's residual vector at ``q`` (for
        :class:`MatrixErrorLM` the Frobenius norm of T_D^-1 T_C - I).
    reason : IKReason
    restarts : int
        Attempts after the first (from random configurations).
    """

    q: NDArray[np.float64]
    success: bool
    iterations: int
    residual: float
    reason: IKReason
    restarts: int = 0


class LMSolver(ABC):
    """Damped least-squares IK of a :class:`~probrob.geometry.dh.DHTable` arm (base class).

    Parameters
    ----------
    dh : DHTable
    tolerance : float
        Success when |r| <= tolerance.
    max_iterations : int
        Iterations per attempt (accepted and rejected steps).
    restarts : int
        Further attempts from random joints (uniform within the limits, [-pi, pi] for an
        unlimited joint) when an attempt fails.
    lambda_init : float
        Initial damping lambda of eq. (1).
    lambda_factor : float
        lambda is divided by it after an accepted step, multiplied after a rejected one
        (1 keeps lambda fixed, as eq. (1) reads).
    lambda_max : float
        An attempt ends when lambda exceeds it (no step lowers the residual).
    joint_limits : JointLimits or str
        ``"clip"`` (default: every iterate projected onto the limits), ``"restart"``
        (iterate freely, reject solutions outside the limits) or ``"ignore"``.
    seed : int
        Seed of the restart generator when ``solve`` gets no ``rng`` (same seed, same
        restarts).
    """

    def __init__(self, dh: DHTable, *, tolerance: float = 1e-9, max_iterations: int = 50,
                 restarts: int = 10, lambda_init: float = 1e-3, lambda_factor: float = 10.0,
                 lambda_max: float = 1e6, joint_limits: JointLimits | str = JointLimits.CLIP,
                 seed: int = 0):
        if not isinstance(dh, DHTable):
            raise ValueError(f"dh: expected a DHTable, got {type(dh).__name__}")
        for name, value in (("tolerance", tolerance), ("lambda_max", lambda_max)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
        if not (np.isfinite(lambda_init) and lambda_init >= 0):
            raise ValueError(f"lambda_init: expected a finite number >= 0, got {lambda_init!r}")
        if not (np.isfinite(lambda_factor) and lambda_factor >= 1):
            raise ValueError(f"lambda_factor: expected a finite number >= 1, got {lambda_factor!r}")
        if int(max_iterations) != max_iterations or max_iterations < 1:
            raise ValueError(f"max_iterations: expected a positive integer, got {max_iterations!r}")
        if int(restarts) != restarts or restarts < 0:
            raise ValueError(f"restarts: expected an integer >= 0, got {restarts!r}")
        self.dh = dh
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.restarts = int(restarts)
        self.lambda_init = float(lambda_init)
        self.lambda_factor = float(lambda_factor)
        self.lambda_max = float(lambda_max)
        try:
            self.joint_limits = JointLimits(joint_limits)
        except ValueError:
            raise ValueError(f"joint_limits: expected one of {[m.value for m in JointLimits]}, "
                             f"got {joint_limits!r}") from None
        self.seed = seed
        lo = np.where(np.isfinite(dh.lower), dh.lower, -np.pi)
        hi = np.where(np.isfinite(dh.upper), dh.upper, np.pi)
        self._sample_box = (lo, hi)
        self._mid = 0.5 * (lo + hi)

    # -- what a subclass writes ---------------------------------------------------------
    @abstractmethod
    def residual(self, T_D: NDArray[np.float64], frames: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
        """Residual r of shape (k,) at the joints whose link frames (n + 1, 4, 4) are given."""

    @abstractmethod
    def jacobian(self, T_D: NDArray[np.float64], frames: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
        """Jacobian dr/dq of shape (k, n) at the same joints."""

    # -- the loop ----------------------------------------------------------------------
    def _project(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Onto the limits: wrap out-of-range joints by 2 pi into their range where possible, clip the rest.

        FK is 2 pi-periodic in every revolute joint, so the wrap leaves the pose unchanged;
        it keeps LM from stalling at a limit that the angle has merely wound past.
        """
        lo, hi = self.dh.lower, self.dh.upper
        out = (q < lo) | (q > hi)
        if not out.any():
            return q
        mid = self._mid
        wrapped = q + _TWO_PI * np.round((mid - q) / _TWO_PI)
        q = np.where(out & (wrapped >= lo) & (wrapped <= hi), wrapped, q)
        return np.clip(q, lo, hi)

    def _evaluate(self, T_D, q):
        frames = _link_frames(self.dh, q)
        r = self.residual(T_D, frames)
        return frames, r, float(r @ r)

    def _attempt(self, T_D, q) -> tuple[NDArray[np.float64], float, int, bool]:
        """One LM run from q: (q, |r(q)|^2, iterations, converged-but-outside-limits).

        The returned q is within the limits unless they are ignored; with
        ``JointLimits.RESTART`` a solution that no 2 pi wrap brings inside is clipped (its
        cost recomputed) and flagged.
        """
        tol2 = self.tolerance ** 2
        mode = self.joint_limits
        project = self._project if mode is JointLimits.CLIP else _identity
        q = q if mode is JointLimits.IGNORE else self._project(q)
        frames, r, cost = self._evaluate(T_D, q)
        J = None
        lam = self.lambda_init
        it = 0
        while cost > tol2 and it < self.max_iterations:
            it += 1
            if J is None:                                            # only after accepting
                J = self.jacobian(T_D, frames)
            q_new = project(q - lm_step(J, r, lam))                  # eq. (1), q_C - Delta_q
            frames_new, r_new, cost_new = self._evaluate(T_D, q_new)
            if cost_new < cost:                                      # accept, trust more
                q, frames, r, cost, J = q_new, frames_new, r_new, cost_new, None
                lam /= self.lambda_factor
            else:                                                    # reject, damp more
                lam = max(lam, 1e-12) * self.lambda_factor
                if lam > self.lambda_max or self.lambda_factor == 1.0:
                    break
        outside = False
        if mode is JointLimits.RESTART:
            q_in = self._project(q)                      # a 2 pi wrap, or a clip
            if not np.array_equal(q_in, q):
                converged = cost <= tol2
                _, r, cost = self._evaluate(T_D, q_in)
                q = q_in
                outside = converged and cost > tol2
        return q, cost, it, outside

    def _out_of_reach(self, T_D) -> bool:
        """min over joint 1 of |t_D - p_1| > reach of links 2..n (frame 1 on its circle)."""
        dh = self.dh
        t = T_D[:3, 3]
        rho = np.hypot(t[0], t[1])
        dist = np.hypot(rho - abs(dh.a[0]), t[2] - dh.d[0])
        return bool(dist > dh.reach * (1 + 1e-9))

    def solve(self, target: ArrayLike, q0: ArrayLike | None = None, *,
              rng: RNGLike = None) -> IKResult:
        """Joints q with FK(q) = target, warm-started from ``q0``.

        Parameters
        ----------
        target : array_like of shape (4, 4)
            Desired flange pose T_D in the base frame (a rigid transform).
        q0 : array_like of shape (n_joints,), optional
            Start (the previous estimate when tracking); the middle of the joint ranges
            (0 for unlimited joints) by default. Projected onto the limits unless ignored.
        rng : int, SeedSequence or Generator, optional
            Source of the restart configurations; ``self.seed`` when None. Only drawn
            from when the first attempt fails.

        Returns
        -------
        IKResult

        Raises
        ------
        ValueError
            If ``target`` is not a finite rigid transform or ``q0`` has the wrong shape.
        """
        T_D = _check_target(target)
        dh = self.dh
        q0 = np.array(dh.check_q(self._mid if q0 is None else q0, "q0"))   # never the caller's
        if q0.ndim != 1:
            raise ValueError(f"q0: expected shape ({dh.n_joints},), got {q0.shape}")
        if self._out_of_reach(T_D):
            q = q0 if self.joint_limits is JointLimits.IGNORE else self._project(q0)
            _, _, cost = self._evaluate(T_D, q)
            return IKResult(q, False, 0, float(np.sqrt(cost)), IKReason.OUT_OF_REACH, 0)
        tol2 = self.tolerance ** 2
        best_q, best_cost, iterations, outside = self._attempt(T_D, q0)
        any_outside = outside
        attempts = 0
        gen = None
        while best_cost > tol2 and attempts < self.restarts:
            attempts += 1
            gen = as_generator(self.seed if rng is None else rng) if gen is None else gen
            q, cost, it, outside = self._attempt(T_D, gen.uniform(*self._sample_box))
            iterations += it
            any_outside |= outside
            if cost < best_cost:
                best_q, best_cost = q, cost
        ok = best_cost <= tol2
        reason = (IKReason.CONVERGED if ok else
                  IKReason.OUTSIDE_LIMITS if any_outside else IKReason.NOT_CONVERGED)
        return IKResult(best_q, ok, iterations, float(np.sqrt(best_cost)), reason, attempts)

    def solve_trajectory(self, targets: Iterable[ArrayLike], q0: ArrayLike | None = None, *,
                         rng: RNGLike = None) -> list[IKResult]:
        """Solve a sequence of targets, each warm-started from the previous result's q.

        Parameters
        ----------
        targets : iterable of array_like of shape (4, 4), or ndarray (m, 4, 4)
        q0 : array_like of shape (n_joints,), optional
            Start for the first target.
        rng : int, SeedSequence or Generator, optional
            One generator shared by all restarts of the sequence.

        Returns
        -------
        list of IKResult
            One per target. A failed solve is kept and the next one starts from its
            (best) q.
        """
        gen = as_generator(self.seed if rng is None else rng)
        results: list[IKResult] = []
        q = q0
        for k, T in enumerate(targets):
            try:
                res = self.solve(T, q, rng=gen)
            except ValueError as exc:
                raise ValueError(f"targets[{k}]: {exc}") from None
            results.append(res)
            q = res.q
        return results


class MatrixErrorLM(LMSolver):
    """LM IK with the paper's matrix error, eqs. (1)-(2).

    r = Delta_e = vec(T_D^-1 T_C(q) - I) (12 entries, :func:`~probrob.arm.kernels.matrix_error`)
    with J = d Delta_e / dq (12 x n, :func:`~probrob.arm.kernels.matrix_error_jacobian`).
    Rotation entries are dimensionless and translation entries in metres, so the residual
    weighs 1 rad of rotation error like about 1.4 m of position error; at the default
    tolerance (1e-9) both are far below any measurement noise.

    Examples
    --------
    >>> from probrob.geometry.dh import IRB120, forward_kinematics
    >>> q = np.array([0.3, -0.2, 0.4, 0.1, 0.5, -0.3])
    >>> res = MatrixErrorLM(IRB120).solve(forward_kinematics(IRB120, q), q + 0.05)
    >>> res.success, bool(np.allclose(res.q, q, atol=1e-7))
    (True, True)
    """

    def residual(self, T_D, frames):
        return matrix_error(T_D, frames[-1])                         # eq. (2)

    def _attempt(self, T_D, q):
        """The compiled attempt (:func:`probrob.arm.lm_jit.lm_attempt_matrix`, bit-identical
        to :meth:`LMSolver._attempt`) unless a subclass writes its own error."""
        cls = type(self)
        if cls.residual is not MatrixErrorLM.residual or cls.jacobian is not MatrixErrorLM.jacobian:
            return super()._attempt(T_D, q)
        dh = self.dh
        q, cost, it, outside = lm_attempt_matrix(
            dh._B, dh.theta_offset, dh.lower, dh.upper, self._mid, T_D, np.asarray(q, np.float64),
            _MODES[self.joint_limits], self.tolerance ** 2, self.max_iterations, self.lambda_init,
            self.lambda_factor, self.lambda_max)
        return q, float(cost), int(it), bool(outside)

    def jacobian(self, T_D, frames):
        return matrix_error_jacobian(T_D, frames[-1], jacobian_from_frames(frames))


class TwistErrorLM(LMSolver):
    """LM IK with the common 6-vector pose error and the geometric Jacobian.

    r = -[t_D - t_C; rotvec(R_D R_C')] (:func:`~probrob.arm.kernels.twist_error`, base frame)
    with J = J_geo(q) (exact for the translation rows, first order for the rotation rows).
    The subtracted step -(J'J + lambda I)^-1 J' r is robotics-toolbox-python's ``IK_LM``
    step on its error e = -r.
    """

    def residual(self, T_D, frames):
        return -twist_error(T_D, frames[-1])

    def jacobian(self, T_D, frames):
        return jacobian_from_frames(frames)


_MODES = {JointLimits.CLIP: CLIP, JointLimits.RESTART: RESTART, JointLimits.IGNORE: IGNORE}
