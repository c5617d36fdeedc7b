"""Grid (histogram) Bayes filter over the corridor position (Thrun Table 4.1)."""

from __future__ import annotations

import numpy as np
from scipy.stats import norm

from probrob.core.beliefs import GaussianBelief, GridBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.corridor._inputs import (check_control, check_gaussian_prior, check_models,
                                      check_observation, max_displacement)
from probrob.corridor.kernels import discrete_bayes_update, door_log_likelihood, grid_predict, local_mode_mean
from probrob.corridor.models import CorridorMap, DetectorModel, OdometryNoise


class GridBayesFilter(Estimator):
    """Histogram filter over x in ``[0, corridor_map.length]``.

    Parameters
    ----------
    corridor_map : CorridorMap
        The map the robot is given (door positions).
    odometry_noise : OdometryNoise
        Motion noise: the variance of a step ``u`` is ``odometry_noise.variance(u)``.
    detector_model : DetectorModel
        The door detector's hit, false-alarm and offset statistics.
    resolution : float, default 0.05
        Cell size in metres.

    Attributes
    ----------
    belief_ : GridBelief
        Log-probabilities over the cell centres.

    Examples
    --------
    >>> from probrob.corridor import CorridorMap, DetectorModel, OdometryNoise, DoorObservation
    >>> m = CorridorMap(10.0, (2.0, 7.0), 1.0)
    >>> f = GridBayesFilter(m, OdometryNoise(0.05), DetectorModel(0.9, 0.05, 0.05, 1.0))
    >>> f.reset(rng=0).update(DoorObservation(True)).belief_.p.max() > 1.0 / 200
    True
    """

    state_dim = 1
    _probrob_tags = {"deterministic": True}

    def __init__(self, corridor_map: CorridorMap, odometry_noise: OdometryNoise,
                 detector_model: DetectorModel, resolution: float = 0.05):
        self.corridor_map = corridor_map
        self.odometry_noise = odometry_noise
        self.detector_model = detector_model
        self.resolution = resolution

    def _centers(self) -> np.ndarray:
        n = int(np.ceil(self.corridor_map.length / self.resolution))
        return (np.arange(n) + 0.5) * self.resolution

    def _reset(self, prior, rng) -> GridBelief:
        check_models(self.corridor_map, self.odometry_noise, self.detector_model)
        if not self.resolution > 0:
            raise ValueError(f"resolution: expected a positive cell size, got {self.resolution}")
        centers = self._centers()
        if prior is None:                                   # global localization
            return GridBelief.uniform(centers, cell_volume=self.resolution)
        if isinstance(prior, GridBelief):
            if prior.centers.shape != (centers.size, 1) or not np.allclose(prior.centers[:, 0], centers):
                raise ValueError("prior: a GridBelief over other cells than this filter's grid")
            return prior
        g = check_gaussian_prior(prior)
        sd = np.sqrt(g.cov_[0, 0])
        edges = np.append(centers - 0.5 * self.resolution, centers[-1] + 0.5 * self.resolution)
        mass = np.diff(norm.cdf(edges, loc=g.mean_[0], scale=sd))
        if not mass.sum() > 0:
            raise ValueError("prior: the Gaussian puts no mass inside the corridor")
        with np.errstate(divide="ignore"):
            return GridBelief(np.log(mass), centers, cell_volume=self.resolution)

    def _predict(self, control) -> GridBelief:
        u = check_control(control, limit=max_displacement(self.corridor_map,
                                                          self.odometry_noise))
        b = self.belief_
        log_p = grid_predict(b.log_p, u, self.odometry_noise.variance(u), self.resolution)
        return GridBelief(log_p, b.centers, b.cell_volume)

    def _update(self, observation) -> GridBelief:
        z = check_observation(observation)
        b = self.belief_
        ll = door_log_likelihood(b.centers[:, 0], z, self.corridor_map, self.detector_model,
                                 smoothing_var=self.resolution ** 2 / 12.0)   # average over the cell
        return GridBelief(discrete_bayes_update(b.log_p, ll), b.centers, b.cell_volume)

    def estimate(self) -> Estimate:
        self._check_is_reset("estimate")
        b = self.belief_
        x, mass = local_mode_mean(b.centers[:, 0], b.p, bin_width=0.25, window=0.5)
        cov = b.cov()
        return Estimate(np.array([x]), cov, float(np.sqrt(cov[0, 0])), belief=b,
                        info={"mode_mass": mass, "mean": float(b.mean()[0])})
