"""The paper's eye-in-hand joint estimator: camera pose -> flange pose -> LM IK (sec. II-C).

Each observation is the camera pose in the robot base frame (the ChArUco anchor composed
with the SLAM pose, :mod:`probrob.arm.frames`), or ``None`` when tracking is lost. The
flange pose T_D = T_base_camera T_flange_camera^-1 is turned into joints by the paper's LM
(eqs. 1-2), warm-started from the previous estimate. There is no motion model: ``predict``
keeps the belief.

The belief is Gaussian in joint space, N(q_IK, Sigma_q) with the camera-pose noise
pulled back through the geometric Jacobian at q_IK (first order),

    Sigma_q = J^+ Sigma_x J^+',    Sigma_x = diag(sigma_t^2 I_3, sigma_r^2 I_3)

in the Jacobian's (v, w) coordinates (the camera-to-flange lever arm is ignored).
A target the IK cannot reach leaves the belief as it was and is reported in the
estimate's ``info`` (``ik_success``, ``ik_reason``): never a silent wrong pose.
"""

from __future__ import annotations

import numbers

import numpy as np

from probrob.arm.ik import IKReason, LMSolver, MatrixErrorLM
from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.core.se3 import check_rigid, invert
from probrob.geometry.dh import IRB120, DHTable
from probrob.geometry.jacobian import geometric_jacobian

__all__ = ["CameraIKEstimator"]


class JointSpaceEstimator(Estimator):
    """Base of the arm's estimators whose state is the joint vector q of ``self.dh`` (rad).

    ``state_dim`` is the table's number of joints and every component is an angle (wrapped
    in the errors), so the subclasses differ only in how they measure q.
    """

    dh: DHTable

    @property
    def state_dim(self) -> int:                          # type: ignore[override]
        return self.dh.n_joints

    @property
    def angular_dims(self) -> tuple[int, ...]:           # type: ignore[override]
        return tuple(range(self.dh.n_joints))


class CameraIKEstimator(JointSpaceEstimator):
    """Joints from camera poses by warm-started LM IK (the paper's estimator).

    Parameters
    ----------
    dh : DHTable
        The arm (the IRB 120 by default).
    T_flange_camera : array_like of shape (4, 4) or None
        Camera pose on the flange (hand-eye calibration); identity when None.
    translation_std, rotation_std : float
        Camera-pose noise (m, rad) for the belief's covariance.
    solver : LMSolver or None
        The IK; ``MatrixErrorLM(dh)`` (eqs. 1-2) when None. Its restarts use its own
        ``seed``, so the estimator draws no random numbers.

    Notes
    -----
    ``predict(control)`` accepts anything (``None`` or a time step) and changes nothing.
    ``update(T_base_camera)`` takes a rigid 4x4 transform.
    The default prior is the middle of the joint ranges with a standard deviation of pi:
    the first update is a cold solve (with restarts), later ones start from the estimate.

    Attributes
    ----------
    belief_ : GaussianBelief of dimension n_joints
    solver_ : LMSolver
    last_ik_ : IKResult or None
        The last solve (None before the first update).
    """

    _probrob_tags = {"deterministic": True}

    def __init__(self, dh: DHTable = IRB120, T_flange_camera=None, translation_std: float = 0.003,
                 rotation_std: float = 0.005, solver: LMSolver | None = None):
        self.dh = dh
        self.T_flange_camera = T_flange_camera
        self.translation_std = translation_std
        self.rotation_std = rotation_std
        self.solver = solver

    def _reset(self, prior, rng) -> GaussianBelief:
        if not isinstance(self.dh, DHTable):
            raise ValueError(f"dh: expected a DHTable, got {type(self.dh).__name__}")
        for name in ("translation_std", "rotation_std"):
            v = getattr(self, name)
            if not isinstance(v, numbers.Real) or not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive finite number, got {v!r}")
        T_fc = np.eye(4) if self.T_flange_camera is None else check_rigid(
            self.T_flange_camera, "T_flange_camera")
        if T_fc.shape != (4, 4):
            raise ValueError(f"T_flange_camera: expected one 4x4 transform, got {T_fc.shape}")
        solver = MatrixErrorLM(self.dh) if self.solver is None else self.solver
        if not isinstance(solver, LMSolver) or solver.dh is not self.dh:
            raise ValueError("solver: expected an LMSolver built for this estimator's dh")
        n = self.dh.n_joints
        if prior is None:
            lo = np.where(np.isfinite(self.dh.lower), self.dh.lower, -np.pi)
            hi = np.where(np.isfinite(self.dh.upper), self.dh.upper, np.pi)
            g = GaussianBelief(0.5 * (lo + hi), np.pi ** 2 * np.eye(n))
        elif isinstance(prior, GaussianBelief) and prior.dim == n:
            g = prior
        else:
            raise ValueError(f"prior: expected None or a GaussianBelief over the {n} joints, "
                             f"got {prior!r}")
        self.T_camera_flange_ = invert(T_fc)
        self.solver_ = solver
        self.last_ik_ = None
        return g

    def _predict(self, control) -> GaussianBelief:
        return self.belief_                              # no motion model (the paper's IK)

    def _update(self, observation) -> GaussianBelief:
        try:
            T_bc = check_rigid(observation, "observation")
        except ValueError as err:
            raise ValueError(f"observation: expected the camera pose T_base_camera, a rigid "
                             f"4x4 transform, or None ({err})") from None
        if T_bc.shape != (4, 4):
            raise ValueError(f"observation: expected one 4x4 transform, got shape {T_bc.shape}")
        T_D = T_bc @ self.T_camera_flange_               # T_base_flange
        res = self.solver_.solve(T_D, self.belief_.mean_)
        self.last_ik_ = res
        if not res.success:
            return self.belief_
        J_pinv = np.linalg.pinv(geometric_jacobian(self.dh, res.q))
        sigma_x = np.diag(np.r_[np.full(3, self.translation_std ** 2),
                                np.full(3, self.rotation_std ** 2)])
        return GaussianBelief(res.q, J_pinv @ sigma_x @ J_pinv.T)     # J^+ Sigma_x J^+'

    def estimate(self) -> Estimate:
        """The joints, their covariance, and the last IK outcome in ``info``."""
        self._check_is_reset("estimate")
        b = self.belief_
        res = self.last_ik_
        info = {"ik_success": None if res is None else res.success,
                "ik_reason": None if res is None else IKReason(res.reason).value,
                "ik_iterations": None if res is None else res.iterations}
        return Estimate(b.mean(), b.cov(), b.spread(), belief=b, info=info)
