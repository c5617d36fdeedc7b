"""Grading tests of the Metropolis resampling exercise (``exercise_impl`` is under test)."""

import numpy as np
import pytest


@pytest.fixture
def resample(exercise_impl):
    return exercise_impl


def test_shape_dtype_and_range(resample):
    idx = np.asarray(resample(np.ones(50), 0))
    assert idx.shape == (50,) and np.issubdtype(idx.dtype, np.integer)
    assert idx.min() >= 0 and idx.max() < 50


def test_n_offspring(resample):
    w = np.array([0.0, 1.0, 1.0])
    idx = np.asarray(resample(w, 0, n=7))
    assert idx.shape == (7,) and set(idx.tolist()) <= {1, 2}
    assert np.asarray(resample(w, 0, n=0)).shape == (0,)


def test_zero_weight_is_never_chosen(resample):
    w = np.array([0.0, 1.0, 0.0, 3.0, 0.0])
    for seed in range(20):
        assert set(np.asarray(resample(w, seed)).tolist()) <= {1, 3}


def test_single_nonzero_weight_takes_every_offspring(resample):
    w = np.zeros(40)
    w[7] = 2.5
    assert np.all(np.asarray(resample(w, 3, n_iterations=200)) == 7)


def test_counts_follow_the_weights(resample):
    w = np.array([1.0, 2.0, 3.0, 4.0])
    counts = np.zeros(4)
    for seed in range(400):
        counts += np.bincount(np.asarray(resample(w, seed, n_iterations=64)), minlength=4)
    np.testing.assert_allclose(counts / counts.sum(), w / w.sum(), atol=0.01)


def test_agrees_with_the_reference_in_distribution(resample, exercise_reference):
    w = np.random.default_rng(5).random(30) ** 3
    mine = sum(np.bincount(np.asarray(resample(w, s)), minlength=30) for s in range(300))
    ref = sum(np.bincount(exercise_reference(w, s), minlength=30) for s in range(300))
    np.testing.assert_allclose(mine / mine.sum(), ref / ref.sum(), atol=0.02)


def test_same_seed_same_draw_and_only_rng(resample):
    w = np.random.default_rng(1).random(25)
    state = np.random.get_state()
    a, b = resample(w, 11), resample(w, np.random.default_rng(11))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, resample(w, 12))
    assert np.array_equal(np.random.get_state()[1], state[1])


def test_unnormalised_weights_give_the_normalised_draw(resample):
    w = np.random.default_rng(2).random(20)
    np.testing.assert_array_equal(resample(w, 4), resample(10.0 * w, 4))


@pytest.mark.parametrize("bad", [[], [[0.5, 0.5]], [0.5, np.nan], [1.0, -0.1], [0.0, 0.0]])
def test_bad_weights_raise(resample, bad):
    with pytest.raises(ValueError):
        resample(np.asarray(bad, dtype=float), 0)


def test_bad_iterations_and_counts_raise(resample):
    with pytest.raises(ValueError):
        resample(np.ones(3), 0, n_iterations=0)
    with pytest.raises(ValueError):
        resample(np.ones(3), 0, n=-1)
