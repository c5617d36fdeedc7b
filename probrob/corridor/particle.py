"""Particle filter (Monte Carlo localization) over the corridor position (Thrun Table 4.3)."""

from __future__ import annotations


import numpy as np

from probrob.core.beliefs import ParticleBelief
from probrob.core.estimator import Estimate, Estimator
from probrob.core.resampling import get_resampler
from probrob.core.weights import normalize_log_weights
from probrob.corridor._inputs import (check_control, check_gaussian_prior, check_models,
                                      check_observation, max_displacement)
from probrob.corridor.kernels import door_log_likelihood, local_mode_mean
from probrob.corridor.models import CorridorMap, DetectorModel, OdometryNoise


class ParticleFilter(Estimator):
    """Sampling-importance-resampling particle filter with a pluggable resampler.

    Parameters
    ----------
    corridor_map, odometry_noise, detector_model
        As for :class:`~probrob.corridor.GridBayesFilter`.
    n_particles : int, default 1000
    resampler : str or callable, default "systematic"
        A name of :class:`probrob.core.resampling.Resampler` or a function
        ``(weights, rng) -> indices``.
    ess_threshold : float, default 0.5
        Resample after an update when the effective sample size falls below
        ``ess_threshold * n_particles`` (1.0: always).
    bandwidth_m : float, default 0.02
        Each particle stands for the positions within a Gaussian kernel of this standard
        deviation: the offset likelihood is averaged over it (``smoothing_var`` of
        :func:`~probrob.corridor.kernels.door_log_likelihood`). With 0 and a detector good to
        3 mm, a door hypothesis survives only if a particle happens to lie within millimetres
        of it, and the filter loses the true door in a quarter of the runs (measured; see
        docs/corridor.md).

    Attributes
    ----------
    belief_ : ParticleBelief
    """

    state_dim = 1

    def __init__(self, corridor_map: CorridorMap, odometry_noise: OdometryNoise,
                 detector_model: DetectorModel, n_particles: int = 1000,
                 resampler="systematic", ess_threshold: float = 0.5, bandwidth_m: float = 0.02):
        self.corridor_map = corridor_map
        self.odometry_noise = odometry_noise
        self.detector_model = detector_model
        self.n_particles = n_particles
        self.resampler = resampler
        self.ess_threshold = ess_threshold
        self.bandwidth_m = bandwidth_m

    def _reset(self, prior, rng) -> ParticleBelief:
        check_models(self.corridor_map, self.odometry_noise, self.detector_model)
        if int(self.n_particles) != self.n_particles or self.n_particles < 1:
            raise ValueError(f"n_particles: expected a positive integer, got {self.n_particles}")
        if not 0 <= self.ess_threshold <= 1:
            raise ValueError(f"ess_threshold: expected a value in [0, 1], got {self.ess_threshold}")
        if not self.bandwidth_m >= 0:
            raise ValueError(f"bandwidth_m: expected a non-negative width, got {self.bandwidth_m}")
        get_resampler(self.resampler)                       # fail early on an unknown name
        n, length = int(self.n_particles), self.corridor_map.length
        if prior is None:                                   # global localization
            x = rng.uniform(0.0, length, size=n)
        elif isinstance(prior, ParticleBelief):
            if prior.dim != 1:
                raise ValueError(f"prior: expected a 1-D ParticleBelief, got dim {prior.dim}")
            return prior
        else:
            g = check_gaussian_prior(prior)
            x = np.clip(rng.normal(g.mean_[0], np.sqrt(g.cov_[0, 0]), size=n), 0.0, length)
        return ParticleBelief(x[:, None])

    def _predict(self, control) -> ParticleBelief:
        u = check_control(control, limit=max_displacement(self.corridor_map,
                                                          self.odometry_noise))
        b = self.belief_
        sd = np.sqrt(self.odometry_noise.variance(u))
        x = b.particles[:, 0] + u + sd * self.rng_.standard_normal(b.n)   # x_t ~ p(x_t | u_t, x_{t-1})
        x = np.clip(x, 0.0, self.corridor_map.length)
        return ParticleBelief(x[:, None], b.log_weights)

    def _update(self, observation) -> ParticleBelief:
        z = check_observation(observation)
        b = self.belief_
        ll = door_log_likelihood(b.particles[:, 0], z, self.corridor_map, self.detector_model,
                                 smoothing_var=self.bandwidth_m ** 2)
        log_w, _ = normalize_log_weights(b.log_weights + ll)             # w_t = p(z_t | x_t) w_{t-1}
        return self._resample(b.particles, log_w)

    def _resample(self, particles: np.ndarray, log_w: np.ndarray, n_random: int = 0) -> ParticleBelief:
        """Resample when the ESS is low (or when ``n_random`` particles are to be replaced)."""
        w = np.exp(log_w)
        n = particles.shape[0]
        if n_random == 0 and 1.0 / np.sum(w * w) >= self.ess_threshold * n:
            return ParticleBelief(particles, log_w)
        idx = get_resampler(self.resampler)(w, self.rng_, n=n - n_random)
        fresh = self.rng_.uniform(0.0, self.corridor_map.length, size=(n_random, 1))
        return ParticleBelief(np.concatenate([particles[idx], fresh]))

    def estimate(self) -> Estimate:
        self._check_is_reset("estimate")
        b = self.belief_
        x, mass = local_mode_mean(b.particles[:, 0], b.weights, bin_width=0.25, window=0.5)
        cov = b.cov()
        return Estimate(np.array([x]), cov, float(np.sqrt(cov[0, 0])), belief=b,
                        info={"mode_mass": mass, "mean": float(b.mean()[0]),
                              "ess": b.effective_sample_size()})
