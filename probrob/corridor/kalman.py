"""Kalman filter over the corridor position: filterpy's ``KalmanFilter`` wrapped.

A single Gaussian cannot hold "in front of one of several doors": started without knowing
the position, it associates each door it sees with the door nearest to its own estimate
(maximum-likelihood data association) and often locks onto the wrong one. This is the
point of the lecture; started from a known position it tracks well.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter as _FilterpyKF

from probrob.core.beliefs import GaussianBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.corridor._inputs import (check_control, check_gaussian_prior, check_models,
                                      check_observation, max_displacement)
from probrob.corridor.models import CorridorMap, DetectorModel, OdometryNoise


class KalmanFilter(Estimator):
    """1-D Kalman filter; the door measurement becomes a position fix by data association.

    Motion: x_t = x_{t-1} + u_t + e, e ~ N(0, Q_t), Q_t = odometry_noise.variance(u_t)
    (Kalman notation: Q is the motion noise, R the measurement noise; see docs/notation).
    Measurement: with an offset, z = d_j - offset and R = offset_std^2, where d_j is the door
    nearest to x_bar + offset; a door seen without an offset gives z = d_j (nearest to x_bar)
    with R = door_width^2 / 12. No door seen: no update (a Gaussian cannot use "not here").

    Parameters
    ----------
    corridor_map, odometry_noise, detector_model
        As for :class:`~probrob.corridor.GridBayesFilter`.
    gate : float or None, default 6.63
        Validation gate: a fix whose squared Mahalanobis distance from the prediction,
        ``(z - x_bar)^2 / (P + R)``, exceeds ``gate`` is ignored. The default is the 99 %
        quantile of chi-square with one degree of freedom; ``None`` accepts every fix.

    Attributes
    ----------
    belief_ : GaussianBelief
    kf_ : filterpy.kalman.KalmanFilter
        The wrapped filter (``x``, ``P`` equal ``belief_``).
    """

    state_dim = 1
    _probrob_tags = {"deterministic": True}

    def __init__(self, corridor_map: CorridorMap, odometry_noise: OdometryNoise,
                 detector_model: DetectorModel, gate: float | None = 6.63):
        self.corridor_map = corridor_map
        self.odometry_noise = odometry_noise
        self.detector_model = detector_model
        self.gate = gate

    def _reset(self, prior, rng) -> GaussianBelief:
        check_models(self.corridor_map, self.odometry_noise, self.detector_model)
        length = self.corridor_map.length
        g = (GaussianBelief([0.5 * length], [[length ** 2 / 12.0]]) if prior is None
             else check_gaussian_prior(prior))             # uniform's mean and variance
        kf = _FilterpyKF(dim_x=1, dim_z=1)
        kf.x = g.mean().reshape(1, 1)
        kf.P = g.cov()
        kf.F = np.eye(1)
        kf.B = np.eye(1)
        kf.H = np.eye(1)
        self.kf_ = kf
        return g

    def _belief_from_kf(self) -> GaussianBelief:
        return GaussianBelief(self.kf_.x.reshape(-1), self.kf_.P)

    def _predict(self, control) -> GaussianBelief:
        u = check_control(control, limit=max_displacement(self.corridor_map,
                                                          self.odometry_noise))
        self.kf_.predict(u=np.array([[u]]), Q=np.array([[self.odometry_noise.variance(u)]]))
        return self._belief_from_kf()

    def _update(self, observation) -> GaussianBelief:
        z = check_observation(observation)
        if not z.door_visible:
            return self.belief_
        x_bar = float(self.kf_.x[0, 0])
        doors = self.corridor_map.doors
        if z.offset is not None:
            j = int(np.argmin(np.abs(doors - (x_bar + z.offset))))
            fix, var = doors[j] - z.offset, self.detector_model.offset_std_m ** 2
        else:
            j = int(np.argmin(np.abs(doors - x_bar)))
            fix, var = doors[j], self.corridor_map.door_width ** 2 / 12.0
        if self.gate is not None:
            s = float(self.kf_.P[0, 0]) + var
            if (fix - x_bar) ** 2 / s > self.gate:
                return self.belief_
        self.kf_.update(np.array([[fix]]), R=np.array([[var]]))
        return self._belief_from_kf()

    def estimate(self) -> Estimate:
        self._check_is_reset("estimate")
        b = self.belief_
        return Estimate(b.mean(), b.cov(), b.spread(), belief=b)
