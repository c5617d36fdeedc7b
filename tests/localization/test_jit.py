"""The compiled localization loops against independent simple references (small inputs)."""

from __future__ import annotations

import platform

import numpy as np
import pytest
import scipy.sparse as sp

from probrob.localization.beliefs import PoseGridBelief
from probrob.localization.kernels import (ObservationKernel, belief_predict_linear,
                                          belief_step_linear, belief_update_dense,
                                          log_observation, observation_likelihood)
from probrob.localization.space_model import EigenspaceModel


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def _random_T(rng, n, per_row=4):
    T = np.zeros((n, n))
    for s in range(n):
        T[s, rng.choice(n, per_row, replace=False)] = rng.random(per_row) + 0.1
    return T / T.sum(axis=1, keepdims=True)


def test_belief_step_linear_matches_dense_log_form(rng):
    n = 30
    T = _random_T(rng, n)
    b = rng.dirichlet(np.ones(n))
    o = rng.uniform(0.1, 3.0, n)
    got = belief_step_linear(b, sp.csr_matrix(T), o)
    with np.errstate(divide="ignore"):
        ref = belief_update_dense(np.log(b), np.log(T.T), np.log(o))    # log form, dense
    np.testing.assert_allclose(np.log(got), ref, atol=1e-12)
    assert got.sum() == pytest.approx(1.0, abs=1e-15)


def test_linear_kernels_match_a_per_state_loop(rng):
    n = 25
    T = _random_T(rng, n, 3)
    b = rng.dirichlet(np.ones(n))
    b[[2, 5]] = 0.0                                    # zero states are skipped
    loop = np.array([sum(T[s2, s] * b[s2] for s2 in range(n)) for s in range(n)])
    np.testing.assert_allclose(belief_predict_linear(b, sp.csr_matrix(T)), loop / loop.sum(),
                               rtol=1e-14)
    # same summation order as scipy's T.T @ b: equal bit for bit
    Tc = sp.csr_matrix(T)
    pred = belief_predict_linear(b, Tc) * (Tc.T @ b).sum()
    np.testing.assert_allclose(pred, Tc.T @ b, rtol=1e-15)
    # a dense matrix takes numpy's product
    np.testing.assert_allclose(belief_predict_linear(b, T), loop / loop.sum(), rtol=1e-14)


def test_linear_kernels_reject_bad_input(rng):
    T = sp.csr_matrix(_random_T(rng, 5))
    with pytest.raises(ValueError, match="belief"):
        belief_step_linear(np.array([0.2, -0.1, 0.3, 0.3, 0.3]), T, np.ones(5))
    with pytest.raises(ValueError, match="likelihood"):
        belief_step_linear(np.full(5, 0.2), T, np.array([1, 1, np.nan, 1, 1.0]))
    with pytest.raises(ValueError, match="zero likelihood"):
        belief_step_linear(np.full(5, 0.2), T, np.zeros(5))
    with pytest.raises(ValueError, match="belief"):
        belief_step_linear(np.full(4, 0.25), T, np.ones(4))


@pytest.mark.parametrize("kernel, scale", [(ObservationKernel.INVERSE, None),
                                           (ObservationKernel.GAUSSIAN, 0.4),
                                           (ObservationKernel.SOFTMAX, 0.2)])
def test_observation_likelihood_is_exp_of_the_log_form(rng, kernel, scale):
    d = rng.uniform(0.0, 2.0, 40)
    d[[3, 9]] = np.inf                                 # states without an image
    d[4] = 0.0                                         # clipped at d_min
    o = observation_likelihood(d, kernel, scale)
    log_o = log_observation(d, kernel, scale)
    np.testing.assert_allclose(np.log(o) - np.log(o).max(), log_o - log_o.max(), atol=1e-12)


def test_observation_likelihood_rejects_nan_and_negative():
    with pytest.raises(ValueError, match="NaN"):
        observation_likelihood(np.array([1.0, np.nan]), ObservationKernel.INVERSE)
    with pytest.raises(ValueError, match="non-negative"):
        observation_likelihood(np.array([1.0, -1.0]), ObservationKernel.INVERSE)


@pytest.mark.parametrize("k", [3, 5, 16, 17, 30, 37])
def test_eigenspace_distances_equal_the_numpy_form(rng, k):
    n_pix = 40
    V = np.linalg.qr(rng.standard_normal((n_pix, k)))[0].T
    W = rng.standard_normal((60, k)).astype(np.float32)
    model = EigenspaceModel((5, 8), np.zeros(n_pix), V, W, np.arange(60), 60)
    w = rng.standard_normal(k).astype(np.float32)
    diff = model.weights - w
    ref = np.sqrt(np.einsum("ij,ij->i", diff, diff)).astype(np.float64)
    np.testing.assert_allclose(model.distances_from_weights(w), ref, rtol=1e-6)
    loop = [np.sqrt(sum(float(x) ** 2 for x in row)) for row in diff]   # float64 loop
    np.testing.assert_allclose(model.distances_from_weights(w), loop, rtol=1e-6)
    if platform.machine().lower() in ("x86_64", "amd64"):    # numpy's SSE einsum: same bits
        np.testing.assert_array_equal(model.distances_from_weights(w), ref)


def test_linear_belief_is_the_same_distribution_as_the_log_one(rng):
    n = 48
    centers = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 5, n),
                               rng.choice(np.arange(8) * np.pi / 4, n)])
    centers.setflags(write=False)
    p = rng.dirichlet(np.ones(n))
    lin = PoseGridBelief.from_probabilities(p, centers, 0.5)
    ref = PoseGridBelief(np.log(p), centers, 0.5)
    assert lin.map_index() == ref.map_index()
    np.testing.assert_allclose(lin.cov(), ref.cov(), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(lin.log_p, ref.log_p, atol=1e-12)
    np.testing.assert_allclose(lin.mean(), ref.mean(), atol=1e-12)
    assert lin.log_prob(centers[3]) == pytest.approx(ref.log_prob(centers[3]), abs=1e-12)
    assert lin.mass(5) == pytest.approx(ref.mass(5), rel=1e-12)
    with pytest.raises(AttributeError):
        lin.not_an_attribute


def test_linear_estimator_step_equals_the_log_space_numpy_step():
    from probrob.localization import bench
    from probrob.localization.pomdp import POMDPLocalizer
    from probrob.localization.states import Action

    space, model, _, _ = bench.synthetic_problem(5, 4)
    rng = np.random.default_rng(2)
    n_pix, k = 48, 6
    V = np.linalg.qr(rng.standard_normal((n_pix, k)))[0].T
    sm = EigenspaceModel((6, 8), np.zeros(n_pix), V,
                         0.3 * rng.standard_normal((space.n_states, k)),
                         np.arange(space.n_states), space.n_states)
    images = rng.integers(0, 256, (4, 6, 8), dtype=np.uint8)
    est = POMDPLocalizer(space, model, sm).reset()
    log_step = bench._log_space_step(space, model, sm)
    for im in images:                               # four steps, each form on its own belief
        center, cov, mass = log_step(im)
        e = est.step(Action.FORWARD, im)
        np.testing.assert_array_equal(e.state, center)
        np.testing.assert_allclose(e.cov, cov, rtol=1e-9, atol=1e-14)
        assert e.info["probability"] == pytest.approx(mass, rel=1e-9)


def test_ell_product_equals_scipy_bit_for_bit(rng):
    from probrob.localization.ell import EllMatrix

    n = 40
    T = np.zeros((n, n))
    for s, k in ((s, k) for s in range(n) for k in (-1, 0, 2, 5)):      # a band, wrapped
        T[s, (s + k) % n] = rng.random() + 0.1
    T[7, :] = 0.0
    T[7, 7] = 1.0                                                       # a shorter row
    m = sp.csr_matrix(T / T.sum(axis=1, keepdims=True))
    ell = EllMatrix.from_matrix(m)
    assert ell is not None and ell.indices.shape[1] % 6 == 0
    b = rng.dirichlet(np.ones(n))
    assert np.array_equal(ell.transposed_matvec(b), m.T @ b)
    o = rng.uniform(0.1, 2.0, n)
    assert np.array_equal(belief_step_linear(b, ell, o), belief_step_linear(b, m, o))
    assert EllMatrix.from_matrix(sp.csr_matrix(rng.random((20, 20)))) is None   # rows of 20


def test_transition_model_fast_matrix_is_the_same_matrix():
    from probrob.localization.bench import synthetic_problem

    space, model, _, _ = synthetic_problem(4, 5)
    b = np.random.default_rng(1).dirichlet(np.ones(space.n_states))
    for a in ("forward", "turn_left", "turn_right"):
        fast = model.fast_matrix(a)
        assert not sp.issparse(fast)
        assert np.array_equal(fast.transposed_matvec(b), model.matrix(a).T @ b)
