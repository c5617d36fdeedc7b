"""Grading tests of the low_variance_resampling exercise.

Run by ``probrob exercise check low_variance_resampling DIR`` (the student's
``DIR/low_variance_resampling.py``) and by CI on the reference kernel. The tests hold
properties of the sampler and its agreement with the reference under the same generator;
drawing the offset as ``rng.uniform(0, 1/n)`` or as ``rng.random() / n`` are both accepted.
"""

import math
import random

import numpy as np
import pytest


class FixedDrawGenerator(np.random.Generator):
    """A Generator whose uniform draws all return ``r`` (for the pointer edge cases)."""

    def __init__(self, r):
        super().__init__(np.random.PCG64(0))
        self.r = r

    def random(self, size=None, dtype=np.float64, out=None):
        return self.r if size is None else np.full(size, self.r)

    def uniform(self, low=0.0, high=1.0, size=None):
        return low + (high - low) * self.random(size)


@pytest.fixture
def resample(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(44)


def _skewed_weights(rng, n):
    """Dirichlet weights with a few exact zeros."""
    w = rng.dirichlet(np.full(n, 0.3))
    w[rng.random(n) < 0.2] = 0.0
    if w.sum() == 0:
        w[0] = 1.0
    return w / w.sum()


def _thrun_table_4_4(w, r):
    """Table 4.4 written out as a loop, with c_{i-1} <= U < c_i (zero weights never picked)."""
    n = len(w)
    out, i, c = [], 0, w[0]
    for m in range(n):
        u = r + m / n
        while u >= c and i < n - 1:
            i += 1
            c += w[i]
        out.append(i)
    return np.array(out)


def test_shape_dtype_range_sorted(resample, rng):
    for n in (1, 2, 5, 64, 1000):
        idx = np.asarray(resample(_skewed_weights(rng, n), rng))
        assert idx.shape == (n,), f"expected shape ({n},), got {idx.shape}"
        assert np.issubdtype(idx.dtype, np.integer), f"expected integer indices, got {idx.dtype}"
        assert idx.min() >= 0 and idx.max() < n, "index out of range"
        assert np.all(np.diff(idx) >= 0), "systematic resampling returns sorted indices"


def test_counts_within_floor_and_ceil(resample, rng):
    """The pointers are 1/n apart, so particle i is drawn floor(n w_i) or ceil(n w_i) times."""
    for _ in range(200):
        n = int(rng.integers(1, 120))
        w = _skewed_weights(rng, n)
        counts = np.bincount(np.asarray(resample(w, rng)), minlength=n)
        lo = np.floor(n * w - 1e-9)
        hi = np.ceil(n * w + 1e-9)
        bad = np.flatnonzero((counts < lo) | (counts > hi))
        assert bad.size == 0, (f"particle {bad[0]} with n*w = {n * w[bad[0]]:.4f} was drawn "
                               f"{counts[bad[0]]} times; the pointers must be 1/n apart")
        assert np.all(counts[w == 0] == 0), "a particle of zero weight was drawn"


def test_uniform_weights_keep_every_particle_once(resample, rng):
    for n in (1, 3, 10, 257):
        for _ in range(5):
            np.testing.assert_array_equal(resample(np.full(n, 1.0 / n), rng), np.arange(n))


def test_one_hot_weights(resample, rng):
    w = np.zeros(8)
    w[5] = 1.0
    np.testing.assert_array_equal(resample(w, rng), np.full(8, 5))


def test_unnormalised_weights_are_normalised(resample):
    w = np.array([1.0, 3.0, 0.0, 4.0])
    for seed in range(10):
        np.testing.assert_array_equal(resample(w * 7.5, np.random.default_rng(seed)),
                                      resample(w / w.sum(), np.random.default_rng(seed)))


def test_draws_exactly_one_uniform_number(resample, rng):
    """Thrun's sampler uses one random number for all n pointers."""
    for n in (1, 4, 50):
        seed = int(rng.integers(2**31))
        mine, ref = np.random.default_rng(seed), np.random.default_rng(seed)
        resample(_skewed_weights(rng, n), mine)
        ref.random()
        assert mine.bit_generator.state == ref.bit_generator.state, (
            "the generator was not advanced by exactly one uniform draw: draw r once with "
            "rng.uniform(0, 1/n) or rng.random() / n")


def test_pointers_are_r_plus_m_over_n(resample, rng):
    """With the r this generator will draw, the result is Table 4.4's loop."""
    for _ in range(50):
        n = int(rng.integers(1, 200))
        w = _skewed_weights(rng, n)
        seed = int(rng.integers(2**31))
        r = np.random.default_rng(seed).random() / n
        np.testing.assert_array_equal(resample(w, np.random.default_rng(seed)),
                                      _thrun_table_4_4(w, r))


@pytest.mark.parametrize("r", [0.0, 0.5, 1.0 - 2**-53])
def test_pointer_edge_cases(resample, r):
    """r = 0 lands on a cumulative weight exactly; r near 1/n runs past round-off's end."""
    w = np.array([0.0, 0.25, 0.0, 0.5, 0.25])
    idx = np.asarray(resample(w, FixedDrawGenerator(r)))
    assert set(idx.tolist()) <= {1, 3, 4}, f"a zero-weight particle was drawn with r = {r}/n: {idx}"
    tenths = np.full(10, 0.1)                   # np.cumsum(tenths)[-1] == 0.9999999999999999
    idx = np.asarray(resample(tenths, FixedDrawGenerator(r)))
    assert idx.shape == (10,) and idx.min() >= 0 and idx.max() <= 9, (
        f"index past the end with r = {r}/n: {idx} (cumsum can end a hair below 1)")
    assert np.all(np.diff(idx) >= 0)


def test_agrees_with_reference_under_same_generator(resample, exercise_reference, rng):
    for _ in range(50):
        n = int(rng.integers(1, 300))
        w = _skewed_weights(rng, n)
        seed = int(rng.integers(2**31))
        np.testing.assert_array_equal(resample(w, np.random.default_rng(seed)),
                                      exercise_reference(w, np.random.default_rng(seed)))


def test_same_seed_same_indices(resample, rng):
    w = _skewed_weights(rng, 40)
    for seed in (0, 1, 12345):
        first = resample(w, seed)
        np.testing.assert_array_equal(resample(w, seed), first)
        np.testing.assert_array_equal(resample(w, np.random.SeedSequence(seed)), first)
        np.testing.assert_array_equal(resample(w, np.random.default_rng(seed)), first)


def test_rng_none_and_no_global_state(resample, rng):
    np_state, py_state = np.random.get_state(), random.getstate()
    idx = np.asarray(resample(_skewed_weights(rng, 30), None))
    assert idx.shape == (30,)
    after = np.random.get_state()
    assert np_state[0] == after[0] and np.array_equal(np_state[1], after[1]) and \
        np_state[2:] == after[2:], "the global np.random state changed: use the rng argument"
    assert random.getstate() == py_state, "the random module's state changed"


def test_weights_not_changed(resample, rng):
    w = rng.random(20)
    w0 = w.copy()
    resample(w, rng)
    np.testing.assert_array_equal(w, w0, err_msg="weights were modified in place")


@pytest.mark.parametrize("weights", [
    [], [[0.5, 0.5]], [math.nan, 1.0], [math.inf, 1.0], [-0.1, 1.1], [0.0, 0.0],
], ids=["empty", "2-D", "nan", "inf", "negative", "all-zero"])
def test_bad_weights_raise_value_error(resample, weights):
    with pytest.raises(ValueError):
        resample(np.asarray(weights, dtype=float), np.random.default_rng(0))
