"""Grading tests of the translation_expectation exercise.

Run by ``probrob exercise check translation_expectation DIR`` (the student's
``DIR/translation_expectation.py``) and by CI on the reference. ``exercise_impl`` is held to
the definition written out here, to pingouin's Henze-Zirkler test (an implementation
independent of probrob's) and to probrob's kernel
:func:`probrob.tracking.kernels.translation_expectation`.
"""

import random

import numpy as np
import pingouin
import pytest

from probrob.tracking import kernels as library


@pytest.fixture
def expectation(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(2022)


def _blob(rng, M=100, center=(0.1, -0.05, 0.8), std=(0.01, 0.02, 0.015)):
    return np.asarray(center) + rng.normal(size=(M, 3)) * np.asarray(std)


def _two_clusters(rng, M=100):
    T = _blob(rng, M, std=(0.005, 0.005, 0.005))
    T[M // 2:] += [0.0, 0.0, 0.25]                                  # a second depth
    return T


def _hz_p(sample):
    return float(pingouin.multivariate_normality(np.asarray(sample), alpha=0.05).pval)


def _check_result(r, M):
    value = np.asarray(r.value)
    assert value.shape == (3,), f"value: expected shape (3,), got {value.shape}"
    assert isinstance(r.unimodal, (bool, np.bool_))
    assert 0.0 <= float(r.p_value) <= 1.0


def test_one_blob_gives_the_weighted_mean(expectation):
    T = _blob(np.random.default_rng(2))            # a draw the test does not reject
    r = expectation(T, np.full(100, 0.01))
    _check_result(r, 100)
    p = _hz_p(T)                                   # uniform weights: the sample is T itself
    assert p > 0.05, "the test data should be normal"
    assert bool(r.unimodal), f"one Gaussian blob is unimodal (p = {p:.3f})"
    np.testing.assert_allclose(r.value, T.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(r.p_value, p, rtol=1e-6)


def test_weighted_mean_not_plain_mean(expectation):
    gen = np.random.default_rng(5)                 # a draw the test does not reject
    T = _blob(gen, 150)
    w = gen.uniform(0.6, 1.4, 150)
    r = expectation(T, w)
    assert bool(r.unimodal), f"p = {r.p_value}"
    np.testing.assert_allclose(r.value, w @ T / w.sum(), atol=1e-12)
    assert np.linalg.norm(np.asarray(r.value) - T.mean(0)) > 1e-5


def test_two_clusters_give_the_best_particle(expectation, rng):
    T = _two_clusters(rng)
    w = rng.uniform(0.5, 1.0, 100)
    w[73] = 2.0
    r = expectation(T, w)
    _check_result(r, 100)
    assert not bool(r.unimodal), "two clusters 25 cm apart are not one Gaussian"
    np.testing.assert_array_equal(r.value, T[73])
    assert float(r.p_value) < 0.05


def test_integer_weights_repeat_particles(expectation, rng):
    """Weights c_m / M with integer c_m: the low-variance sample repeats T_m c_m times."""
    M = 60
    T = _blob(rng, M)
    counts = rng.multinomial(M, np.full(M, 1.0 / M))
    r = expectation(T, counts / M)
    sample = np.repeat(T, counts, axis=0)
    np.testing.assert_allclose(r.p_value, _hz_p(sample), rtol=1e-6)
    np.testing.assert_allclose(r.p_value, library.translation_expectation(
        T, counts / M).p_value, rtol=1e-9)


def test_branch_follows_p_above_alpha(expectation, rng):
    T = _blob(rng, 80)
    w = rng.uniform(0.2, 1.0, 80)
    p = float(expectation(T, w).p_value)
    assert 0.0 < p < 1.0
    below, above = expectation(T, w, alpha=0.999 * p), expectation(T, w, alpha=min(1.0, 1.001 * p))
    assert bool(below.unimodal) and not bool(above.unimodal)
    np.testing.assert_allclose(below.value, w @ T / w.sum(), atol=1e-12)
    np.testing.assert_array_equal(above.value, T[np.argmax(w)])


def test_degenerate_clouds_are_unimodal(expectation, rng):
    T = _blob(rng, 50)
    one_hot = np.zeros(50)
    one_hot[7] = 1.0
    r = expectation(T, one_hot)
    assert bool(r.unimodal) and float(r.p_value) == 1.0
    np.testing.assert_allclose(r.value, T[7], atol=1e-12)
    flat = T.copy()
    flat[:, 2] = 0.8                                              # all on a plane
    r = expectation(flat, np.ones(50))
    assert bool(r.unimodal) and float(r.p_value) == 1.0
    np.testing.assert_allclose(r.value, flat.mean(0), atol=1e-12)
    r = expectation(T[:4], np.ones(4))                           # fewer than d + 2
    assert bool(r.unimodal) and float(r.p_value) == 1.0


def test_scale_of_weights_and_no_randomness(expectation, rng):
    T = _two_clusters(rng, 90)
    w = rng.uniform(0.1, 1.0, 90)
    T0, w0 = T.copy(), w.copy()
    np_state, py_state = np.random.get_state(), random.getstate()
    a, b = expectation(T, w), expectation(T, 1e-120 * w)
    np.testing.assert_array_equal(a.value, b.value)
    assert bool(a.unimodal) == bool(b.unimodal)
    np.testing.assert_allclose(a.p_value, b.p_value, rtol=1e-9)
    c = expectation(T, w)
    np.testing.assert_array_equal(a.value, c.value)
    assert np.random.get_state()[1].tolist() == np_state[1].tolist(), "no random draws"
    assert random.getstate() == py_state
    np.testing.assert_array_equal(T, T0)
    np.testing.assert_array_equal(w, w0)


def test_agrees_with_library(expectation, rng):
    for k in range(12):
        M = int(rng.integers(20, 200))
        T = _two_clusters(rng, M) if k % 3 == 0 else _blob(rng, M)
        w = rng.dirichlet(np.full(M, 0.5 + k))
        mine, ref = expectation(T, w), library.translation_expectation(T, w)
        assert bool(mine.unimodal) == bool(ref.unimodal)
        np.testing.assert_allclose(mine.value, ref.value, atol=1e-12)
        np.testing.assert_allclose(mine.p_value, ref.p_value, rtol=1e-6, atol=1e-300)


def test_bad_shapes_raise(expectation, rng):
    T = _blob(rng, 20)
    with pytest.raises(ValueError):
        expectation(T, np.ones(19))
    with pytest.raises(ValueError):
        expectation(T[:, 0], np.ones(20))
    with pytest.raises(ValueError):
        expectation(T, np.ones((20, 1)))
