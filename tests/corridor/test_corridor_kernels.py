import numpy as np
import pytest
from filterpy import discrete_bayes
from scipy.special import logsumexp

from probrob.corridor import DoorObservation
from probrob.corridor.kernels import (discrete_bayes_update, door_log_likelihood, grid_predict,
                                      local_mode_mean, motion_kernel)


def test_bayes_update_matches_filterpy(rng):
    prior = rng.dirichlet(np.ones(50))
    likelihood = rng.uniform(0.01, 1.0, 50)
    ours = np.exp(discrete_bayes_update(np.log(prior), np.log(likelihood)))
    np.testing.assert_allclose(ours, discrete_bayes.update(likelihood, prior), rtol=1e-12)


def test_bayes_update_survives_underflow():
    ll = np.array([-1e4, -1e4 - 1.0, -2e4])
    out = discrete_bayes_update(np.log(np.full(3, 1 / 3)), ll)
    np.testing.assert_allclose(np.exp(out), [1 / (1 + np.e ** -1), np.e ** -1 / (1 + np.e ** -1), 0.0],
                               atol=1e-12)
    assert logsumexp(out) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bad", [np.zeros(4), np.array([0.0, np.nan, 0.0]), np.zeros((3, 1))])
def test_bayes_update_rejects_bad_likelihood(bad):
    with pytest.raises(ValueError, match="log_likelihood|log_prior"):
        discrete_bayes_update(np.log(np.full(3, 1 / 3)), bad)


def test_motion_kernel_is_the_gaussian_cell_mass():
    offsets, probs = motion_kernel(u=0.3, variance=0.1 ** 2, resolution=0.05)
    assert probs.sum() == pytest.approx(1.0)
    mean = offsets @ probs * 0.05
    var = ((offsets * 0.05 - mean) ** 2) @ probs
    assert mean == pytest.approx(0.3, abs=1e-6)
    assert var == pytest.approx(0.1 ** 2 + 0.05 ** 2 / 12, rel=0.02)   # + quantisation


def test_grid_predict_matches_per_cell_loop(rng):
    n, res = 80, 0.1
    log_b = np.log(rng.dirichlet(np.ones(n)))
    out = grid_predict(log_b, u=0.73, variance=0.04, resolution=res)
    offsets, probs = motion_kernel(0.73, 0.04, res)
    loop = np.zeros(n)
    b = np.exp(log_b)
    for i in range(n):
        for off, p in zip(offsets, probs):
            loop[min(max(i + off, 0), n - 1)] += p * b[i]
    np.testing.assert_allclose(np.exp(out), loop, atol=1e-12)


def _per_cell_loop(b, offsets, probs):
    n = b.size
    loop = np.zeros(n)
    for i in range(n):
        for off, p in zip(offsets, probs):
            loop[min(max(i + off, 0), n - 1)] += p * b[i]
    return loop


@pytest.mark.parametrize("u, variance", [(2.7, 0.5 ** 2), (-3.1, 0.3 ** 2), (6.0, 1e-20)])
def test_grid_predict_folds_moves_past_the_grid_exactly(rng, u, variance):
    """A kernel longer than the grid is cut at n - 1 cells with its tails in the edge
    offsets: the same prediction as the whole kernel (the ends absorb both), up to the
    mass beyond 4 standard deviations that the whole kernel drops and the cut one keeps."""
    n, res = 20, 0.1
    b = rng.dirichlet(np.ones(n))
    offsets, probs = motion_kernel(u, variance, res)
    assert np.abs(offsets).max() > n - 1                      # the whole kernel overhangs
    cut_offsets, cut_probs = motion_kernel(u, variance, res, max_offset=n - 1)
    assert np.abs(cut_offsets).max() <= n - 1 and cut_probs.sum() == pytest.approx(1.0)
    out = np.exp(grid_predict(np.log(b), u, variance, res))
    np.testing.assert_allclose(out, _per_cell_loop(b, offsets, probs), rtol=1e-4, atol=1e-12)


def test_grid_predict_work_is_bounded_by_the_grid():
    """An odometry of 1e9 m on 240 cells of 5 cm: a kernel of at most 2 * 239 + 1 offsets
    (the whole one would be 2e10 cells, about 160 GB), all the mass in the end cell."""
    n, res = 240, 0.05
    offsets, probs = motion_kernel(1e9, (0.1 * 1e9) ** 2, res, max_offset=n - 1)
    assert offsets.size <= 2 * n - 1
    out = np.exp(grid_predict(np.full(n, -np.log(n)), 1e9, (0.1 * 1e9) ** 2, res))
    assert out[-1] > 0.5 and out.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(np.exp(grid_predict(np.full(n, -np.log(n)), -1e9, 1e-4, res)),
                               np.eye(n)[0], atol=1e-12)
    with pytest.raises(ValueError, match="max_offset"):
        motion_kernel(0.1, 0.01, res, max_offset=-1)


def test_grid_predict_matches_filterpy_away_from_walls():
    n, res = 200, 0.05
    prior = np.zeros(n)
    prior[90:110] = 1.0 / 20
    offsets, probs = motion_kernel(u=0.5, variance=0.02 ** 2, resolution=res)
    # filterpy: shift by an integer offset, then convolve with a kernel centred on its middle
    kernel = np.zeros(2 * 10 + 1)
    kernel[offsets - 10 + 10] = probs
    theirs = discrete_bayes.predict(prior, offset=10, kernel=kernel, mode="constant")
    ours = np.exp(grid_predict(np.log(np.where(prior > 0, prior, 1e-300)), 0.5, 0.02 ** 2, res))
    np.testing.assert_allclose(ours, theirs, atol=1e-9)


def test_door_likelihood_matches_per_state_loop(corridor_map, detector_model):
    xs = np.linspace(0, corridor_map.length, 301)
    for z in (DoorObservation(True, 0.1), DoorObservation(True), DoorObservation(False)):
        vec = door_log_likelihood(xs, z, corridor_map, detector_model)
        for x, v in zip(xs, vec):
            rel = [d - x for d in corridor_map.door_centers]
            on = any(abs(r) < corridor_map.door_width / 2 for r in rel)
            pv = detector_model.p_hit if on else detector_model.p_false_alarm
            p = pv if z.door_visible else 1 - pv
            if z.offset is not None:
                sd = detector_model.offset_std_m
                g = sum(np.exp(-0.5 * ((z.offset - r) / sd) ** 2) / (sd * np.sqrt(2 * np.pi)) for r in rel)
                p *= 0.95 * g + 0.05 / corridor_map.door_width
            assert v == pytest.approx(np.log(p), rel=1e-9, abs=1e-9)


def test_door_likelihood_peaks_at_the_doors(corridor_map, detector_model):
    xs = np.linspace(0, corridor_map.length, 2001)
    ll = door_log_likelihood(xs, DoorObservation(True, 0.0), corridor_map, detector_model)
    peaks = xs[ll > ll.max() - 1e-6]
    assert np.min(np.abs(peaks[:, None] - corridor_map.doors[None]), axis=1).max() < 0.02


def test_local_mode_mean_picks_the_heavier_mode():
    x = np.concatenate([np.full(30, 2.0), np.full(70, 8.0)]) + np.linspace(-0.1, 0.1, 100)
    est, mass = local_mode_mean(x, np.full(100, 0.01), bin_width=0.25, window=0.5)
    assert abs(est - 8.0) < 0.1 and mass == pytest.approx(0.7)


def test_soft_door_edge_matches_a_logistic_ramp(corridor_map, detector_model):
    import dataclasses
    from scipy.special import expit

    soft = dataclasses.replace(detector_model, edge_width_m=0.02)
    xs = np.linspace(1.0, 3.0, 201)
    ll = door_log_likelihood(xs, DoorObservation(True), corridor_map, soft)
    for x, v in zip(xs, ll):
        inside = corridor_map.door_width / 2 - min(abs(d - x) for d in corridor_map.door_centers)
        p = soft.p_false_alarm + (soft.p_hit - soft.p_false_alarm) * expit(inside / 0.02)
        assert v == pytest.approx(np.log(p), rel=1e-12)
    # far from an edge the soft model is the hard one
    hard = door_log_likelihood(np.array([2.0, 4.0]), DoorObservation(True), corridor_map, detector_model)
    np.testing.assert_allclose(ll[[100]], hard[[0]], rtol=1e-6)


def test_smoothing_var_is_the_likelihood_averaged_over_a_gaussian_kernel(corridor_map, detector_model):
    z = DoorObservation(True, 0.05)
    x, s = 1.96, 0.02
    e = np.linspace(-6 * s, 6 * s, 4001)
    w = np.exp(-0.5 * (e / s) ** 2)
    w /= w.sum()
    pointwise = np.exp(door_log_likelihood(x + e, z, corridor_map, detector_model))
    smoothed = np.exp(door_log_likelihood(np.array([x]), z, corridor_map, detector_model,
                                          smoothing_var=s ** 2))[0]
    assert smoothed == pytest.approx(w @ pointwise, rel=1e-4)
