"""Grading tests of the pomdp_two_camera_update exercise.

Run by ``probrob exercise check pomdp_two_camera_update DIR`` (the student's
``DIR/pomdp_two_camera_update.py``) and by CI on the reference. ``exercise_impl`` is the
function under test; it is held to the kernels of :mod:`probrob.localization.kernels`, to
their dense form ``belief_update_dense`` and to a per-state loop written below.
"""

import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.special import logsumexp

from probrob.localization.kernels import (belief_predict, belief_update, belief_update_dense,
                                          observation_inverse, two_camera_log_likelihood)


@pytest.fixture
def update(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260302)


def _log_belief(rng, n):
    return np.log(rng.dirichlet(np.ones(n)))


def _transition(rng, n, sparse=False):
    """Row-stochastic T_a[s', s] with a few successors per row (like a grid's moves)."""
    T = np.zeros((n, n))
    for s_from in range(n):
        to = rng.choice(n, size=min(n, 3), replace=False)
        T[s_from, to] = rng.dirichlet(np.ones(to.size))
    return sp.csr_matrix(T) if sparse else T


def _distances(rng, n):
    return rng.uniform(0.2, 2.0, n)


def _library(log_belief, T_a, d1, d2):
    log_o = two_camera_log_likelihood(observation_inverse(d1), observation_inverse(d2))
    return belief_update(belief_predict(log_belief, T_a), log_o)


def _loop(log_belief, T, d1, d2, d_min=1e-6):
    """Eqs. 1 and 3 state by state in probability space (fine for beliefs that do not underflow)."""
    n = len(log_belief)
    b = [math.exp(v) for v in log_belief]
    post = []
    for s in range(n):
        prior = sum(T[s2, s] * b[s2] for s2 in range(n))         # sum_{s'} T(s, s', a) B(s')
        post.append(prior / max(d1[s], d_min) / max(d2[s], d_min))  # * O_1(s) O_2(s)
    k = 1.0 / sum(post)                                           # K
    return np.log([k * p for p in post])


def test_shape_and_normalised(update, rng):
    for n in (1, 2, 8, 50):
        out = np.asarray(update(_log_belief(rng, n), _transition(rng, n), _distances(rng, n),
                                _distances(rng, n)))
        assert out.shape == (n,), f"expected shape ({n},), got {out.shape}"
        np.testing.assert_allclose(logsumexp(out), 0.0, atol=1e-10,
                                   err_msg="the belief must be normalised: logsumexp(out) == 0")


def test_agrees_with_library_kernels(update, rng):
    for _ in range(20):
        n = int(rng.integers(2, 60))
        args = (_log_belief(rng, n), _transition(rng, n, sparse=True), _distances(rng, n),
                _distances(rng, n))
        np.testing.assert_allclose(update(*args), _library(*args), rtol=1e-9, atol=1e-9)


def test_agrees_with_dense_kernel_and_per_state_loop(update, rng):
    n = 10
    lb, T = _log_belief(rng, n), _transition(rng, n)
    d1, d2 = _distances(rng, n), _distances(rng, n)
    expected = _loop(lb, T, d1, d2)
    np.testing.assert_allclose(update(lb, T, d1, d2), expected, rtol=1e-10, atol=1e-10)
    with np.errstate(divide="ignore"):
        dense = belief_update_dense(lb, np.log(T.T), -np.log(d1) - np.log(d2))
    np.testing.assert_allclose(expected, dense, rtol=1e-10, atol=1e-10)


def test_dense_and_sparse_transitions_agree(update, rng):
    n = 30
    lb, d1, d2 = _log_belief(rng, n), _distances(rng, n), _distances(rng, n)
    T = _transition(rng, n)
    np.testing.assert_allclose(update(lb, sp.csr_matrix(T), d1, d2), update(lb, T, d1, d2),
                               rtol=1e-10, atol=1e-10)


def test_survives_underflow(update, rng):
    """A belief of -1e4 in log is 0.0 in probability; the log form must not care."""
    n = 20
    lb, T = _log_belief(rng, n), _transition(rng, n, sparse=True)
    d1, d2 = _distances(rng, n), _distances(rng, n)
    out = np.asarray(update(lb - 1e4, T, d1, d2))
    assert np.all(np.isfinite(out[np.isfinite(_library(lb, T, d1, d2))])), (
        "a log-belief of -1e4 gave NaN or -inf: subtract the maximum before exp")
    np.testing.assert_allclose(out, update(lb, T, d1, d2), rtol=1e-9, atol=1e-9)
    peaked = np.full(n, -1e4)
    peaked[3] = 0.0
    out = np.asarray(update(peaked, T, d1, d2))
    assert not np.any(np.isnan(out)), "NaN in the posterior"
    np.testing.assert_allclose(logsumexp(out), 0.0, atol=1e-10)


def test_unnormalised_belief_is_normalised(update, rng):
    n = 12
    lb, T = _log_belief(rng, n), _transition(rng, n)
    d1, d2 = _distances(rng, n), _distances(rng, n)
    np.testing.assert_allclose(update(lb + 25.0, T, d1, d2), update(lb, T, d1, d2),
                               rtol=1e-10, atol=1e-10)


def test_uniform_observation_leaves_the_prediction(update, rng):
    n = 25
    lb, T = _log_belief(rng, n), _transition(rng, n, sparse=True)
    prediction = belief_predict(lb, T)
    prediction = prediction - logsumexp(prediction)
    for value in (1.0, 0.37, 250.0):
        np.testing.assert_allclose(update(lb, T, np.full(n, value), np.full(n, value)),
                                   prediction, rtol=1e-10, atol=1e-10,
                                   err_msg="images equally far from every state must not change "
                                           "the predicted belief")


def test_identity_move_and_uniform_observation_keep_the_belief(update, rng):
    n = 9
    lb = _log_belief(rng, n)
    np.testing.assert_allclose(update(lb, np.eye(n), np.ones(n), np.ones(n)), lb,
                               rtol=1e-10, atol=1e-10)


def test_two_cameras_equal_one_after_the_other(update, rng):
    """O_1 O_2 at once, or camera 1 with the move and then camera 2 without moving (T = I,
    the other camera uniform): the product is the sequential update."""
    n = 16
    lb, T = _log_belief(rng, n), _transition(rng, n)
    d1, d2, ones = _distances(rng, n), _distances(rng, n), np.ones(n)
    both = update(lb, T, d1, d2)
    one_then_other = update(update(lb, T, d1, ones), np.eye(n), ones, d2)
    np.testing.assert_allclose(both, one_then_other, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(both, update(lb, T, d2, d1), rtol=1e-10, atol=1e-10,
                               err_msg="swapping the cameras must not change the product")


def test_scaling_a_cameras_distances_changes_nothing(update, rng):
    """O ~ 1 / d is a likelihood up to a constant: K absorbs a common factor."""
    n = 14
    lb, T = _log_belief(rng, n), _transition(rng, n)
    d1, d2 = _distances(rng, n), _distances(rng, n)
    np.testing.assert_allclose(update(lb, T, 3.0 * d1, 0.01 * d2), update(lb, T, d1, d2),
                               rtol=1e-10, atol=1e-10)


def test_nearer_state_gains(update, rng):
    """The state both cameras see nearest gains by the product of the inverse distances."""
    n = 12
    lb, T = _log_belief(rng, n), _transition(rng, n) * 0.5 + 0.5 / n   # every state reachable
    d1, d2 = np.full(n, 1.0), np.full(n, 1.0)
    d1[5], d2[5] = 0.25, 0.5
    prediction = belief_predict(lb, T)
    gain = np.asarray(update(lb, T, d1, d2)) - (prediction - logsumexp(prediction))
    assert int(np.argmax(gain)) == 5, f"state 5 is the nearest for both cameras, gain {gain}"
    np.testing.assert_allclose(gain[5] - np.delete(gain, 5), math.log(4.0 * 2.0), rtol=1e-9)


def test_zero_distance_is_clipped_at_d_min(update, rng):
    n = 6
    lb, T = np.log(np.full(n, 1.0 / n)), np.full((n, n), 1.0 / n)
    d1, d2 = np.ones(n), np.ones(n)
    d1[2] = 0.0
    out = np.asarray(update(lb, T, d1, d2))
    assert np.all(np.isfinite(out)), "d = 0 must be clipped at d_min, not give inf or NaN"
    np.testing.assert_allclose(out[2] - out[0], math.log(1e6), rtol=1e-9)
    out = np.asarray(update(lb, T, d1, d2, d_min=0.5))
    np.testing.assert_allclose(out[2] - out[0], math.log(2.0), rtol=1e-9)


def test_impossible_states_stay_impossible(update):
    """States no move reaches stay at -inf, without NaN."""
    T = np.array([[0.5, 0.5, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0]])
    lb = np.array([math.log(0.5), math.log(0.5), -np.inf, -np.inf])
    out = np.asarray(update(lb, T, np.array([1.0, 2.0, 1.0, 1.0]), np.ones(4)))
    assert not np.any(np.isnan(out)), "NaN in the posterior (-inf minus -inf?)"
    assert out[2] == -np.inf and out[3] == -np.inf
    # prior (0.25, 0.75), O = (1, 1/2): posterior (0.25, 0.375) / 0.625
    np.testing.assert_allclose(np.exp(out[:2]), [0.4, 0.6], rtol=1e-12)


def test_inputs_not_changed(update, rng):
    n = 10
    lb, T = _log_belief(rng, n), _transition(rng, n)
    d1, d2 = _distances(rng, n), _distances(rng, n)
    copies = [a.copy() for a in (lb, T, d1, d2)]
    update(lb, T, d1, d2)
    for before, after, name in zip(copies, (lb, T, d1, d2), ("log_belief", "T_a", "d1", "d2")):
        np.testing.assert_array_equal(after, before, err_msg=f"{name} was modified in place")


def _bad_cases():
    rng = np.random.default_rng(3)
    n = 5
    lb, T, d = _log_belief(rng, n), _transition(rng, n), _distances(rng, n)
    nan_d = d.copy()
    nan_d[2] = np.nan
    return {
        "nan-d1": (lb, T, nan_d, d),
        "nan-d2": (lb, T, d, nan_d),
        "negative-d": (lb, T, d, -d),
        "d1-short": (lb, T, d[:-1], d),
        "d2-long": (lb, T, d, np.r_[d, 1.0]),
        "cameras-of-other-shapes": (lb, T, d[:4], d[:3]),
        "T-not-square": (lb, T[:, :-1], d, d),
        "T-of-other-size": (lb, np.eye(n + 1), d, d),
        "belief-2-D": (lb[None, :], T, d, d),
        "belief-empty": (np.zeros(0), np.zeros((0, 0)), np.zeros(0), np.zeros(0)),
        "nan-belief": (np.r_[lb[:-1], np.nan], T, d, d),
        "belief-all-impossible": (np.full(n, -np.inf), T, d, d),
    }


BAD = _bad_cases()


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_input_raises_value_error(update, case):
    with pytest.raises(ValueError):
        update(*BAD[case])
