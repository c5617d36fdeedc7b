"""Grading tests of the marginal_resampling exercise.

Run by ``probrob exercise check marginal_resampling DIR`` (the student's
``DIR/marginal_resampling.py``) and by CI on the reference. ``exercise_impl`` is the
student's (or the library's) ``resample_by_marginals``; its companion
``update_histograms`` is taken from the same module (for the reference:
:mod:`probrob.tracking.kernels`). They are held to Bayes' rule written out per particle,
to probrob's kernels, to Thrun's Table 4.4 and to filterpy's ``systematic_resample``.
"""

import random

import numpy as np
import pytest

from probrob.tracking import kernels as library


@pytest.fixture
def resample(exercise_impl):
    return exercise_impl


@pytest.fixture
def update(exercise_companion):
    return exercise_companion("update_histograms")


@pytest.fixture
def rng():
    return np.random.default_rng(1554)


def _beliefs(rng, M=12, N=200):
    prior = rng.dirichlet(np.full(N, 0.4), size=M).astype(np.float32)
    lik = rng.random((M, N)).astype(np.float32) ** 4
    return prior, lik


def _marginals(rng, M):
    w = rng.dirichlet(np.full(M, 0.3))
    w[rng.random(M) < 0.2] = 0.0
    if not w.sum() > 0:
        w[0] = 1.0
    return w / w.sum()


# -- 1. the histogram update ----------------------------------------------------------------
def test_update_matches_per_particle_bayes(update, rng):
    prior, lik = _beliefs(rng)
    post, eta = update(prior, lik)
    post, eta = np.asarray(post), np.asarray(eta)
    assert post.shape == prior.shape and eta.shape == (prior.shape[0],)
    assert eta.dtype == np.float64, "sum the marginals in float64"
    for m in range(prior.shape[0]):
        joint = lik[m].astype(np.float64) * prior[m]               # P(R | T, Z) P_m(R)
        np.testing.assert_allclose(eta[m], joint.sum(), rtol=1e-5)
        np.testing.assert_allclose(post[m], joint / joint.sum(), rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(post.sum(axis=1), 1.0, atol=1e-5)
    ref_post, ref_eta = library.update_histograms(prior, lik)
    np.testing.assert_allclose(post, ref_post, rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(eta, ref_eta, rtol=1e-5)


def test_flat_likelihood_changes_nothing(update, rng):
    prior, _ = _beliefs(rng, M=5, N=60)
    post, eta = update(prior, np.full(prior.shape, 0.3, np.float32))
    np.testing.assert_allclose(post, prior / prior.sum(axis=1, keepdims=True), atol=1e-6)
    np.testing.assert_allclose(eta, 0.3, rtol=1e-5)


def test_dead_row_keeps_its_prior_and_all_dead_raises(update, rng):
    prior, lik = _beliefs(rng, M=4, N=50)
    lik[2] = 0.0
    post, eta = update(prior, lik)
    np.testing.assert_allclose(np.asarray(post)[2], prior[2] / prior[2].sum(), atol=1e-6)
    assert np.asarray(eta)[2] == 0.0 and np.all(np.asarray(eta)[[0, 1, 3]] > 0)
    with pytest.raises(ValueError):
        update(prior, np.zeros_like(lik))                          # all-zero likelihood
    with pytest.raises(ValueError):
        update(prior, np.ones((4, 51), np.float32))                # shapes differ


def test_update_leaves_inputs_alone(update, rng):
    prior, lik = _beliefs(rng, M=3, N=40)
    p0, l0 = prior.copy(), lik.copy()
    update(prior, lik)
    np.testing.assert_array_equal(prior, p0, err_msg="the prior was changed in place")
    np.testing.assert_array_equal(lik, l0, err_msg="the likelihood was changed in place")


# -- 2. the low-variance resampler -----------------------------------------------------------
def _table_4_4(w, r):
    """Thrun's Table 4.4 as a loop (c_{m-1} <= U < c_m)."""
    M = len(w)
    out, i, c = [], 0, w[0]
    for k in range(M):
        u = r + k / M
        while u >= c and i < M - 1:
            i += 1
            c += w[i]
        out.append(i)
    return np.array(out)


def test_indices_shape_sorted_and_counts(resample, rng):
    for _ in range(100):
        M = int(rng.integers(1, 150))
        w = _marginals(rng, M)
        idx = np.asarray(resample(w, rng))
        assert idx.shape == (M,) and np.issubdtype(idx.dtype, np.integer)
        assert idx.min() >= 0 and idx.max() < M and np.all(np.diff(idx) >= 0)
        counts = np.bincount(idx, minlength=M)
        assert np.all(counts >= np.floor(M * w - 1e-9)) and np.all(counts <= np.ceil(M * w + 1e-9)), (
            "the pointers are 1/M apart: particle m is kept floor(M w_m) or ceil(M w_m) times")
        assert np.all(counts[w == 0] == 0), "a particle of marginal 0 was kept"


def test_tiny_and_huge_marginals(resample, rng):
    """Marginals are products of likelihoods: their scale means nothing."""
    w = _marginals(rng, 40)
    for scale in (1e-200, 1e-30, 1.0, 1e250):
        np.testing.assert_array_equal(resample(w * scale, np.random.default_rng(3)),
                                      resample(w, np.random.default_rng(3)))


def test_one_uniform_draw_and_table_4_4(resample, rng):
    for M in (1, 7, 64, 250):
        w = _marginals(rng, M)
        seed = int(rng.integers(2**31))
        mine, ref = np.random.default_rng(seed), np.random.default_rng(seed)
        idx = np.asarray(resample(w, mine))
        r = ref.random() / M
        assert mine.bit_generator.state == ref.bit_generator.state, (
            "draw exactly one uniform number (rng.random() / M) for all M pointers")
        np.testing.assert_array_equal(idx, _table_4_4(w, r))


def test_agrees_with_filterpy_and_library(resample, rng, monkeypatch):
    from filterpy.monte_carlo import resampling as filterpy_resampling

    for _ in range(30):
        M = int(rng.integers(2, 200))
        w = _marginals(rng, M)
        seed = int(rng.integers(2**31))
        offset = np.random.default_rng(seed).random()              # r M in [0, 1)
        monkeypatch.setattr(filterpy_resampling, "random", lambda: offset)
        theirs = filterpy_resampling.systematic_resample(w)        # positions (offset + k) / M
        mine = np.asarray(resample(w, np.random.default_rng(seed)))
        np.testing.assert_array_equal(mine, theirs)
        np.testing.assert_array_equal(mine, library.resample_by_marginals(
            w, np.random.default_rng(seed)))


def test_same_seed_same_indices_and_no_global_state(resample, rng):
    w = _marginals(rng, 30)
    np_state, py_state = np.random.get_state(), random.getstate()
    first = np.asarray(resample(w, 11))
    np.testing.assert_array_equal(resample(w, np.random.SeedSequence(11)), first)
    np.testing.assert_array_equal(resample(w, np.random.default_rng(11)), first)
    after = np.random.get_state()
    assert np_state[0] == after[0] and np.array_equal(np_state[1], after[1]), (
        "the global np.random state changed: use the rng argument")
    assert random.getstate() == py_state


@pytest.mark.parametrize("marginals", [
    [], [[0.5, 0.5]], [np.nan, 1.0], [np.inf, 1.0], [-1e-3, 1.0], [0.0, 0.0],
], ids=["empty", "2-D", "nan", "inf", "negative", "all-zero"])
def test_bad_marginals_raise(resample, marginals):
    with pytest.raises(ValueError):
        resample(np.asarray(marginals, dtype=float), np.random.default_rng(0))


# -- the chain ---------------------------------------------------------------------------------
def test_matching_histogram_wins(update, resample, rng):
    """Particles 0-4 are sure of the true orientation bin, 5-9 undecided, 10-14 sure of a
    wrong bin: the marginals rank them in that order, and resampling keeps the first most."""
    N, true_bin, wrong_bin = 120, 17, 80
    sure = np.full(N, 0.1 / (N - 1), np.float32)
    sure[true_bin] = 0.9
    wrong = np.roll(sure, wrong_bin - true_bin)
    prior = np.stack([sure] * 5 + [np.full(N, 1.0 / N, np.float32)] * 5 + [wrong] * 5)
    lik = np.full((15, N), 1e-3, np.float32)
    lik[:, true_bin - 1:true_bin + 2] = [0.5, 1.0, 0.5]          # the observation's peak
    lik *= rng.uniform(0.9, 1.1, size=(15, 1)).astype(np.float32)
    post, eta = update(prior, lik)
    eta = np.asarray(eta)
    assert eta[:5].min() > eta[5:10].max() and eta[5:10].min() > eta[10:].max(), eta
    counts = np.bincount(np.asarray(resample(eta, rng)), minlength=15)
    assert counts[:5].sum() > counts[5:10].sum() >= counts[10:].sum(), counts
    assert np.all(np.argmax(np.asarray(post)[:10], axis=1) == true_bin)
