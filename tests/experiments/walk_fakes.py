"""A 1-D random walk with three small filters, standing in for a real scenario in runner tests.

The walk: x_0 ~ N(0, 1); x_t = x_{t-1} + u_t + N(0, motion_std^2) with u_t = 0.5 sin(t);
z_t = x_t + N(0, obs_std^2), missing (None) every fourth step.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from probrob.core import Estimate, Estimator, GaussianBelief, GridBelief, ParticleBelief
from probrob.experiments.options import StepsProfile
from probrob.experiments.registry import ScenarioSpec
from probrob.experiments.scenarios import position_error, position_metrics

MOTION_STD = 0.3
OBS_STD = 0.5


class RandomWalkScenario:
    name = "walk"

    def __init__(self, n_steps: int = 25, motion_std: float = MOTION_STD, obs_std: float = OBS_STD):
        self.n_steps = n_steps
        self.motion_std = motion_std
        self.obs_std = obs_std
        self.world_path = None
        self.closed = False

    def reset(self, seed=None):
        self._rng = np.random.default_rng(seed)
        self._t = 0
        self._x = float(self._rng.normal(0.0, 1.0))
        return self._observe(), {"truth": np.array([self._x])}

    def _observe(self):
        z = self._x + float(self._rng.normal(0.0, self.obs_std))
        return None if self._t % 4 == 3 else z

    def step(self):
        self._t += 1
        u = 0.5 * np.sin(self._t)
        self._x += u + float(self._rng.normal(0.0, self.motion_std))
        return u, self._observe(), {"truth": np.array([self._x])}

    def close(self):
        self.closed = True


class WalkKalman(Estimator):
    def __init__(self, motion_std: float = MOTION_STD, obs_std: float = OBS_STD):
        self.motion_std = motion_std
        self.obs_std = obs_std

    def _reset(self, prior, rng):
        return GaussianBelief(np.zeros(1), np.eye(1))

    def _predict(self, control):
        b = self.belief_
        return GaussianBelief(b.mean_ + control, b.cov_ + self.motion_std ** 2)

    def _update(self, z):
        b = self.belief_
        k = b.cov_[0, 0] / (b.cov_[0, 0] + self.obs_std ** 2)
        return GaussianBelief(b.mean_ + k * (z - b.mean_), (1 - k) * b.cov_)

    def estimate(self):
        b = self.belief_
        return Estimate(b.mean(), b.cov(), b.spread(), b)


class WalkParticles(Estimator):
    def __init__(self, n_particles: int = 200, motion_std: float = MOTION_STD, obs_std: float = OBS_STD):
        self.n_particles = n_particles
        self.motion_std = motion_std
        self.obs_std = obs_std

    def _reset(self, prior, rng):
        return ParticleBelief(rng.normal(0.0, 1.0, size=(self.n_particles, 1)))

    def _predict(self, control):
        x = self.belief_.particles + control + self.rng_.normal(0.0, self.motion_std, size=self.belief_.particles.shape)
        return ParticleBelief(x, self.belief_.log_weights)

    def _update(self, z):
        b = self.belief_
        lw = b.log_weights - 0.5 * ((z - b.particles[:, 0]) / self.obs_std) ** 2
        lw = lw - logsumexp(lw)
        positions = (self.rng_.random() + np.arange(b.n)) / b.n          # systematic resampling
        idx = np.minimum(np.searchsorted(np.cumsum(np.exp(lw)), positions), b.n - 1)
        return ParticleBelief(b.particles[idx])

    def estimate(self):
        b = self.belief_
        return Estimate(b.mean(), b.cov(), b.spread(), b)


class WalkGrid(Estimator):
    def __init__(self, lo: float = -12.0, hi: float = 12.0, resolution: float = 0.1,
                 motion_std: float = MOTION_STD, obs_std: float = OBS_STD):
        self.lo, self.hi, self.resolution = lo, hi, resolution
        self.motion_std = motion_std
        self.obs_std = obs_std

    def _centers(self):
        return np.arange(self.lo, self.hi + 1e-9, self.resolution)

    def _reset(self, prior, rng):
        c = self._centers()
        return GridBelief(-0.5 * c ** 2, c, cell_volume=self.resolution)

    def _predict(self, control):
        c = self._centers()
        log_t = -0.5 * ((c[:, None] - c[None, :] - control) / self.motion_std) ** 2
        log_t -= logsumexp(log_t, axis=0, keepdims=True)
        return GridBelief(logsumexp(log_t + self.belief_.log_p[None, :], axis=1), c, self.resolution)

    def _update(self, z):
        c = self._centers()
        return GridBelief(self.belief_.log_p - 0.5 * ((z - c) / self.obs_std) ** 2, c, self.resolution)

    def estimate(self):
        b = self.belief_
        return Estimate(b.mean(), b.cov(), b.spread(), b)


#: The walk's runs: 25 steps, or 12.
WALK_PROFILES = {"full": StepsProfile(n_steps=25), "fast": StepsProfile(n_steps=12)}


def make_walk(world, options, profile):
    return RandomWalkScenario(n_steps=profile.n_steps)


def walk_kalman(scenario):
    return WalkKalman(scenario.motion_std, scenario.obs_std)


def walk_particles(scenario):
    return WalkParticles(200, scenario.motion_std, scenario.obs_std)


def walk_grid(scenario):
    return WalkGrid(motion_std=scenario.motion_std, obs_std=scenario.obs_std)


def describe_walk(scenario):
    return {"x_range": [-4.0, 4.0]}


WALK = ScenarioSpec(
    name="walk", description="1-D random walk (test fake)", make_scenario=make_walk,
    estimators={"kalman": walk_kalman, "particle": walk_particles, "grid": walk_grid},
    default_estimators=("kalman", "particle", "grid"), metrics=position_metrics,
    default_world="none", default_runs=3, error=position_error, error_label="position error (m)",
    describe=describe_walk, profiles=WALK_PROFILES,
)
