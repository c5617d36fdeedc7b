"""Kernels of the multi-view RBPF against per-element loops and hand-made cases."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core import LikelihoodUnderflowError
from probrob.core.se3 import make_transform
from probrob.tracking import kernels as K
from probrob.tracking.rotations import RotationGrid

GRID = RotationGrid(30.0)


@pytest.fixture
def rng():
    return np.random.default_rng(5)


def smooth_codebook(grid, d, rng):
    """Random smooth embeddings over the grid: c_j = W [vec R_j, 1] (+ small noise)."""
    W = rng.normal(size=(10, d))
    feats = np.concatenate([grid.matrices().reshape(-1, 9), np.ones((grid.n_rotations, 1))], 1)
    return K.normalize_rows(feats @ W + 0.01 * rng.normal(size=(grid.n_rotations, d)))


def test_cosine_similarity_vectorised_equals_loop(rng):
    codes = rng.normal(size=(7, 16))
    book = rng.normal(size=(50, 16))
    s = K.cosine_similarity(codes, book)
    loop = np.array([[f @ c / (np.linalg.norm(f) * np.linalg.norm(c)) for c in book]
                     for f in codes])
    np.testing.assert_allclose(s, loop, atol=1e-5)
    assert s.dtype == np.float32 and s.shape == (7, 50)
    np.testing.assert_allclose(K.cosine_similarity(codes[0], book)[0], loop[0], atol=1e-5)
    unit = K.normalize_rows(book)
    np.testing.assert_allclose(K.cosine_similarity(codes, unit, codebook_normalized=True), s,
                               atol=1e-6)
    with pytest.raises(ValueError, match="codebook"):
        K.cosine_similarity(codes, book[:, :5])
    with pytest.raises(ValueError, match="non-zero"):
        K.cosine_similarity(np.zeros((1, 16)), book)


def test_rotation_likelihood_is_poserbpf_mapping(rng):
    s = rng.uniform(0.2, 0.9, (4, 30)).astype(np.float32)
    sigma = 0.05
    lik = K.rotation_likelihood(s, sigma)
    expected = np.exp(-(s / s.max() - 1) ** 2 / (2 * sigma ** 2))
    np.testing.assert_allclose(lik, expected, rtol=1e-4, atol=1e-12)
    assert lik.max() == pytest.approx(1.0)
    np.testing.assert_allclose(K.log_rotation_likelihood(s, sigma, s_max=2.0),
                               -(s / 2.0 - 1) ** 2 / (2 * sigma ** 2), rtol=1e-5)
    with pytest.raises(LikelihoodUnderflowError, match="all-zero"):
        K.log_rotation_likelihood(np.zeros((2, 3), np.float32), sigma)
    with pytest.raises(ValueError, match="sigma"):
        K.rotation_likelihood(s, 0.0)


def test_observation_likelihood_is_the_sum_over_the_codebook(rng):
    lik = rng.uniform(size=(5, 40)).astype(np.float32)
    h = rng.dirichlet(np.ones(40), size=5).astype(np.float32)
    np.testing.assert_allclose(K.observation_likelihood(lik), lik.sum(1), rtol=1e-6)
    np.testing.assert_allclose(K.observation_likelihood(lik, h), (lik * h).sum(1), rtol=1e-5)
    with pytest.raises(LikelihoodUnderflowError, match="all-zero"):
        K.observation_likelihood(np.zeros((3, 4)))


def test_update_histograms_is_bayes_rule(rng):
    lik = rng.uniform(size=(3, 20)).astype(np.float32)
    h = rng.dirichlet(np.ones(20), size=3).astype(np.float32)
    post, eta = K.update_histograms(h, lik)
    np.testing.assert_allclose(eta, (lik * h).sum(1), rtol=1e-5)
    np.testing.assert_allclose(post, lik * h / eta[:, None], rtol=1e-5)
    lik[1] = 0.0                                   # one particle sees nothing: keeps its prior
    post, eta = K.update_histograms(h, lik)
    assert eta[1] == 0
    np.testing.assert_allclose(post[1], h[1], rtol=1e-6)
    with pytest.raises(LikelihoodUnderflowError, match="all-zero"):
        K.update_histograms(h, np.zeros_like(lik))


def test_fusion_is_the_product_over_cameras(rng):
    a, b = (np.log(rng.uniform(0.1, 1, (3, 8))).astype(np.float32) for _ in range(2))
    np.testing.assert_allclose(np.exp(K.fuse_log_likelihoods([a, b])), np.exp(a) * np.exp(b),
                               rtol=1e-5)
    with pytest.raises(ValueError, match="shape"):
        K.fuse_log_likelihoods([a, b[:, :4]])


def test_multi_view_fusion_sharpens_the_histogram(rng):
    """Two cameras seeing the same orientation (differently rotated) give a histogram more
    peaked at the truth than either alone."""
    g = RotationGrid(30.0)
    book = smooth_codebook(g, 24, rng)
    truth = 345
    noise = [rng.normal(0, 0.25, 24) for _ in range(2)]
    logs = [K.log_rotation_likelihood(K.cosine_similarity(book[truth] + n, book), 0.1)
            for n in noise]
    entropy = []
    for lg in (logs[0], logs[1], K.fuse_log_likelihoods(logs)):
        p = np.exp(lg[0].astype(np.float64))
        p /= p.sum()
        entropy.append(-(p * np.log(p + 1e-300)).sum())
    assert entropy[2] < min(entropy[:2])
    fused = np.exp(K.fuse_log_likelihoods(logs)[0].astype(np.float64))
    single = np.exp(logs[0][0].astype(np.float64))
    assert fused[truth] / fused.sum() > single[truth] / single.sum()


def _blur_loop(h, k, shape):
    n_e, n_a, n_i = shape
    r = len(k) // 2
    x = h.reshape(n_e, n_a, n_i)
    out = np.zeros_like(x, dtype=np.float64)
    for e in range(n_e):
        for a in range(n_a):
            for i in range(n_i):
                acc = 0.0
                for p in range(-r, r + 1):
                    for q in range(-r, r + 1):
                        for s in range(-r, r + 1):
                            ee = min(max(e + p, 0), n_e - 1)
                            acc += (k[p + r] * k[q + r] * k[s + r]
                                    * x[ee, (a + q) % n_a, (i + s) % n_i])
                out[e, a, i] = acc
    out = out.reshape(-1)
    return out / out.sum()


@pytest.mark.parametrize("sigma", [0.6, 1.2])
def test_separable_blur_equals_direct_loop(rng, sigma):
    shape = (5, 6, 4)
    h = rng.dirichlet(np.ones(np.prod(shape)), size=2).astype(np.float32)
    k = K.gaussian_kernel(sigma)
    got = K.blur_histograms(h, k, shape)
    for m in range(2):
        np.testing.assert_allclose(got[m], _blur_loop(h[m], k, shape), rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(got.sum(1), 1.0, rtol=1e-5)
    with pytest.raises(ValueError, match="kernel"):
        K.blur_histograms(h, [0.5, 0.5], shape)


def test_blur_wraps_in_azimuth_and_inplane_not_elevation():
    shape = (5, 6, 4)
    h = np.zeros((1, 120), np.float32)
    h[0, np.ravel_multi_index((0, 0, 0), shape)] = 1.0
    out = K.blur_histograms(h, [0.25, 0.5, 0.25], shape).reshape(shape)
    assert out[0, 5, 0] > 0 and out[0, 0, 3] > 0          # wrapped neighbours
    assert out[4, 0, 0] == 0                               # no wrap over the poles
    assert out[0, 0, 0] > out[1, 0, 0] > 0


def test_marginal_weight_resampling_counts(rng):
    eta = np.array([0.5, 0.0, 0.3, 0.2, 1e-3])
    M = len(eta)
    for seed in range(20):
        idx = K.resample_by_marginals(eta, seed)
        counts = np.bincount(idx, minlength=M)
        w = eta / eta.sum()
        assert np.all((counts == np.floor(M * w)) | (counts == np.ceil(M * w)))  # low variance
        assert counts[1] == 0
    idx_big = K.resample_by_marginals(np.arange(1.0, 101.0), 3)
    np.testing.assert_allclose(np.bincount(idx_big, minlength=100).mean(), 1.0)


def test_translation_expectation_switches_mean_and_max(rng):
    uni = rng.normal([0.1, 0.2, 1.0], 0.01, (200, 3))
    w = np.ones(200)
    e = K.translation_expectation(uni, w)
    assert e.unimodal
    np.testing.assert_allclose(e.value, uni.mean(0))
    bi = np.concatenate([rng.normal([0, 0, 1.0], 0.01, (100, 3)),
                         rng.normal([0.3, 0, 1.0], 0.01, (100, 3))])
    wb = np.ones(200)
    wb[17] = 5.0                                            # the most probable particle
    e = K.translation_expectation(bi, wb)
    assert not e.unimodal
    np.testing.assert_allclose(e.value, bi[17])
    e = K.translation_expectation(bi[:3], np.ones(3))      # too few: mean
    assert e.unimodal


def _peaked_histogram(grid, centers, width_deg):
    ang = np.zeros(grid.n_rotations)
    for c in centers:
        d = (grid.rotations().inv() * grid.rotations(c)).magnitude()
        ang += np.exp(-0.5 * (np.rad2deg(d) / width_deg) ** 2)
    return ang / ang.sum()


def test_orientation_expectation_mean_if_unimodal_max_otherwise():
    g = RotationGrid(15.0)
    c = int(g.index(6, 3, 4))
    p = _peaked_histogram(g, [c], 12.0)
    e = K.orientation_expectation(p, g.matrices(), 20, cell_rad=g.step_rad)
    assert e.unimodal
    err = np.rad2deg((e.rotation.inv() * g.rotations(c)).magnitude())
    assert err < 3.0                                        # the weighted average of the peak
    far = int(g.index(6, 15, 16))
    p2 = _peaked_histogram(g, [c], 12.0) + 1.05 * _peaked_histogram(g, [far], 12.0)
    e2 = K.orientation_expectation(p2 / p2.sum(), g.matrices(), 20, cell_rad=g.step_rad)
    assert not e2.unimodal
    np.testing.assert_allclose((e2.rotation.inv() * g.rotations(far)).magnitude(), 0, atol=1e-9)


def test_temporal_fusion_cases():
    g = RotationGrid(15.0)
    c = int(g.index(6, 3, 4))
    exp = K.orientation_expectation(_peaked_histogram(g, [c], 12.0), g.matrices(), 20,
                                      cell_rad=g.step_rad)
    Rc = g.rotations(c)
    kw = dict(a_prev=0.5, r_thresh=np.deg2rad(30), p_thres=0.5)
    f = K.temporal_fusion(exp, g.matrices(), None, **kw)
    assert f.case is K.FusionCase.NO_PREVIOUS
    near = Rc * Rotation.from_rotvec([0, 0, np.deg2rad(10)])
    f = K.temporal_fusion(exp, g.matrices(), near, **kw)
    assert f.case is K.FusionCase.FUSED_MEAN
    # halfway between the previous and the current expectation (a_prev = a_t = 0.5)
    assert abs((f.rotation.inv() * near).magnitude()
               - (f.rotation.inv() * exp.rotation).magnitude()) < np.deg2rad(0.5)
    far = Rc * Rotation.from_rotvec([np.pi / 2, 0, 0])
    f = K.temporal_fusion(exp, g.matrices(), far, **kw)
    assert f.case is K.FusionCase.MEAN and f.consistent_fraction < 0.5
    multi = K.OrientationExpectation(exp.rotation, exp.best_bins, exp.best_mass, False, 0.0)
    f = K.temporal_fusion(multi, g.matrices(), far, **kw)
    assert f.case is K.FusionCase.MAX
    f = K.temporal_fusion(multi, g.matrices(), near, **kw)
    assert f.case is K.FusionCase.FUSED_CONSISTENT
    with pytest.raises(ValueError, match="a_prev"):
        K.temporal_fusion(exp, g.matrices(), near, a_prev=1.5, r_thresh=0.1, p_thres=0.5)


def test_transform_chains_agree(rng):
    """With consistent poses the external-camera chain equals the robot-camera chain."""
    T_w_ce = make_transform(Rotation.random(rng=rng), rng.normal(size=3))
    T_w_cr0 = make_transform(Rotation.random(rng=rng), rng.normal(size=3))
    T_w_cr1 = make_transform(Rotation.random(rng=rng), rng.normal(size=3))
    T_cr0_o = make_transform(Rotation.random(rng=rng), rng.normal(size=3))
    T_o0_o1 = make_transform(Rotation.from_rotvec([0, 0, 0.1]), [0.01, 0, 0])
    inv = np.linalg.inv
    robot = K.propagate_robot_camera(T_cr0_o, inv(T_w_cr1) @ T_w_cr0, T_o0_o1)
    external = K.propagate_external_camera(T_cr0_o, inv(T_w_cr0) @ T_w_ce,
                                           inv(T_w_cr1) @ T_w_ce, None, T_o0_o1)
    np.testing.assert_allclose(robot, external, atol=1e-12)
    truth = inv(T_w_cr1) @ T_w_cr0 @ T_cr0_o @ T_o0_o1
    np.testing.assert_allclose(robot, truth, atol=1e-12)
    with pytest.raises(ValueError):
        K.propagate_robot_camera(T_cr0_o, np.diag([1.0, 1, 2, 1]))


def test_sample_mixture_one_component_per_camera(rng):
    means = np.array([[0, 0, 1.0], [0.5, 0, 1.0]])
    covs = np.stack([np.eye(3) * 1e-4] * 2)
    x, comp = K.sample_mixture(means, covs, [0.25, 0.75], 400, rng)
    assert np.bincount(comp).tolist() == [100, 300]
    for i in range(2):
        np.testing.assert_allclose(x[comp == i].mean(0), means[i], atol=3e-3)
        np.testing.assert_allclose(x[comp == i].std(0), 0.01, rtol=0.2)


def test_bayes_rows_equals_update_histograms(rng):
    lik = rng.uniform(size=(4, 30)).astype(np.float32)
    lik[2] = 0
    h = rng.dirichlet(np.ones(30), size=4).astype(np.float32)
    post, eta = K.update_histograms(h, lik)
    work = lik.copy()
    np.testing.assert_allclose(K.bayes_rows(h, work), eta, rtol=1e-6)
    np.testing.assert_allclose(work, post, rtol=1e-6)
