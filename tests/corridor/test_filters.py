"""The three corridor filters on episodes drawn from their own models."""

import numpy as np
import pytest

from probrob.core import GaussianBelief, GridBelief
from probrob.corridor import DoorObservation, GridBayesFilter, KalmanFilter, ParticleFilter
from probrob.corridor._inputs import max_displacement
from probrob.corridor.synthetic import simulate_episode


def run(filt, episode, seed=0, prior=None):
    filt.reset(prior, rng=seed).update(episode.observations[0])
    est = [filt.estimate().state[0]]
    for u, z in zip(episode.controls, episode.observations[1:]):
        est.append(filt.step(u, z).state[0])
    return np.abs(np.array(est) - episode.truths)


def make(kind, m, o, d):
    return {"grid": GridBayesFilter(m, o, d),
            "particle": ParticleFilter(m, o, d, n_particles=2000),
            "kalman": KalmanFilter(m, o, d)}[kind]


@pytest.fixture
def episodes(corridor_map, odometry_noise, detector_model):
    return [simulate_episode(corridor_map, odometry_noise, detector_model, n_steps=120, rng=s)
            for s in range(8)]


def test_grid_and_particle_localize_globally_kalman_does_not(corridor_map, odometry_noise,
                                                             detector_model, episodes):
    final = {k: np.array([run(make(k, corridor_map, odometry_noise, detector_model), e)[-1]
                          for e in episodes]) for k in ("grid", "particle", "kalman")}
    assert np.mean(final["grid"] < 0.5) >= 0.85
    assert np.mean(final["particle"] < 0.5) >= 0.85
    assert np.mean(final["kalman"] < 0.5) <= 0.75


def test_kalman_tracks_from_a_known_start(corridor_map, odometry_noise, detector_model, episodes):
    errs = [run(KalmanFilter(corridor_map, odometry_noise, detector_model), e,
                prior=GaussianBelief([e.truths[0]], [[0.05 ** 2]]))[-1] for e in episodes]
    assert np.max(errs) < 0.5


def test_grid_and_particle_agree_on_the_posterior(corridor_map, odometry_noise, detector_model, episodes):
    e = episodes[0]
    grid = GridBayesFilter(corridor_map, odometry_noise, detector_model, resolution=0.02).reset()
    pf = ParticleFilter(corridor_map, odometry_noise, detector_model, n_particles=20000).reset(rng=1)
    for f in (grid, pf):
        f.update(e.observations[0])
        for u, z in zip(e.controls[:30], e.observations[1:31]):
            f.predict(u).update(z)
    # the two posteriors agree as distributions: Kolmogorov distance of their CDFs
    xs = grid.belief_.centers[:, 0]
    grid_cdf = np.cumsum(grid.belief_.p)
    order = np.argsort(pf.belief_.particles[:, 0])
    pf_cdf = np.interp(xs + 0.01, pf.belief_.particles[order, 0], np.cumsum(pf.belief_.weights[order]))
    assert np.max(np.abs(grid_cdf - pf_cdf)) < 0.05


def test_grid_gaussian_prior_is_the_cell_mass(corridor_map, odometry_noise, detector_model):
    g = GridBayesFilter(corridor_map, odometry_noise, detector_model, resolution=0.01)
    b = g.reset(GaussianBelief([7.0], [[0.3 ** 2]])).belief_
    assert isinstance(b, GridBelief)
    assert b.mean()[0] == pytest.approx(7.0, abs=1e-6)
    assert np.sqrt(b.cov()[0, 0]) == pytest.approx(0.3, rel=1e-3)


def test_kalman_state_is_filterpy_state(corridor_map, odometry_noise, detector_model):
    k = KalmanFilter(corridor_map, odometry_noise, detector_model).reset()
    k.predict(np.array([0.25])).update(DoorObservation(True, 0.1))
    np.testing.assert_allclose(k.belief_.mean(), k.kf_.x.reshape(-1))
    np.testing.assert_allclose(k.belief_.cov(), k.kf_.P)


@pytest.mark.parametrize("kind", ["grid", "particle", "kalman"])
@pytest.mark.parametrize("bad_control", [np.array([np.nan]), np.zeros(2), "forward"])
def test_bad_control_raises_and_leaves_the_belief(kind, bad_control, corridor_map, odometry_noise,
                                                  detector_model):
    f = make(kind, corridor_map, odometry_noise, detector_model).reset(rng=0)
    before = f.belief_
    with pytest.raises(ValueError, match="control"):
        f.predict(bad_control)
    assert f.belief_ is before


@pytest.mark.parametrize("kind", ["grid", "particle", "kalman"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_absurd_odometry_is_refused_with_the_limit(kind, sign, corridor_map, odometry_noise,
                                                   detector_model):
    """A reading longer than the corridor plus 6 sigma of a full-length move's noise is no
    move of this model: ValueError naming the control and the limit, before anything
    changes (the grid's motion kernel would otherwise be as long as the reading: 1e9 m is
    2e10 cells). A full-length move is still a move."""
    limit = 20.0 + 6.0 * np.sqrt(odometry_noise.variance(20.0))          # 20 + 6 * 2.0002 m
    assert max_displacement(corridor_map, odometry_noise) == pytest.approx(limit)
    f = make(kind, corridor_map, odometry_noise, detector_model).reset(rng=0)
    for u in (1e9, 1e6, 1.001 * limit):
        before, rng_state = f.belief_, f.rng_.bit_generator.state
        with pytest.raises(ValueError, match=r"control: .*at most 32\.001\d* m"):
            f.predict(np.array([sign * u]))
        assert f.belief_ is before and f.rng_.bit_generator.state == rng_state
        assert f.n_predicts_ == 0
    e = f.predict(np.array([sign * 0.999 * limit])).estimate()
    if kind == "kalman":                                                # a Gaussian: unbounded
        assert e.state[0] == pytest.approx(10.0 + sign * 0.999 * limit)
    else:                                                               # piled at the end
        assert e.state[0] == pytest.approx(20.0 if sign > 0 else 0.0, abs=0.05)


@pytest.mark.parametrize("kind", ["grid", "particle", "kalman"])
def test_bad_observation_raises(kind, corridor_map, odometry_noise, detector_model):
    f = make(kind, corridor_map, odometry_noise, detector_model).reset(rng=0)
    before = f.belief_
    with pytest.raises(ValueError, match="observation"):
        f.update(np.array([1.0, 0.2]))
    assert f.belief_ is before
    with pytest.raises(ValueError, match="offset"):
        DoorObservation(True, float("nan"))
