"""Grading tests of the point_to_plane_step exercise.

Run by ``probrob exercise check point_to_plane_step DIR`` (the student's
``DIR/point_to_plane_step.py``) and by CI on the reference. ``exercise_impl`` is the function
under test; it is held to probrob's :func:`probrob.cooperative.kernels.point_to_plane_update`,
to a step computed here from a numerical Jacobian with ``scipy.linalg.lstsq`` and
``scipy.linalg.expm``, and to the ICP it plugs into.
"""

import numpy as np
import pytest
from scipy.linalg import expm, lstsq

from probrob.cooperative import BidirectionalICP, DepthFrame
from probrob.cooperative.kernels import point_to_plane_update as library_update
from probrob.cooperative.synthetic import (add_depth_noise, default_room, intrinsics, look_at,
                                           punch_holes, render)
from probrob.core.se3 import invert


# the six generators, written out independently of probrob.cooperative.kernels
G = np.zeros((6, 4, 4))
G[0, 0, 3] = G[1, 1, 3] = G[2, 2, 3] = 1.0
G[3, 1, 2], G[3, 2, 1] = -1.0, 1.0
G[4, 0, 2], G[4, 2, 0] = 1.0, -1.0
G[5, 0, 1], G[5, 1, 0] = -1.0, 1.0


@pytest.fixture
def step(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260914)


def _exp(alpha):
    return expm(np.einsum("k,kij->ij", alpha, G))          # exp(sum_k alpha_k G_k)


def _random_pose(rng, t=1.0, angle=0.6):
    axis = rng.normal(size=3)
    return _exp(np.r_[rng.uniform(-t, t, 3), angle * axis / np.linalg.norm(axis)])


def _problem(rng, m=120, noise=0.0):
    """Points on three non-parallel planes seen by a; the truth M_true; q = M_true^-1 p."""
    normals_a = np.array([[0.0, 0.0, -1.0], [0.8, 0.0, -0.6], [0.0, -0.7, -0.714]])
    normals_a /= np.linalg.norm(normals_a, axis=1, keepdims=True)
    plane = rng.integers(0, 3, m)
    p = rng.uniform(-1, 1, (m, 3)) + [0.0, 0.0, 3.0]
    offset = np.sum(normals_a[plane] * (p - [0.0, 0.0, 3.0]), axis=1)
    p -= offset[:, None] * normals_a[plane]                       # project onto the planes
    n_a = normals_a[plane]
    M_true = _random_pose(rng)
    T_ba = invert(M_true)
    q = p @ T_ba[:3, :3].T + T_ba[:3, 3]
    n_b = n_a @ T_ba[:3, :3].T                                   # the same planes in b's frame
    if noise:
        p = p + rng.normal(0, noise, p.shape)
    w = rng.uniform(0.2, 1.0, m)
    return p, q, n_a, n_b, w, M_true


def _moved(M, q):
    return q @ M[:3, :3].T + M[:3, 3]


def _cost(M, p, q, n, w):
    return float(np.sum(w * np.sum(n * (_moved(M, q) - p), axis=1) ** 2))


def _numerical_step(M, p, q, w, n_a=None, n_b=None, h=1e-6):
    """GN step from a central-difference Jacobian of r(alpha), solved by scipy's lstsq.

    a's plane (n_a given): r(alpha) = n_a . (exp(alpha.G) M q - p);
    b's plane (n_b given): r(alpha) = (R(alpha) n_b) . (exp(alpha.G) M q - p), R(alpha) the
    rotation of exp(alpha.G) M -- the normal moves with the pose.
    """
    def r(alpha):
        Ma = _exp(alpha) @ M
        n = n_a if n_a is not None else n_b @ Ma[:3, :3].T
        return np.sum(n * (_moved(Ma, q) - p), axis=1)

    J = np.stack([(r(h * e) - r(-h * e)) / (2 * h) for e in np.eye(6)], axis=1)
    s = np.sqrt(w)
    alpha = lstsq(J * s[:, None], -s * r(np.zeros(6)))[0]
    return _exp(alpha) @ M


def _perturbed(rng, M_true, t=0.05, angle_deg=3.0):
    axis = rng.normal(size=3)
    d = rng.normal(size=3)
    return _exp(np.r_[t * d / np.linalg.norm(d),
                      np.deg2rad(angle_deg) * axis / np.linalg.norm(axis)]) @ M_true


def test_result_is_rigid(step, rng):
    p, q, n_a, _, w, M_true = _problem(rng, noise=0.005)
    M = _perturbed(rng, M_true)
    out = np.asarray(step(M, p, q, n_a, _moved(M, q), w))
    assert out.shape == (4, 4)
    np.testing.assert_allclose(out[:3, :3].T @ out[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(out[:3, :3]), 1.0, atol=1e-12)
    np.testing.assert_allclose(out[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12)


def test_agrees_with_probrob_kernel(step, rng):
    for _ in range(10):
        p, q, n_a, n_b, w, M_true = _problem(rng, m=int(rng.integers(20, 200)), noise=0.01)
        M = _perturbed(rng, M_true, 0.1, 6.0)
        n_rot = n_b @ M[:3, :3].T                                      # b's plane in a
        for n, x in ((n_a, _moved(M, q)), (n_rot, p)):
            np.testing.assert_allclose(step(M, p, q, n, x, w), library_update(M, p, q, n, x, w),
                                       rtol=1e-10, atol=1e-12)


def test_agrees_with_numerical_jacobian_on_a_planes(step, rng):
    """x = M q: the plane is a's and stays put."""
    for _ in range(5):
        p, q, n_a, _, w, M_true = _problem(rng, noise=0.01)
        M = _perturbed(rng, M_true, 0.08, 5.0)
        np.testing.assert_allclose(step(M, p, q, n_a, _moved(M, q), w),
                                   _numerical_step(M, p, q, w, n_a=n_a), atol=1e-7)


def test_agrees_with_numerical_jacobian_on_b_planes(step, rng):
    """x = p, n = R n_b: the plane is b's, rotated into a, and moves with M."""
    for _ in range(5):
        p, q, _, n_b, w, M_true = _problem(rng, noise=0.01)
        M = _perturbed(rng, M_true, 0.08, 5.0)
        np.testing.assert_allclose(step(M, p, q, n_b @ M[:3, :3].T, p, w),
                                   _numerical_step(M, p, q, w, n_b=n_b), atol=1e-7)


def test_pure_translation_error_is_corrected_in_one_step(step, rng):
    """r_i = n_i . delta is linear in the translation: alpha = (-delta, 0) solves it exactly."""
    p, q, n_a, _, w, M_true = _problem(rng)
    M = _exp(np.r_[0.07, -0.04, 0.05, 0.0, 0.0, 0.0]) @ M_true
    np.testing.assert_allclose(step(M, p, q, n_a, _moved(M, q), w), M_true, atol=1e-12)


def test_zero_residual_leaves_the_pose(step, rng):
    p, q, n_a, n_b, w, M_true = _problem(rng)
    np.testing.assert_allclose(step(M_true, p, q, n_a, _moved(M_true, q), w), M_true,
                               atol=1e-12)
    np.testing.assert_allclose(step(M_true, p, q, n_b @ M_true[:3, :3].T, p, w), M_true,
                               atol=1e-12)


def test_step_reduces_the_cost_and_iterations_converge(step, rng):
    p, q, n_a, _, w, M_true = _problem(rng, noise=0.003)
    M = _perturbed(rng, M_true, 0.1, 5.0)
    costs = [_cost(M, p, q, n_a, w)]
    for _ in range(6):
        M = np.asarray(step(M, p, q, n_a, _moved(M, q), w))
        costs.append(_cost(M, p, q, n_a, w))
    assert costs[1] < 0.1 * costs[0], f"the first step should remove most of the cost: {costs}"
    assert np.all(np.diff(costs) <= 1e-15 + 1e-9 * costs[0]), f"the cost went up: {costs}"
    # noise-free correspondences: Gauss-Newton reaches the truth
    p, q, n_a, _, w, M_true = _problem(rng)
    M = _perturbed(rng, M_true, 0.1, 5.0)
    for _ in range(6):
        M = np.asarray(step(M, p, q, n_a, _moved(M, q), w))
    np.testing.assert_allclose(M, M_true, atol=1e-10)


def test_weights_scale_and_zero_weight_drops_a_pair(step, rng):
    p, q, n_a, _, w, M_true = _problem(rng, noise=0.01)
    M = _perturbed(rng, M_true)
    x = _moved(M, q)
    base = np.asarray(step(M, p, q, n_a, x, w))
    np.testing.assert_allclose(step(M, p, q, n_a, x, 37.0 * w), base, atol=1e-12)
    w0 = w.copy()
    w0[:10] = 0.0
    np.testing.assert_allclose(step(M, p, q, n_a, x, w0),
                               step(M, p[10:], q[10:], n_a[10:], x[10:], w[10:]), atol=1e-12)
    assert not np.allclose(step(M, p, q, n_a, x, w0), base, atol=1e-9), "weights were ignored"


def test_single_plane_or_zero_weights_give_none(step, rng):
    p, q, n_a, _, w, M_true = _problem(rng)
    M = _perturbed(rng, M_true)
    on_one = np.flatnonzero(np.all(np.isclose(n_a, n_a[0]), axis=1))
    sub = (p[on_one], q[on_one], n_a[on_one], _moved(M, q[on_one]), w[on_one])
    assert step(M, *sub) is None, "one plane does not fix all six motions: expected None"
    assert step(M, p, q, n_a, _moved(M, q), np.zeros_like(w)) is None, "zero weights: None"


def test_inputs_not_changed(step, rng):
    p, q, n_a, _, w, M_true = _problem(rng, noise=0.01)
    M = _perturbed(rng, M_true)
    x = _moved(M, q)
    saved = [a.copy() for a in (M, p, q, n_a, x, w)]
    step(M, p, q, n_a, x, w)
    for a, b, name in zip((M, p, q, n_a, x, w), saved, ("M", "p", "q", "n", "x", "w")):
        np.testing.assert_array_equal(a, b, err_msg=f"{name} was modified in place")


def test_inside_bidirectional_icp(step):
    """Your step as the update of the paper's ICP: two noisy views align to < 1 cm, 0.5 deg."""
    K = intrinsics(96, 72)
    views = [render(default_room(), look_at(e, t), K, 96, 72)
             for e, t in (([-1.5, -0.5, 1.3], [2.0, 0.2, 0.6]), ([-1.0, -1.6, 1.1], [1.8, 0.0, 0.5]))]
    gen = np.random.default_rng(5)
    fa, fb = (DepthFrame.from_depth(punch_holes(add_depth_noise(v.depth, gen), gen, 0.03), K)
              for v in views)
    M = invert(views[0].T_world_camera) @ views[1].T_world_camera
    M0 = _exp(np.array([0.03, -0.02, 0.02, 0.02, -0.02, 0.015])) @ M
    result = BidirectionalICP(n_samples=800, gauss_newton_update=step).align(fa, fb, M0, rng=1)
    assert result.T is not None, f"ICP failed: {result.reason}"
    E = invert(M) @ result.T
    angle = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    assert np.linalg.norm(E[:3, 3]) < 0.01 and angle < 0.5, result
