"""Grading tests of the lm_step exercise.

Run by ``probrob exercise check lm_step DIR`` (the student's ``DIR/lm_step.py``) and by CI
on the reference kernel. ``exercise_impl`` is the function under test.
"""

import numpy as np
import pytest
from scipy.linalg import lstsq

from probrob.arm.kernels import matrix_error, matrix_error_jacobian
from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.geometry.jacobian import geometric_jacobian


@pytest.fixture
def step(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260505)


def _stacked_lstsq(J, e, lam):
    """The LM step as the least-squares solution of [J; sqrt(lam) I] dq = [e; 0]."""
    n = J.shape[1]
    A = np.vstack([J, np.sqrt(lam) * np.eye(n)])
    b = np.concatenate([e, np.zeros(n)])
    return lstsq(A, b)[0]


def test_shape(step, rng):
    for k, n in ((12, 6), (6, 6), (3, 7), (1, 1)):
        out = np.asarray(step(rng.normal(size=(k, n)), rng.normal(size=k), 0.1))
        assert out.shape == (n,), f"expected shape ({n},), got {out.shape}"


def test_agrees_with_probrob_kernel(step, exercise_reference, rng):
    for _ in range(20):
        k, n = int(rng.integers(1, 15)), int(rng.integers(1, 8))
        J, e, lam = rng.normal(size=(k, n)), rng.normal(size=k), float(rng.uniform(1e-3, 10))
        np.testing.assert_allclose(step(J, e, lam), exercise_reference(J, e, lam), rtol=1e-9, atol=1e-12)


def test_agrees_with_stacked_least_squares(step, rng):
    for _ in range(20):
        k, n = int(rng.integers(1, 15)), int(rng.integers(1, 8))
        J, e, lam = rng.normal(size=(k, n)), rng.normal(size=k), float(rng.uniform(1e-2, 5))
        np.testing.assert_allclose(step(J, e, lam), _stacked_lstsq(J, e, lam),
                                   rtol=1e-8, atol=1e-10)


def test_zero_damping_is_gauss_newton(step, rng):
    """lam = 0 with J of full column rank: dq = pinv(J) e, exact for e = J x."""
    J = rng.normal(size=(12, 6))
    x = rng.normal(size=6)
    np.testing.assert_allclose(step(J, J @ x, 0.0), x, rtol=1e-9, atol=1e-10,
                               err_msg="with lambda = 0 a consistent linear system is solved in one step")
    e = rng.normal(size=12)
    np.testing.assert_allclose(step(J, e, 0.0), np.linalg.pinv(J) @ e, rtol=1e-9, atol=1e-10)


def test_large_damping_is_gradient_step(step, rng):
    J, e = rng.normal(size=(12, 6)), rng.normal(size=12)
    lam = 1e8
    np.testing.assert_allclose(step(J, e, lam) * lam, J.T @ e, rtol=0,
                               atol=1e-5 * np.linalg.norm(J.T @ e),
                               err_msg="for large lambda the step tends to J' e / lambda")


def test_step_shrinks_with_damping(step, rng):
    J, e = rng.normal(size=(12, 6)), rng.normal(size=12)
    norms = [np.linalg.norm(step(J, e, lam)) for lam in (0.0, 0.01, 0.1, 1.0, 10.0, 100.0)]
    assert all(a > b for a, b in zip(norms, norms[1:])), f"|dq| must shrink as lambda grows: {norms}"


def test_rank_deficient_jacobian(step, rng):
    """More joints than error entries: J'J is singular, the damped step is still finite."""
    J, e = rng.normal(size=(3, 7)), rng.normal(size=3)
    out = np.asarray(step(J, e, 0.5))
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, _stacked_lstsq(J, e, 0.5), rtol=1e-8, atol=1e-10)
    # the damped step lies in the row space of J (no component along its null space)
    null = np.linalg.svd(J)[2][3:]
    np.testing.assert_allclose(null @ out, 0.0, atol=1e-10)


def test_identity_example(step):
    np.testing.assert_allclose(step(np.eye(2), np.array([1.0, 2.0]), 1.0), [0.5, 1.0], rtol=1e-12)


def test_reduces_the_irb120_error(step, rng):
    """q - dq with eq. (2)'s error and Jacobian moves the flange toward the target."""
    q_true = np.array([0.3, -0.2, 0.25, 0.4, 0.6, -0.5])
    T_D = forward_kinematics(IRB120, q_true)
    q = q_true + rng.normal(0, 0.05, 6)
    errors = []
    for _ in range(8):
        T_C = forward_kinematics(IRB120, q)
        e = matrix_error(T_D, T_C)
        errors.append(np.linalg.norm(e))
        J = matrix_error_jacobian(T_D, T_C, geometric_jacobian(IRB120, q))
        q = q - np.asarray(step(J, e, 1e-6))
    assert errors[1] < 0.5 * errors[0], f"one step did not reduce the error enough: {errors[:2]}"
    np.testing.assert_allclose(q, q_true, atol=1e-8,
                               err_msg="iterating the step must reach the target joints")


def test_inputs_not_changed(step, rng):
    J, e = rng.normal(size=(12, 6)), rng.normal(size=12)
    J0, e0 = J.copy(), e.copy()
    step(J, e, 0.3)
    np.testing.assert_array_equal(J, J0, err_msg="J was modified in place (J'J + lam I?)")
    np.testing.assert_array_equal(e, e0, err_msg="Delta_e was modified in place")


@pytest.mark.parametrize("k_e", [11, 13, 6], ids=["short", "long", "six"])
def test_shape_mismatch_raises_value_error(step, rng, k_e):
    with pytest.raises(ValueError):
        step(rng.normal(size=(12, 6)), rng.normal(size=k_e), 0.1)
