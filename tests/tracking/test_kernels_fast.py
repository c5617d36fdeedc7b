"""The in-cache histogram kernels against scipy.ndimage and per-particle loops."""

import numpy as np
import pytest
from scipy import ndimage

from probrob.tracking import kernels as K
from probrob.tracking.histograms import BlurMethod, fused_bayes_rows


@pytest.fixture
def rng():
    return np.random.default_rng(11)


def _scipy_blur(h, k, shape):
    """Direct scipy.ndimage per axis: nearest (poles) in elevation, wrap in azimuth/in-plane."""
    x = h.reshape((-1,) + tuple(shape)).astype(np.float64)
    x = ndimage.correlate1d(x, k.astype(np.float64), axis=1, mode="nearest")
    x = ndimage.correlate1d(x, k.astype(np.float64), axis=2, mode="wrap")
    x = ndimage.correlate1d(x, k.astype(np.float64), axis=3, mode="wrap")
    x = x.reshape(h.shape)
    return x / x.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("shape", [(5, 6, 4), (13, 24, 24), (3, 8, 10), (1, 5, 7)])
@pytest.mark.parametrize("kernel", [K.gaussian_kernel(0.7), K.gaussian_kernel(1.3),
                                    np.array([0.2, 0.5, 0.3], np.float32)])
def test_shifted_blur_equals_scipy_ndimage(rng, shape, kernel):
    if kernel.size // 2 >= min(shape[1:]):
        pytest.skip("kernel wider than the grid")
    h = rng.dirichlet(np.ones(np.prod(shape)), size=3).astype(np.float32)
    want = _scipy_blur(h, kernel, shape)
    for method in BlurMethod:
        got = K.blur_histograms(h, kernel, shape, method=method)
        np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-9, err_msg=method.name)


def test_shifted_blur_with_floor_on_a_peaked_histogram(rng):
    shape = (7, 12, 12)
    N = int(np.prod(shape))
    h = np.zeros((2, N), np.float32)
    h[0, [0, 5, N - 1]] = [0.5, 0.3, 0.2]                   # poles and a wrapped corner
    h[1] = rng.dirichlet(np.full(N, 0.05))
    k = K.gaussian_kernel(0.7)
    want = (1 - 1e-3) * _scipy_blur(h, k, shape) + 1e-3 / N
    for method in BlurMethod:
        got = K.blur_histograms(h, k, shape, floor=1e-3, method=method)
        np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-10, err_msg=method.name)
        np.testing.assert_allclose(got.sum(axis=1), 1.0, rtol=1e-5)
    with pytest.raises(ValueError, match="floor"):
        K.blur_histograms(h, k, shape, floor=1.0)


def _loop_update(prior, sims, sigma, tops):
    """The filter's old path, one particle at a time: Phi per camera, product, Bayes."""
    post, log_eta = np.empty_like(prior), np.empty(prior.shape[0])
    for m in range(prior.shape[0]):
        log_lik = sum(K.log_rotation_likelihood(s[m:m + 1], sigma, top)
                      for s, top in zip(sims, tops))
        top = log_lik.max()
        p, eta = K.update_histograms(prior[m:m + 1], np.exp(log_lik - top))
        post[m], log_eta[m] = p[0], top + np.log(eta[0])
    return post, log_eta


@pytest.mark.parametrize("n_cameras", [1, 2, 3, 4])
def test_fused_update_equals_per_particle_loop(rng, n_cameras):
    M, N = 6, 400
    prior = rng.dirichlet(np.ones(N), size=M).astype(np.float32)
    sims = [rng.uniform(-0.3, 0.95, (M, N)).astype(np.float32) for _ in range(n_cameras)]
    tops = [float(s.max()) for s in sims]
    want_post, want_eta = _loop_update(prior, sims, 0.05, tops)
    work = [s.copy() for s in sims]
    log_eta = fused_bayes_rows(prior, work, 0.05, tops,
                               row_max=[s.max(axis=1) for s in sims])
    np.testing.assert_allclose(work[0], want_post, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(log_eta, want_eta, rtol=1e-6, atol=1e-6)
    for s, w in zip(sims[1:], work[1:]):                    # other cameras are read only
        np.testing.assert_array_equal(s, w)


def test_fused_update_single_camera_row_max_shortcut_is_exact(rng):
    M, N = 5, 300
    prior = rng.dirichlet(np.ones(N), size=M).astype(np.float32)
    s = rng.uniform(0.0, 0.9, (M, N)).astype(np.float32)
    a, b = s.copy(), s.copy()
    eta_a = fused_bayes_rows(prior, [a], 0.05, [float(s.max())], row_max=[s.max(axis=1)])
    eta_b = fused_bayes_rows(prior, [b], 0.05, [float(s.max())])
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(eta_a, eta_b)


def test_fused_update_keeps_a_dead_row_as_its_prior(rng):
    M, N = 3, 50
    prior = rng.dirichlet(np.ones(N), size=M).astype(np.float32)
    prior[1, :25] = 0
    prior[1] /= prior[1].sum()
    s = rng.uniform(0.0, 0.9, (M, N)).astype(np.float32)
    s[1, 25:] = -1e4                                       # exp underflows where prior > 0
    out = np.empty_like(prior)
    log_eta = fused_bayes_rows(prior, [s], 0.05, [0.9], out=out)
    assert log_eta[1] == -np.inf and np.all(np.isfinite(log_eta[[0, 2]]))
    np.testing.assert_allclose(out[1], prior[1], rtol=1e-6)


def test_marginal_accumulated_in_the_row_loop_equals_the_weighted_sum(rng):
    M, N = 7, 500
    prior = rng.dirichlet(np.ones(N), size=M).astype(np.float32)
    s = rng.uniform(0.0, 0.9, (M, N)).astype(np.float32)
    log_prior_w = rng.normal(0, 30, M)                      # wide: forces rescaling
    parts = [K.MarginalAccumulator(N, log_prior_w[:3]), K.MarginalAccumulator(N, log_prior_w[3:])]
    post = s.copy()
    log_eta = np.concatenate([
        fused_bayes_rows(prior[:3], [post[:3]], 0.05, [0.9], marginal=parts[0]),
        fused_bayes_rows(prior[3:], [post[3:]], 0.05, [0.9], marginal=parts[1])])
    log_w = log_prior_w + log_eta
    w = np.exp(log_w - log_w.max())
    want = (w[:, None] * post.astype(np.float64)).sum(axis=0)
    np.testing.assert_allclose(K.MarginalAccumulator.combine(parts), want / want.sum(),
                               rtol=1e-5, atol=1e-12)
    assert K.MarginalAccumulator.combine([K.MarginalAccumulator(N, log_prior_w)]) is None


def test_compiled_exp_matches_numpy_exp_on_the_clamped_range(rng):
    from probrob.tracking import jit
    edges = [0.0, -1e-30, -60.0, -87.0, -0.5 * np.log(2), -np.log(2)]
    x = np.concatenate([-rng.uniform(0, 87, 200_000), -rng.uniform(0, 1e-3, 1000),
                        edges]).astype(np.float32)
    got = np.empty_like(x)
    jit._exp_array(x, got)
    want = np.exp(x.astype(np.float64))
    np.testing.assert_allclose(got, want, rtol=3e-7, atol=0)
    nan = np.array([np.nan], np.float32)
    jit._exp_array(nan, nan)
    assert np.isnan(nan[0])                                  # NaN stays NaN


def test_fused_update_keeps_nan_similarities_nan(rng):
    M, N = 3, 64
    prior = rng.dirichlet(np.ones(N), size=M).astype(np.float32)
    s = rng.uniform(0.0, 0.9, (M, N)).astype(np.float32)
    s[1, 7] = np.nan
    for sims in ([s.copy()], [s.copy(), s.copy()]):
        log_eta = fused_bayes_rows(prior, sims, 0.05, [0.9] * len(sims),
                                   row_max=[np.nanmax(s, axis=1)] * len(sims))
        assert np.isnan(log_eta[1]) and np.all(np.isfinite(log_eta[[0, 2]]))


def test_compiled_exp_is_the_product_of_power_of_two_digits_bit_for_bit(rng):
    """exp(x) = e^r 2^n: the power of two built from exponent bits gives the same bits as the
    product by -n's binary digits (exact powers of two, one at a time) that it replaced."""
    from probrob.tracking import jit

    x = np.concatenate([-rng.uniform(0, 87, 100_000), [-0.0, -1e-30, -60.0, -87.0]])
    x = x.astype(np.float32)
    got = np.empty_like(x)
    jit._exp_array(x, got)
    m = (-np.floor(x * jit._LOG2E + np.float32(0.5))).astype(np.int64)
    assert m.min() == 0 and m.max() == 126
    e_r = got * np.ldexp(np.float32(1.0), m).astype(np.float32)    # exact: times 2^m
    assert np.all((e_r > 0.70) & (e_r < 1.42))                     # e^r, |r| <= ln 2 / 2
    want = e_r.astype(np.float32)
    for bit in range(7):                                           # the digit-by-digit product
        want = np.where(m & (1 << bit), want * np.float32(2.0 ** -(1 << bit)), want)
    assert np.array_equal(got.view(np.uint32), want.astype(np.float32).view(np.uint32))


def _lane_order_sum(p):
    """The float64 sum of float32 products in the order the update kernels fix: lane k = j
    mod 8 over the first n - n mod 8 bins, lanes combined pairwise, then the rest in turn."""
    n8 = p.size - p.size % 8 if p.size >= 8 else 0
    lanes = [0.0] * 8
    for j in range(n8):
        lanes[j % 8] += float(p[j])
    a = lanes
    eta = ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
    for j in range(n8, p.size):
        eta += float(p[j])
    return eta


@pytest.mark.parametrize("n", [5, 8, 1008, 2053, 4101])
def test_likelihood_kernels_sum_their_products_in_the_fixed_lane_order(rng, n):
    """Per bin the products exp(max(log L - best, lo)) P^- (to float32 rounding of exp), and
    eta' exactly the fixed-order sum of those products, whatever the chunking (a reordered
    sum moves eta' in its last bits, and with it every weight)."""
    from probrob.tracking import jit

    s = rng.uniform(-0.2, 0.95, n).astype(np.float32)
    prior = rng.random(n).astype(np.float32)
    prior /= prior.sum()
    top, scale = np.float32(0.95), np.float32(-0.5 / (0.05 * 0.95) ** 2)
    best = np.float32(scale * (s.max() - top) ** 2)
    L = s.copy()
    eta = jit.likelihood_times_prior(L, prior, scale, top, best, np.float32(-60.0))
    log_l = np.maximum(scale * (s.astype(np.float64) - top) ** 2 - best, -60.0)
    np.testing.assert_allclose(L, np.exp(log_l) * prior, rtol=3e-5, atol=0)   # x ~ 60 in f32
    assert eta == _lane_order_sum(L)
    x = (scale * (s - top) ** 2).astype(np.float32)
    X = x.copy()
    eta2 = jit.exp_times_prior(X, prior, np.float32(x.max()), np.float32(-60.0))
    np.testing.assert_allclose(X, np.exp(np.maximum(x - x.max(), -60.0)) * prior, rtol=3e-5)
    assert eta2 == _lane_order_sum(X)


def test_three_camera_log_likelihood_is_the_two_pass_one_bit_for_bit(rng):
    """log_likelihood3 (one pass) gives the bits of log_likelihood2 + add_log_likelihood."""
    from probrob.tracking import jit

    for n in (7, 1008, 4103):
        s = [rng.uniform(-0.3, 0.95, n).astype(np.float32) for _ in range(3)]
        tops = [np.float32(t) for t in rng.uniform(0.8, 0.99, 3)]
        sc = [np.float32(-0.5 / (0.05 * t) ** 2) for t in tops]
        a, b = s[0].copy(), s[0].copy()
        jit.log_likelihood2(a, s[1], sc[0], tops[0], sc[1], tops[1])
        best_a = jit.add_log_likelihood(a, s[2], sc[2], tops[2])
        best_b = jit.log_likelihood3(b, s[1], s[2], sc[0], tops[0], sc[1], tops[1], sc[2], tops[2])
        assert best_a == best_b
        assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
