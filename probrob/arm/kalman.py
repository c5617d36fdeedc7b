"""Joint-space Kalman filter: camera-derived joints fused with a constant-velocity model.

State x = (q, dq/dt), 2n entries (joint angles first). With a time step dt (the control):

    x_t = F x_{t-1} + w,   F = [[I, dt I], [0, I]],
    Q = a^2 [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]       (white-noise acceleration)
    z_t = H x_t + v,       H = [I, 0],   R = sigma_z^2 I    (joints from the IK)

(Kalman notation: Q is the motion noise, R the measurement noise.) The predict and update
are filterpy's ``KalmanFilter``; Q is ``filterpy.common.Q_continuous_white_noise`` with
``block_size=n, order_by_dim=False`` (states ordered q_1..q_n, dq_1..dq_n).

References
----------
Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications to Tracking and
Navigation*, Wiley 2001, sec. 6.2.2 (continuous white-noise acceleration model).
"""

from __future__ import annotations

import numbers

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter as _FilterpyKF

from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate, Estimator

__all__ = ["JointKalmanFilter", "MAX_TIME_STEP_S"]

#: The longest time step ``predict`` accepts, seconds. For a long step Q dominates the
#: predicted covariance, and Q's angle-rate block ``[[dt^3/3, dt^2/2], [dt^2/2, dt]]`` has
#: the condition number 4 dt^2 / 3 (its eigenvalues tend to dt^3 / 3 and dt / 4, whatever
#: the acceleration density). Kept at 1e12 or less (dt up to 8.7e5 s, ten days), the
#: covariance keeps four orders of magnitude above float64's 1 / eps: measured, dt = 1e8 s
#: already gives one that is not positive definite, and dt = 1e120 s an OverflowError.
MAX_TIME_STEP_S = float(np.sqrt(0.75e12))


def _positive(value, name: str) -> float:
    if not isinstance(value, numbers.Real) or not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
    return float(value)


class JointKalmanFilter(Estimator):
    """Kalman filter over (q, dq/dt) that smooths the joints the IK gives per frame.

    Parameters
    ----------
    n_joints : int
        Number of joints n (state dimension 2n).
    acceleration_std : float
        a, the white-noise acceleration density (rad s^-3/2): how fast joint rates change.
    measurement_std : float
        sigma_z, the standard deviation of an IK joint measurement (rad).
    prior_std : float
        Standard deviation of the default prior's joints (about 0; rad).
    prior_rate_std : float
        Standard deviation of the default prior's joint rates (about 0; rad/s).
    gate : float or None
        Validation gate: a measurement with squared Mahalanobis innovation
        y' S^-1 y > gate is ignored (S = H P H' + R); None accepts every one. chi-square
        with n degrees of freedom: 16.8 is its 99 % quantile for n = 6.

    Notes
    -----
    ``predict(dt)`` takes the time step in seconds (at most :data:`MAX_TIME_STEP_S`);
    ``update(q)`` takes the joints of shape
    (n,) from the IK (``None`` when the IK or the tracking failed: no update).

    Attributes
    ----------
    belief_ : GaussianBelief of dimension 2n
    kf_ : filterpy.kalman.KalmanFilter
    n_rejected_ : int
        Measurements the gate ignored.
    """

    _probrob_tags = {"deterministic": True}

    def __init__(self, n_joints: int = 6, acceleration_std: float = 1.0,
                 measurement_std: float = 0.01, prior_std: float = np.pi,
                 prior_rate_std: float = 1.0, gate: float | None = None):
        self.n_joints = n_joints
        self.acceleration_std = acceleration_std
        self.measurement_std = measurement_std
        self.prior_std = prior_std
        self.prior_rate_std = prior_rate_std
        self.gate = gate

    @property
    def state_dim(self) -> int:                          # type: ignore[override]
        return 2 * int(self.n_joints)

    @property
    def angular_dims(self) -> tuple[int, ...]:           # type: ignore[override]
        return tuple(range(int(self.n_joints)))

    def _reset(self, prior, rng) -> GaussianBelief:
        n = self.n_joints
        if not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"n_joints: expected a positive integer, got {n!r}")
        for name in ("acceleration_std", "measurement_std", "prior_std", "prior_rate_std"):
            _positive(getattr(self, name), name)
        if self.gate is not None:
            _positive(self.gate, "gate")
        if prior is None:
            var = np.r_[np.full(n, self.prior_std ** 2), np.full(n, self.prior_rate_std ** 2)]
            g = GaussianBelief(np.zeros(2 * n), np.diag(var))
        elif isinstance(prior, GaussianBelief) and prior.dim == 2 * n:
            g = prior
        else:
            raise ValueError(f"prior: expected None or a GaussianBelief of dimension {2 * n} "
                             f"(q then dq/dt), got {prior!r}")
        kf = _FilterpyKF(dim_x=2 * n, dim_z=n)
        kf.x = g.mean().reshape(-1, 1)
        kf.P = g.cov()
        kf.H = np.hstack([np.eye(n), np.zeros((n, n))])              # H = [I, 0]
        kf.R = self.measurement_std ** 2 * np.eye(n)                 # R = sigma_z^2 I
        self.kf_ = kf
        self.n_rejected_ = 0
        return g

    def _belief(self) -> GaussianBelief:
        return GaussianBelief(self.kf_.x.reshape(-1), self.kf_.P)

    def _predict(self, control) -> GaussianBelief:
        if isinstance(control, np.ndarray) and control.shape in ((), (1,)):
            control = float(control.reshape(-1)[0])
        if isinstance(control, bool) or not isinstance(control, numbers.Real) \
                or not (np.isfinite(control) and control > 0):
            raise ValueError(f"control: expected the time step dt > 0 in seconds, got {control!r}")
        if control > MAX_TIME_STEP_S:
            raise ValueError(f"control: expected a time step of at most {MAX_TIME_STEP_S:.3g} s "
                             f"(beyond it the constant-velocity covariance Q is too "
                             f"ill-conditioned for float64), got {control!r}")
        n, dt = int(self.n_joints), float(control)
        F = np.eye(2 * n)
        F[:n, n:] = dt * np.eye(n)                                   # q += dt dq/dt
        Q = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=self.acceleration_std ** 2,
                                     block_size=n, order_by_dim=False)
        self.kf_.predict(F=F, Q=Q)
        return self._belief()

    def _update(self, observation) -> GaussianBelief:
        z = np.asarray(observation, dtype=np.float64) if not isinstance(observation, str) else None
        n = int(self.n_joints)
        if z is None or z.shape != (n,) or not np.all(np.isfinite(z)):
            raise ValueError(f"observation: expected {n} finite joint angles (rad) or None, "
                             f"got {observation!r}")
        if self.gate is not None:
            y = z - (self.kf_.H @ self.kf_.x).ravel()                 # innovation
            S = self.kf_.H @ self.kf_.P @ self.kf_.H.T + self.kf_.R
            if float(y @ np.linalg.solve(S, y)) > self.gate:
                self.n_rejected_ += 1
                return self.belief_
        self.kf_.update(z.reshape(-1, 1))
        return self._belief()

    def estimate(self) -> Estimate:
        """Mean (q, dq/dt), covariance, spread = root trace of the joint block (rad)."""
        self._check_is_reset("estimate")
        b = self.belief_
        n = int(self.n_joints)
        spread = float(np.sqrt(np.trace(b.cov_[:n, :n])))
        return Estimate(b.mean(), b.cov(), spread, belief=b,
                        info={"n_rejected": self.n_rejected_})
