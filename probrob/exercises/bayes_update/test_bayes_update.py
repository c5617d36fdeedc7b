"""Grading tests of the bayes_update exercise.

Run by ``probrob exercise check bayes_update DIR`` (the student's ``DIR/bayes_update.py``)
and by CI on the reference kernel. ``exercise_impl`` is the function under test.
"""

import math

import numpy as np
import pytest
from filterpy.discrete_bayes import update as filterpy_update
from scipy.special import logsumexp


@pytest.fixture
def update(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260101)


def _random_log_belief(rng, n):
    p = rng.dirichlet(np.ones(n))
    return np.log(p)


def test_shape_and_normalised(update, rng):
    for n in (1, 2, 7, 100):
        out = np.asarray(update(_random_log_belief(rng, n), rng.normal(0, 3, n)))
        assert out.shape == (n,), f"expected shape ({n},), got {out.shape}"
        np.testing.assert_allclose(logsumexp(out), 0.0, atol=1e-10,
                                   err_msg="the posterior must be normalised: logsumexp(out) == 0")


def test_agrees_with_filterpy(update, rng):
    """Probability space, computed by filterpy: posterior = normalize(prior * likelihood)."""
    for _ in range(20):
        n = int(rng.integers(2, 60))
        prior = rng.dirichlet(np.ones(n))
        likelihood = rng.uniform(0.01, 1.0, n)
        expected = filterpy_update(likelihood.copy(), prior.copy())
        out = np.asarray(update(np.log(prior), np.log(likelihood)))
        np.testing.assert_allclose(np.exp(out), expected, rtol=1e-10, atol=1e-14)


def test_agrees_with_probrob_kernel(update, exercise_reference, rng):
    for _ in range(20):
        n = int(rng.integers(1, 80))
        log_prior = _random_log_belief(rng, n)
        log_lik = rng.normal(-50, 30, n)
        np.testing.assert_allclose(update(log_prior, log_lik), exercise_reference(log_prior, log_lik),
                                   rtol=1e-10, atol=1e-10)


def test_agrees_with_per_cell_loop(update, rng):
    """Table 4.1 line 4 written out cell by cell with the maximum subtracted."""
    n = 12
    log_prior = _random_log_belief(rng, n)
    log_lik = rng.normal(0, 5, n)
    joint = [log_lik[k] + log_prior[k] for k in range(n)]
    top = max(joint)
    log_eta = -(top + math.log(sum(math.exp(j - top) for j in joint)))
    expected = [j + log_eta for j in joint]
    np.testing.assert_allclose(update(log_prior, log_lik), expected, rtol=1e-12, atol=1e-12)


def test_survives_underflow(update, rng):
    """Log-likelihoods of -1e4 underflow to 0.0 in probability space; the log form must not."""
    n = 30
    log_prior = _random_log_belief(rng, n)
    shift = rng.normal(0, 2, n)
    out = np.asarray(update(log_prior, -1e4 + shift))
    assert np.all(np.isfinite(out)), "log-likelihoods of -1e4 gave NaN or -inf: use logsumexp"
    # only the relative likelihood matters: subtracting 1e4 everywhere changes nothing
    np.testing.assert_allclose(out, update(log_prior, shift), rtol=1e-9, atol=1e-9)


def test_large_spread_of_log_likelihoods(update):
    """One cell 1e4 nats likelier than the rest takes all the mass."""
    log_prior = np.log(np.full(5, 0.2))
    log_lik = np.array([-1e4, 0.0, -1e4, -1e4, -2e4])
    out = np.asarray(update(log_prior, log_lik))
    assert not np.any(np.isnan(out)), "NaN in the posterior"
    np.testing.assert_allclose(out[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(out[[0, 2, 3]], -1e4, rtol=1e-9)


def test_uniform_likelihood_leaves_prior(update, rng):
    log_prior = _random_log_belief(rng, 25)
    for value in (0.0, -3.0, -1e4):
        np.testing.assert_allclose(update(log_prior, np.full(25, value)), log_prior,
                                   rtol=1e-10, atol=1e-10,
                                   err_msg="a measurement that tells nothing must not change the belief")


def test_unnormalised_prior_is_normalised(update, rng):
    log_prior = _random_log_belief(rng, 9)
    log_lik = rng.normal(0, 1, 9)
    np.testing.assert_allclose(update(log_prior + 17.0, log_lik), update(log_prior, log_lik),
                               rtol=1e-10, atol=1e-10)


def test_two_updates_equal_one_with_summed_likelihood(update, rng):
    """p(x | z1, z2) with independent measurements: the order and grouping do not matter."""
    log_prior = _random_log_belief(rng, 15)
    l1, l2 = rng.normal(0, 2, 15), rng.normal(0, 2, 15)
    twice = update(update(log_prior, l1), l2)
    np.testing.assert_allclose(twice, update(log_prior, l1 + l2), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(twice, update(update(log_prior, l2), l1), rtol=1e-10, atol=1e-10)


def test_impossible_cells_stay_impossible(update):
    log_prior = np.array([-np.inf, math.log(0.5), math.log(0.5), -np.inf])
    log_lik = np.array([math.log(0.9), math.log(0.3), math.log(0.1), -np.inf])
    out = np.asarray(update(log_prior, log_lik))
    assert not np.any(np.isnan(out)), "zero-probability cells gave NaN (-inf minus -inf?)"
    assert out[0] == -np.inf and out[3] == -np.inf
    np.testing.assert_allclose(np.exp(out[1:3]), [0.75, 0.25], rtol=1e-12)


def test_inputs_not_changed(update, rng):
    log_prior = _random_log_belief(rng, 10)
    log_lik = rng.normal(0, 1, 10)
    p0, l0 = log_prior.copy(), log_lik.copy()
    update(log_prior, log_lik)
    np.testing.assert_array_equal(log_prior, p0, err_msg="log_prior was modified in place")
    np.testing.assert_array_equal(log_lik, l0, err_msg="log_likelihood was modified in place")


def test_accepts_lists(update):
    out = np.asarray(update([math.log(0.5), math.log(0.5)], [math.log(0.9), math.log(0.1)]))
    np.testing.assert_allclose(np.exp(out), [0.9, 0.1], rtol=1e-12)


@pytest.mark.parametrize("log_prior, log_likelihood", [
    (np.zeros(3), np.zeros(4)),            # shape mismatch
    (np.zeros(4), np.zeros(3)),
    (np.zeros((2, 2)), np.zeros((2, 2))),  # not 1-D
    (np.zeros(0), np.zeros(0)),            # empty
    (np.array([0.0, np.nan]), np.zeros(2)),
    (np.zeros(2), np.array([np.nan, 0.0])),
], ids=["short-likelihood", "long-likelihood", "2-D", "empty", "nan-prior", "nan-likelihood"])
def test_bad_input_raises_value_error(update, log_prior, log_likelihood):
    with pytest.raises(ValueError):
        update(log_prior, log_likelihood)
