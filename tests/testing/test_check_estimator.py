"""Tests of probrob.testing.check_estimator: correct toys pass, each broken rule is caught.

Two small correct estimators live here: a 1-D random-walk Kalman filter (deterministic)
and a 1-D bootstrap particle filter (stochastic), both on the model
x_t = x_{t-1} + u_t + noise, z_t = x_t + noise. Each broken variant below derives from one
of them and breaks one rule of the Estimator contract; the matching check must reject it.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np
import pytest

from probrob.core import Estimate, Estimator, GaussianBelief, ParticleBelief
from probrob.testing import ALL_CHECKS, CheckEpisode, check_estimator, parametrize_with_checks
from probrob.testing import checks as checks_module
from probrob.testing._compare import equal_values



def as_scalar_vector(value, name):
    """``value`` as a finite float array of shape (1,), else ``ValueError`` naming ``name``."""
    try:
        v = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name}: expected a finite number or shape (1,) array, got {value!r}") from err
    if v.shape != (1,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected a finite number or shape (1,) array, got {value!r}")
    return v


class KalmanRandomWalk1D(Estimator):
    """x' = x + u + N(0, motion_var);  z = x + N(0, measurement_var)."""

    state_dim = 1
    _probrob_tags = {"deterministic": True}

    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        self.motion_var = motion_var
        self.measurement_var = measurement_var
        self.prior_mean = prior_mean
        self.prior_var = prior_var

    def _reset(self, prior, rng):
        if prior is None:
            return GaussianBelief(np.array([self.prior_mean]), np.array([[self.prior_var]]))
        if not isinstance(prior, GaussianBelief) or prior.dim != 1:
            raise ValueError(f"prior: expected a 1-D GaussianBelief or None, got {prior!r}")
        return prior

    def _predict(self, control):
        u = as_scalar_vector(control, "control")
        b = self.belief_
        return GaussianBelief(b.mean_ + u, b.cov_ + self.motion_var)      # mu + u, P + Q

    def _update(self, observation):
        z = as_scalar_vector(observation, "observation")
        b = self.belief_
        gain = b.cov_ / (b.cov_ + self.measurement_var)                   # K = P / (P + R)
        return GaussianBelief(b.mean_ + gain[0] * (z - b.mean_), (1 - gain) * b.cov_)

    def estimate(self):
        self._check_is_reset("estimate")
        b = self.belief_
        return Estimate(state=b.mean(), cov=b.cov(), spread=b.spread(), belief=b)


def low_variance_indices(weights, rng):
    """Thrun's low-variance sampler (kept local: the toy tests only the check suite)."""
    n = weights.size
    positions = (rng.random() + np.arange(n)) / n
    idx = np.searchsorted(np.cumsum(weights), positions, side="right")
    return np.minimum(idx, n - 1)


class ParticleRandomWalk1D(Estimator):
    """The same model as :class:`KalmanRandomWalk1D`, as a bootstrap particle filter."""

    state_dim = 1

    def __init__(self, n_particles=64, motion_std=0.2, measurement_std=0.5, prior_mean=0.0,
                 prior_std=1.0):
        self.n_particles = n_particles
        self.motion_std = motion_std
        self.measurement_std = measurement_std
        self.prior_mean = prior_mean
        self.prior_std = prior_std

    def _reset(self, prior, rng):
        if prior is None:
            return ParticleBelief(rng.normal(self.prior_mean, self.prior_std, (self.n_particles, 1)))
        if not isinstance(prior, ParticleBelief) or prior.dim != 1:
            raise ValueError(f"prior: expected a 1-D ParticleBelief or None, got {prior!r}")
        return prior

    def _motion_noise(self, n):
        return self.rng_.normal(0.0, self.motion_std, (n, 1))

    def _predict(self, control):
        u = as_scalar_vector(control, "control")
        b = self.belief_
        moved = b.particles + u + self._motion_noise(b.n)                  # x' ~ p(x' | u, x)
        return ParticleBelief(moved, b.log_weights)

    def _update(self, observation):
        z = as_scalar_vector(observation, "observation")
        b = self.belief_
        log_lik = -0.5 * ((b.particles[:, 0] - z[0]) / self.measurement_std) ** 2
        post = ParticleBelief(b.particles, b.log_weights + log_lik)        # w' = w p(z | x)
        if post.effective_sample_size() < 0.5 * post.n:
            idx = low_variance_indices(post.weights, self.rng_)
            post = ParticleBelief(post.particles[idx])
        return post

    def estimate(self):
        self._check_is_reset("estimate")
        b = self.belief_
        return Estimate(state=b.mean(), cov=b.cov(), spread=b.spread(), belief=b)


def random_walk_episode(prior=None):
    """Ten steps with gaps in the measurements, and bad inputs of three kinds."""
    controls = [np.array([0.3 + 0.01 * t]) for t in range(10)]
    zs = [0.4, 0.6, None, 1.3, 1.6, None, None, 2.5, 2.9, None]
    observations = [None if z is None else np.array([z]) for z in zs]
    return CheckEpisode(
        controls=controls, observations=observations, prior=prior,
        bad_controls=[np.array([np.nan]), np.array([1.0, 2.0]), "forward", None],
        bad_observations=[np.array([np.inf]), np.zeros(3), "door"],
    )


KALMAN_EPISODE = random_walk_episode(prior=GaussianBelief(np.array([0.1]), np.array([[2.0]])))
PARTICLE_EPISODE = random_walk_episode()


# -- the correct toys pass --------------------------------------------------------------------
@parametrize_with_checks([(KalmanRandomWalk1D(), KALMAN_EPISODE),
                          (ParticleRandomWalk1D(n_particles=32), PARTICLE_EPISODE)])
def test_toys_pass_every_check(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator, episode", [
    (KalmanRandomWalk1D(), KALMAN_EPISODE),
    (KalmanRandomWalk1D(motion_var=0.1, prior_var=3.0), random_walk_episode()),
    (ParticleRandomWalk1D(), PARTICLE_EPISODE),
])
def test_check_estimator_runs_clean(estimator, episode):
    assert check_estimator(estimator, episode) is None


def test_toy_filters_agree():
    """The toys are real filters: with many particles the PF tracks the Kalman mean."""
    kf = KalmanRandomWalk1D(motion_var=0.04, measurement_var=0.25, prior_var=1.0)
    pf = ParticleRandomWalk1D(n_particles=20000, motion_std=0.2, measurement_std=0.5)
    kf.reset(rng=0)
    pf.reset(rng=0)
    for u, z in zip(PARTICLE_EPISODE.controls, PARTICLE_EPISODE.observations):
        a, b = kf.step(u, z), pf.step(u, z)
        np.testing.assert_allclose(b.state, a.state, atol=0.05)
        np.testing.assert_allclose(b.spread, a.spread, atol=0.05)


# -- the broken variants ----------------------------------------------------------------------
class InitConvertsArg(KalmanRandomWalk1D):
    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        super().__init__(motion_var, measurement_var, np.atleast_1d(prior_mean), prior_var)

    def _reset(self, prior, rng):
        return GaussianBelief(self.prior_mean, np.array([[self.prior_var]]))


class InitScalesArg(KalmanRandomWalk1D):
    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        super().__init__(motion_var, measurement_var ** 0.5 * 2, prior_mean, prior_var)


class InitRenamesArg(KalmanRandomWalk1D):
    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        super().__init__(motion_var, measurement_var, prior_mean, prior_var)
        self.noise = self.__dict__.pop("measurement_var")

    @property
    def _r(self):
        return self.noise


class InitSetsBelief(KalmanRandomWalk1D):
    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        super().__init__(motion_var, measurement_var, prior_mean, prior_var)
        self.gain_ = motion_var / (motion_var + measurement_var)


class InitSetsPublicAttribute(KalmanRandomWalk1D):
    def __init__(self, motion_var=0.04, measurement_var=0.25, prior_mean=0.0, prior_var=1.0):
        super().__init__(motion_var, measurement_var, prior_mean, prior_var)
        self.measurement_std = measurement_var ** 0.5


class InitDrawsGlobal(ParticleRandomWalk1D):
    def __init__(self, n_particles=64, motion_std=0.2, measurement_std=0.5, prior_mean=0.0,
                 prior_std=1.0):
        super().__init__(n_particles, motion_std, measurement_std, prior_mean, prior_std)
        self._jitter = np.random.normal(0.0, 1e-9)


class InitMakesGenerator(ParticleRandomWalk1D):
    def __init__(self, n_particles=64, motion_std=0.2, measurement_std=0.5, prior_mean=0.0,
                 prior_std=1.0):
        super().__init__(n_particles, motion_std, measurement_std, prior_mean, prior_std)
        self._rng = np.random.default_rng(0)


class AutoResets(KalmanRandomWalk1D):
    def predict(self, control):
        if not hasattr(self, "belief_"):
            self.reset()
        return super().predict(control)

    def update(self, observation):
        if not hasattr(self, "belief_"):
            self.reset()
        return super().update(observation)


class PredictReturnsNone(KalmanRandomWalk1D):
    def predict(self, control):
        super().predict(control)


class ResetReturnsNone(ParticleRandomWalk1D):
    def reset(self, prior=None, *, rng=None):
        super().reset(prior, rng=rng)


class EstimateStacksMeanAndVar(KalmanRandomWalk1D):
    def estimate(self):
        b = self.belief_
        return Estimate(state=np.r_[b.mean(), b.cov()[0]], belief=b)


class EstimateReturnsArray(KalmanRandomWalk1D):
    def estimate(self):
        return self.belief_.mean()


class EstimateDrawsSample(ParticleRandomWalk1D):
    def estimate(self):
        b = self.belief_
        pick = self.rng_.choice(b.n, p=b.weights)                     # a "representative"
        return Estimate(state=b.particles[pick], belief=b)


class EstimateResamples(ParticleRandomWalk1D):
    def estimate(self):
        b = self.belief_
        self.belief_ = ParticleBelief(b.particles[low_variance_indices(b.weights, self.rng_)])
        return super().estimate()


class UpdateNoneInflates(KalmanRandomWalk1D):
    def update(self, observation):
        if observation is None:                       # "no measurement: lose confidence"
            self._check_is_reset("update")
            b = self.belief_
            self.belief_ = GaussianBelief(b.mean_, b.cov_ * 1.5)
            return self
        return super().update(observation)


@dataclass(eq=False)
class MutableGaussian:
    """A home-made belief with writable arrays (what the core beliefs forbid)."""

    mean_: np.ndarray
    var: float

    dim = 1

    def mean(self):
        return self.mean_

    def cov(self):
        return np.array([[self.var]])

    def spread(self):
        return float(np.sqrt(self.var))

    def log_prob(self, state):
        d = float(np.asarray(state).reshape(-1)[0] - self.mean_[0])
        return -0.5 * (d * d / self.var + np.log(2 * np.pi * self.var))

    def is_normalized(self, atol=1e-9):
        return self.var > 0


class PredictSubtractsNoise(KalmanRandomWalk1D):
    """Its own belief type, which does not refuse a negative variance."""

    def _predict(self, control):
        u = as_scalar_vector(control, "control")
        b = self.belief_
        return MutableGaussian(b.mean() + u, float(b.cov()[0, 0]) - 5 * self.motion_var)  # sign

    def _update(self, observation):
        z = as_scalar_vector(observation, "observation")
        b = self.belief_
        k = b.cov()[0, 0] / (b.cov()[0, 0] + self.measurement_var)
        return MutableGaussian(b.mean() + k * (z - b.mean()), (1 - k) * b.cov()[0, 0])


class MutableKalman(KalmanRandomWalk1D):
    """The Kalman toy on :class:`MutableGaussian` beliefs (a new one per step): the base of
    the variants below, which each break one rule with the writable arrays."""

    def _reset(self, prior, rng):
        return MutableGaussian(np.array([self.prior_mean]), self.prior_var)

    def _predict(self, control):
        u = as_scalar_vector(control, "control")
        b = self.belief_
        return MutableGaussian(b.mean_ + u, b.var + self.motion_var)

    def _update(self, observation):
        z = as_scalar_vector(observation, "observation")
        b = self.belief_
        k = b.var / (b.var + self.measurement_var)
        return MutableGaussian(b.mean_ + k * (z - b.mean_), (1 - k) * b.var)


class PredictMutatesBelief(MutableKalman):
    def _predict(self, control):
        u = as_scalar_vector(control, "control")
        b = self.belief_
        b.mean_ += u                                    # in place: earlier estimates change
        b.var += self.motion_var
        return b


class EstimateRoundsInPlace(MutableKalman):
    """Rounds its belief's mean in place on the first estimate(): later calls change
    nothing more, so a snapshot taken after one estimate() would not see it."""

    def estimate(self):
        b = self.belief_
        np.round(b.mean_, 2, out=b.mean_)               # "display precision", in the belief
        return Estimate(state=b.mean(), cov=b.cov(), spread=b.spread(), belief=b)


class GlobalRandomNoise(ParticleRandomWalk1D):
    def _motion_noise(self, n):
        return np.random.normal(0.0, self.motion_std, (n, 1))


class UnseededGenerator(ParticleRandomWalk1D):
    def _motion_noise(self, n):
        return np.random.default_rng().normal(0.0, self.motion_std, (n, 1))


class IgnoresSeed(ParticleRandomWalk1D):
    def reset(self, prior=None, *, rng=None):
        return super().reset(prior, rng=0)


class WarmStartsReset(ParticleRandomWalk1D):
    def _reset(self, prior, rng):
        if prior is None and hasattr(self, "belief_"):
            return self.belief_                        # "keep what we learnt"
        return super()._reset(prior, rng)


class SharesClassGenerator(ParticleRandomWalk1D):
    def _reset(self, prior, rng):
        type(self)._shared_rng = np.random.default_rng(rng.integers(2**32))
        return super()._reset(prior, rng)

    def _motion_noise(self, n):
        return type(self)._shared_rng.normal(0.0, self.motion_std, (n, 1))


class ClipsObservationInPlace(KalmanRandomWalk1D):
    def _update(self, observation):
        z = np.asarray(observation)
        np.clip(z, -1.0, 1.0, out=z)                    # "sensor range", in the caller's array
        return super()._update(z)


class InflatesBeforeValidating(KalmanRandomWalk1D):
    def _predict(self, control):
        b = self.belief_
        self.belief_ = GaussianBelief(b.mean_, b.cov_ + self.motion_var)   # half done ...
        u = as_scalar_vector(control, "control")                             # ... then checked
        return GaussianBelief(self.belief_.mean_ + u, self.belief_.cov_)


class TypeErrorOnBadObservation(KalmanRandomWalk1D):
    def _update(self, observation):
        if np.size(observation) != 1:
            raise TypeError("observation must be a scalar")   # should be ValueError
        return super()._update(observation)


class UsesFirstElementOfObservation(KalmanRandomWalk1D):
    def _update(self, observation):
        return super()._update(np.asarray(observation).reshape(-1)[:1])  # shape (3,) passes


class RefusesInfButNotNaN(MutableKalman):
    """Its own belief type (no finiteness check of its own); checks the observation's shape
    and for inf, as the episode's bad inputs ask, and lets a NaN through: x + K (NaN - x)
    is NaN, the belief is lost silently."""

    def _update(self, observation):
        z = np.asarray(observation, dtype=np.float64).reshape(-1)
        if z.shape != (1,) or np.isinf(z).any():
            raise ValueError(f"observation: expected a finite number, got {observation!r}")
        b = self.belief_
        k = b.var / (b.var + self.measurement_var)
        return MutableGaussian(b.mean() + k * (z - b.mean()), (1 - k) * b.var)


class BeliefOfWrongDimension(KalmanRandomWalk1D):
    def estimate(self):
        b = self.belief_
        joint = GaussianBelief(np.r_[b.mean_, 0.0], np.diag([b.cov_[0, 0], 1.0]))  # (x, v)
        return Estimate(state=b.mean(), cov=b.cov(), spread=b.spread(), belief=joint)


BROKEN = [
    (InitConvertsArg, "check_init_stores_params"),
    (InitScalesArg, "check_init_stores_params"),
    (InitRenamesArg, "check_init_stores_params"),
    (InitSetsBelief, "check_init_sets_no_state"),
    (InitSetsPublicAttribute, "check_init_sets_no_state"),
    (InitDrawsGlobal, "check_init_draws_no_random_numbers"),
    (InitMakesGenerator, "check_init_draws_no_random_numbers"),
    (AutoResets, "check_not_reset_error"),
    (PredictReturnsNone, "check_methods_return_self"),
    (ResetReturnsNone, "check_methods_return_self"),
    (EstimateStacksMeanAndVar, "check_step_returns_estimate"),
    (EstimateReturnsArray, "check_step_returns_estimate"),
    (EstimateDrawsSample, "check_estimate_no_side_effects"),
    (EstimateResamples, "check_estimate_no_side_effects"),
    (EstimateRoundsInPlace, "check_estimate_no_side_effects"),
    (UpdateNoneInflates, "check_update_none"),
    (PredictSubtractsNoise, "check_belief_normalized"),
    (PredictMutatesBelief, "check_belief_not_mutated"),
    (GlobalRandomNoise, "check_no_global_random_state"),
    (GlobalRandomNoise, "check_same_seed_same_run"),
    (UnseededGenerator, "check_same_seed_same_run"),
    (IgnoresSeed, "check_different_seeds_differ"),
    (WarmStartsReset, "check_reset_starts_over"),
    (SharesClassGenerator, "check_deepcopy_mid_run"),
    (ClipsObservationInPlace, "check_inputs_not_mutated"),
    (InflatesBeforeValidating, "check_bad_controls"),
    (TypeErrorOnBadObservation, "check_bad_observations"),
    (UsesFirstElementOfObservation, "check_bad_observations"),
    (RefusesInfButNotNaN, "check_nonfinite_observations"),
    (BeliefOfWrongDimension, "check_log_prob"),
]


def _episode_for(cls):
    return random_walk_episode() if issubclass(cls, ParticleRandomWalk1D) else random_walk_episode(
        prior=None)


@pytest.mark.parametrize("broken_class, check_name", BROKEN,
                         ids=[f"{c.__name__}-{n}" for c, n in BROKEN])
def test_broken_variant_is_rejected(broken_class, check_name):
    check = getattr(checks_module, check_name)
    with pytest.raises(AssertionError) as info:
        check(broken_class(), _episode_for(broken_class))
    message = str(info.value)
    assert type(info.value) is AssertionError
    assert "good inputs" not in message, f"rejected for a crash, not for its rule: {message}"
    assert broken_class.__name__ in message, message


@pytest.mark.parametrize("check_name", sorted({n for _, n in BROKEN}))
def test_matching_check_passes_on_the_correct_toys(check_name):
    """So a rejection above is the broken rule's doing, not a check that always fails."""
    check = getattr(checks_module, check_name)
    if check_name != "check_different_seeds_differ":   # not run on deterministic ones
        check(KalmanRandomWalk1D(), _episode_for(KalmanRandomWalk1D))
    check(ParticleRandomWalk1D(), _episode_for(ParticleRandomWalk1D))


def test_every_check_has_a_broken_variant():
    assert {n for _, n in BROKEN} == {c.__name__ for c in ALL_CHECKS}


def test_check_estimator_lists_every_failure():
    with pytest.raises(AssertionError) as info:
        check_estimator(GlobalRandomNoise(), PARTICLE_EPISODE)
    message = str(info.value)
    failed = [line[2:].split(":")[0] for line in message.splitlines()[1:] if line.startswith("- ")]
    assert message.startswith(f"GlobalRandomNoise failed {len(failed)} check(s):")
    assert {"check_no_global_random_state", "check_same_seed_same_run"} <= set(failed)
    assert "check_update_none" not in failed


def test_nan_is_probed_without_listed_bad_observations():
    """The NaN probes come from the sample observations, not from the episode's list: an
    estimator that takes NaN fails with an episode that lists no bad input at all."""
    bare = CheckEpisode(KALMAN_EPISODE.controls, KALMAN_EPISODE.observations)
    assert check_estimator(KalmanRandomWalk1D(), bare) is None
    with pytest.raises(AssertionError) as info:
        check_estimator(RefusesInfButNotNaN(), bare)
    assert "check_nonfinite_observations: RefusesInfButNotNaN.update() accepted a nan in " \
           "observation" in str(info.value)
    # the episode's own bad inputs (an inf among them) do not catch it
    checks_module.check_bad_observations(RefusesInfButNotNaN(), KALMAN_EPISODE)


def test_side_effects_are_seen_before_the_first_estimate():
    """The old procedure (a run of step() calls, then the snapshot) misses the rounding:
    it happened at the run's first estimate() and repeats as a no-op."""
    est = EstimateRoundsInPlace().reset(rng=0)
    for t in range(KALMAN_EPISODE.n_steps // 2 + 1):
        est.step(KALMAN_EPISODE.controls[t], KALMAN_EPISODE.observations[t])
    before = copy.deepcopy(est.belief_)
    est.estimate()
    assert equal_values(est.belief_, before)                    # unseen after a run
    with pytest.raises(AssertionError, match="changed belief_"):
        checks_module.check_estimate_no_side_effects(EstimateRoundsInPlace(), KALMAN_EPISODE)


@dataclass(frozen=True, eq=False)
class _View:
    image: np.ndarray
    depth: np.ndarray
    exposure: float
    label: str = "robot"


@dataclass(frozen=True)
class _CheckedReading:
    value: float

    def __post_init__(self):
        if not np.isfinite(self.value):
            raise ValueError("value: expected a finite number")


def test_probes_cover_the_numeric_fields_of_nested_observations():
    from probrob.testing.probes import nonfinite_probes

    obs = (_View(np.zeros((2, 3)), np.ones((2, 3)), 0.5), np.arange(4), _CheckedReading(1.0))
    probes = nonfinite_probes([None, obs])
    assert [(p.where, str(p.value)) for p in probes] == [
        ("observation[0].image", "nan"), ("observation[0].image", "inf"),
        ("observation[0].depth", "nan"), ("observation[0].depth", "inf"),
        ("observation[0].exposure", "nan"), ("observation[0].exposure", "inf")]
    bad = probes[2].observation                                  # a NaN in the middle of depth
    assert isinstance(bad, tuple) and isinstance(bad[0], _View) and bad[0].label == "robot"
    assert np.isnan(bad[0].depth).sum() == 1 and np.isnan(bad[0].depth[1, 0])
    assert bad[0].image is obs[0].image and bad[1] is obs[1]     # the rest as it was
    assert not np.isnan(obs[0].depth).any()                      # the sample untouched
    allowed = nonfinite_probes([obs], allow_nonfinite=("depth",))
    assert {p.where for p in allowed} == {"observation[0].image", "observation[0].exposure"}


# -- generation, ids and tags ---------------------------------------------------------------
def test_generate_only_yields_named_partials():
    pairs = list(check_estimator(ParticleRandomWalk1D(), PARTICLE_EPISODE, generate_only=True))
    names = [check.func.__name__ for _, check in pairs]
    assert names == [c.__name__ for c in ALL_CHECKS]
    est, check = pairs[0]
    assert isinstance(check, functools.partial) and isinstance(est, ParticleRandomWalk1D)


def test_deterministic_tag_skips_seed_difference():
    names = [c.func.__name__ for _, c in
             check_estimator(KalmanRandomWalk1D(), KALMAN_EPISODE, generate_only=True)]
    assert "check_different_seeds_differ" not in names
    assert "check_same_seed_same_run" in names


def test_bad_input_checks_only_with_bad_inputs():
    episode = CheckEpisode(KALMAN_EPISODE.controls, KALMAN_EPISODE.observations)
    names = [c.func.__name__ for _, c in
             check_estimator(KalmanRandomWalk1D(), episode, generate_only=True)]
    assert "check_bad_controls" not in names and "check_bad_observations" not in names


class KnownFailure(IgnoresSeed):
    _probrob_tags = {"xfail_checks": {"check_different_seeds_differ": "seeded by design"}}


def test_xfail_checks_tag():
    assert check_estimator(KnownFailure(), PARTICLE_EPISODE) is None
    mark = parametrize_with_checks([(KnownFailure(), PARTICLE_EPISODE)])
    params = {p.id: p for p in mark.args[1]}
    marks = params["KnownFailure-check_different_seeds_differ"].marks
    assert [m.name for m in marks] == ["xfail"]
    assert not params["KnownFailure-check_update_none"].marks


def test_parametrize_ids_are_readable():
    mark = parametrize_with_checks([(KalmanRandomWalk1D(), KALMAN_EPISODE)])
    assert mark.args[0] == "estimator, check"
    ids = [p.id for p in mark.args[1]]
    assert "KalmanRandomWalk1D-check_update_none" in ids
    assert len(ids) == len(set(ids))


def test_check_episode_validates():
    with pytest.raises(ValueError, match="observations"):
        CheckEpisode(controls=[1.0, 2.0], observations=[1.0])
    with pytest.raises(ValueError, match="observations"):
        CheckEpisode(controls=[1.0, 2.0], observations=[None, None])
    with pytest.raises(ValueError, match="controls"):
        CheckEpisode(controls=[1.0], observations=[1.0])
    ep = CheckEpisode(controls=[1.0, 2.0], observations=[None, 3.0], bad_controls=[np.nan])
    assert ep.controls == (1.0, 2.0) and ep.first_observation == 3.0 and ep.n_steps == 2
    with pytest.raises(ValueError, match="episode"):
        check_estimator(KalmanRandomWalk1D(), {"controls": []})


def test_checks_leave_the_template_alone():
    est = ParticleRandomWalk1D()
    before = copy.deepcopy(vars(est))
    check_estimator(est, PARTICLE_EPISODE)
    assert equal_values(vars(est), before) and not hasattr(est, "belief_")


def test_equal_values():
    a = {"x": np.array([1.0, np.nan]), "t": (1, [2.0, "s"])}
    assert equal_values(a, copy.deepcopy(a))
    b = copy.deepcopy(a)
    b["x"][0] = 1.0 + 1e-15
    assert not equal_values(a, b)
    assert not equal_values(np.array([1.0]), np.array([1.0], dtype=np.float32))
    assert not equal_values(np.array([1, 2]), np.array([[1, 2]]))
    g = np.random.default_rng(3)
    h = copy.deepcopy(g)
    assert equal_values(g, h)
    g.random()
    assert not equal_values(g, h)
