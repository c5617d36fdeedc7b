"""Properties of the resamplers, the beliefs and the SE(3) helpers, over generated inputs.

Each property is what a wrong implementation breaks: counts that do not sum to N, an index
out of range or onto a zero-weight particle, a systematic count outside floor/ceil of N w_i
(Thrun, Burgard, Fox, *Probabilistic Robotics*, Table 4.4), a belief that is not normalised
or whose moments differ from numpy's weighted ones, a transform that is not rigid, a
log/exp pair that is not inverse (Barfoot, *State Estimation for Robotics*, sec. 7.1).
Hypothesis runs derandomized (a fixed stream of examples), so CI sees the same cases.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.stats import multivariate_normal

from probrob.core.beliefs import GaussianBelief, GridBelief, ParticleBelief
from probrob.core.resampling import Resampler, check_weights
from probrob.core.se3 import (adjoint, compose, exp_se3, invert, is_rigid, log_se3, pose_to_vector,
                              transform_points, vector_to_pose)
from probrob.geometry.frames import offset_at_magnitude, offset_pose, perturb_pose

PROPERTY = settings(derandomize=True, max_examples=60, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
weights = hnp.arrays(np.float64, st.integers(1, 40),
                     elements=st.one_of(st.just(0.0), st.floats(1e-12, 1e6))).filter(
    lambda w: w.sum() > 0)
seeds = st.integers(0, 2**32 - 1)
draws = st.integers(1, 200)


def _counts(indices: np.ndarray, n_weights: int) -> np.ndarray:
    return np.bincount(indices, minlength=n_weights)


# -- resamplers -------------------------------------------------------------------------------
@pytest.mark.parametrize("resampler", list(Resampler))
@PROPERTY
@given(w=weights, n=draws, seed=seeds)
def test_resampled_indices_are_in_range_on_positive_weights_and_sum_to_n(resampler, w, n, seed):
    idx = resampler(w, seed, n=n)
    assert idx.shape == (n,) and np.issubdtype(idx.dtype, np.integer)
    assert idx.min() >= 0 and idx.max() < w.size
    assert np.all(w[idx] > 0)                                   # never a zero-weight particle
    assert _counts(idx, w.size).sum() == n
    np.testing.assert_array_equal(resampler(w, seed, n=n), idx)  # same seed, same draw


@PROPERTY
@given(w=weights, n=draws, seed=seeds)
def test_systematic_counts_are_floor_or_ceil_of_n_w(w, n, seed):
    """Low variance: one offset, equally spaced pointers, so count_i in {floor, ceil}(n w_i)."""
    idx = Resampler.SYSTEMATIC(w, seed, n=n)
    expected = n * check_weights(w)
    counts = _counts(idx, w.size)
    assert np.all(counts >= np.floor(expected - 1e-9)) and np.all(counts <= np.ceil(expected + 1e-9))
    assert np.all(np.diff(idx) >= 0)                            # sorted


@PROPERTY
@given(w=weights, n=draws, seed=seeds)
def test_stratified_and_residual_count_bounds(w, n, seed):
    expected = n * check_weights(w)
    strat = _counts(Resampler.STRATIFIED(w, seed, n=n), w.size)
    assert np.all(np.abs(strat - expected) < 2 + 1e-9)
    resid = _counts(Resampler.RESIDUAL(w, seed, n=n), w.size)
    assert np.all(resid >= np.floor(expected - 1e-9))


@PROPERTY
@given(n=st.integers(1, 300), seed=seeds)
def test_systematic_on_equal_weights_keeps_every_particle_once(n, seed):
    np.testing.assert_array_equal(Resampler.SYSTEMATIC(np.ones(n), seed), np.arange(n))


bad_entry = st.sampled_from([np.nan, np.inf, -np.inf, -1e-300, -1.0])


@pytest.mark.parametrize("resampler", list(Resampler))
@PROPERTY
@given(w=weights, bad=bad_entry, where=st.integers(0, 39))
def test_nan_inf_and_negative_weights_are_refused(resampler, w, bad, where):
    w = w.copy()
    w[where % w.size] = bad
    with pytest.raises(ValueError, match="weights"):
        resampler(w, 0)


@pytest.mark.parametrize("resampler", list(Resampler))
@PROPERTY
@given(n=st.integers(1, 20))
def test_all_zero_or_empty_weights_are_refused(resampler, n):
    for w in (np.zeros(n), np.zeros(0), np.ones((n, 2))):
        with pytest.raises(ValueError, match="weights"):
            resampler(w, 0)


# -- beliefs ------------------------------------------------------------------------------------
log_weights = hnp.arrays(np.float64, st.integers(1, 30),
                         elements=st.one_of(st.just(-np.inf), st.floats(-1e4, 50))).filter(
    lambda lw: np.isfinite(lw).any())


@PROPERTY
@given(lw=log_weights, shift=st.floats(-1e4, 1e4), data=st.data())
def test_grid_belief_is_normalised_and_its_moments_are_the_weighted_ones(lw, shift, data):
    centers = data.draw(hnp.arrays(np.float64, (lw.size, 2), elements=finite))
    belief = GridBelief(lw, centers)
    assert belief.is_normalized()
    p = np.exp(lw - lw.max()) / np.exp(lw - lw.max()).sum()
    np.testing.assert_allclose(belief.p, p, atol=1e-12)
    np.testing.assert_allclose(belief.mean(), np.average(centers, axis=0, weights=p), atol=1e-6)
    np.testing.assert_allclose(belief.cov(), np.cov(centers.T, aweights=p, bias=True).reshape(2, 2),
                               atol=1e-5 * (1 + np.abs(centers).max() ** 2))
    np.testing.assert_allclose(GridBelief(lw + shift, centers).p, belief.p, atol=1e-12)


@PROPERTY
@given(n=st.integers(2, 30), k=st.integers(0, 29), data=st.data())
def test_grid_belief_on_one_cell_has_that_cell_as_mean_and_no_spread(n, k, data):
    centers = data.draw(hnp.arrays(np.float64, (n, 3), elements=finite))
    lw = np.full(n, -np.inf)
    lw[k % n] = data.draw(finite)
    belief = GridBelief(lw, centers)
    np.testing.assert_allclose(belief.mean(), centers[k % n])
    np.testing.assert_allclose(belief.cov(), np.zeros((3, 3)), atol=1e-12)
    assert belief.map_index() == k % n


@PROPERTY
@given(lw=log_weights, data=st.data())
def test_particle_belief_weights_sum_to_one_and_moments_match_numpy(lw, data):
    x = data.draw(hnp.arrays(np.float64, (lw.size, 3), elements=finite))
    belief = ParticleBelief(x, lw)
    w = belief.weights
    assert belief.is_normalized() and abs(w.sum() - 1.0) < 1e-12
    np.testing.assert_allclose(belief.mean(), np.average(x, axis=0, weights=w), atol=1e-6)
    np.testing.assert_allclose(belief.cov(), np.cov(x.T, aweights=w, bias=True),
                               atol=1e-5 * (1 + np.abs(x).max() ** 2))
    assert 1.0 - 1e-9 <= belief.effective_sample_size() <= lw.size + 1e-9
    uniform = ParticleBelief(x)
    np.testing.assert_allclose(uniform.weights, np.full(lw.size, 1.0 / lw.size))


@PROPERTY
@given(a=hnp.arrays(np.float64, 3, elements=finite))
def test_two_particles_at_plus_and_minus_a(a):
    belief = ParticleBelief(np.stack([a, -a]))
    np.testing.assert_allclose(belief.mean(), np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(belief.cov(), np.outer(a, a), rtol=1e-12, atol=1e-12)


@PROPERTY
@given(d=st.integers(1, 5), data=st.data())
def test_gaussian_log_prob_is_scipys(d, data):
    A = data.draw(hnp.arrays(np.float64, (d, d), elements=st.floats(-3, 3)))
    cov = A @ A.T + 0.1 * np.eye(d)
    mean = data.draw(hnp.arrays(np.float64, d, elements=finite))
    x = data.draw(hnp.arrays(np.float64, d, elements=finite))
    belief = GaussianBelief(mean, cov)
    assert belief.is_normalized()
    np.testing.assert_allclose(belief.log_prob(x), multivariate_normal(mean, cov).logpdf(x),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(belief.log_prob(mean), -0.5 * np.log(np.linalg.det(2 * np.pi * cov)),
                               rtol=1e-9, atol=1e-9)


@PROPERTY
@given(lw=log_weights, bad=st.sampled_from([np.nan, np.inf]), where=st.integers(0, 29))
def test_beliefs_refuse_nan_and_plus_inf_log_weights(lw, bad, where):
    lw = lw.copy()
    lw[where % lw.size] = bad
    with pytest.raises(ValueError, match="log_p"):
        GridBelief(lw, np.zeros(lw.size))
    with pytest.raises(ValueError, match="log_weights"):
        ParticleBelief(np.zeros((lw.size, 1)), lw)


# -- SE(3) ----------------------------------------------------------------------------------
rotvecs = hnp.arrays(np.float64, 3, elements=st.floats(-1.8, 1.8)).filter(
    lambda v: np.linalg.norm(v) < np.pi - 1e-3)
twists = st.builds(lambda rho, phi: np.r_[rho, phi],
                   hnp.arrays(np.float64, 3, elements=st.floats(-100, 100)), rotvecs)
poses = twists.map(exp_se3)
points = hnp.arrays(np.float64, 3, elements=st.floats(-100, 100))


@PROPERTY
@given(xi=twists)
def test_exp_is_rigid_and_log_inverts_it(xi):
    T = exp_se3(xi)
    R = T[:3, :3]
    assert is_rigid(T, atol=1e-9)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    np.testing.assert_allclose(log_se3(T), xi, atol=1e-7)
    np.testing.assert_allclose(vector_to_pose(pose_to_vector(T)), T, atol=1e-9)


@PROPERTY
@given(A=poses, B=poses, C=poses, p=points)
def test_compose_is_associative_and_acts_on_points_in_order(A, B, C, p):
    np.testing.assert_allclose(compose(compose(A, B), C), compose(A, compose(B, C)), atol=1e-8)
    np.testing.assert_allclose(compose(A, B, C), A @ B @ C, atol=1e-8)
    np.testing.assert_allclose(transform_points(compose(A, B), p),
                               transform_points(A, transform_points(B, p)), atol=1e-8)


@PROPERTY
@given(T=poses, p=points)
def test_invert_is_the_inverse(T, p):
    Ti = invert(T)
    np.testing.assert_allclose(compose(T, Ti), np.eye(4), atol=1e-9)
    np.testing.assert_allclose(compose(Ti, T), np.eye(4), atol=1e-9)
    np.testing.assert_allclose(invert(Ti), T, atol=1e-9)
    np.testing.assert_allclose(transform_points(Ti, transform_points(T, p)), p, atol=1e-8)
    np.testing.assert_allclose(Ti, np.linalg.inv(T), atol=1e-9)


@PROPERTY
@given(T=poses, xi=twists)
def test_adjoint_moves_a_twist_between_frames(T, xi):
    np.testing.assert_allclose(T @ exp_se3(xi) @ invert(T), exp_se3(adjoint(T) @ xi), atol=1e-6)


@PROPERTY
@given(T=poses, xi=twists, seed=seeds)
def test_frames_offsets(T, xi, seed):
    np.testing.assert_allclose(offset_pose(T, xi), T @ exp_se3(xi), atol=1e-9)
    np.testing.assert_allclose(offset_pose(T, np.zeros(6)), T, atol=1e-12)
    np.testing.assert_allclose(perturb_pose(T, 0.0, 0.0, seed), T, atol=1e-12)
    moved = perturb_pose(T, 0.1, 0.05, seed)
    assert is_rigid(moved, atol=1e-9)
    np.testing.assert_array_equal(perturb_pose(T, 0.1, 0.05, seed), moved)


@PROPERTY
@given(T=poses, size_m=st.floats(0, 10), angle=st.floats(0, np.pi - 1e-2), seed=seeds)
def test_offset_at_magnitude_has_the_asked_sizes(T, size_m, angle, seed):
    moved = offset_at_magnitude(T, size_m, angle, seed)
    assert is_rigid(moved, atol=1e-9)
    xi = log_se3(moved @ invert(T))                     # the offset acts on the left
    np.testing.assert_allclose(np.linalg.norm(xi[:3]), size_m, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(xi[3:]), angle, atol=1e-7)


@PROPERTY
@given(xi=twists, where=st.integers(0, 5), bad=st.sampled_from([np.nan, np.inf]))
def test_exp_refuses_nan_and_inf(xi, where, bad):
    xi = xi.copy()
    xi[where] = bad
    with pytest.raises(ValueError, match="xi"):
        exp_se3(xi)
