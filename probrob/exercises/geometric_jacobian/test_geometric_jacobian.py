"""Grading tests of the geometric_jacobian exercise.

Run by ``probrob exercise check geometric_jacobian DIR`` (the student's
``DIR/geometric_jacobian.py``) and by CI on the reference. ``exercise_impl`` is the function
under test.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.geometry.dh import IRB120, DHTable, forward_kinematics
from probrob.geometry.jacobian import numerical_jacobian


@pytest.fixture
def jacobian(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260507)


def _random_q(rng, dh=IRB120):
    lo, hi = np.maximum(dh.lower, -2.5), np.minimum(dh.upper, 2.5)
    return rng.uniform(0.8 * lo, 0.8 * hi)


def _central_differences(dh, q, h=1e-6):
    """The tests' own numerical Jacobian: positions and R(q+h) R(q-h)' by central differences."""
    J = np.empty((6, dh.n_joints))
    for i in range(dh.n_joints):
        dq = np.zeros(dh.n_joints)
        dq[i] = h
        T_plus, T_minus = forward_kinematics(dh, q + dq), forward_kinematics(dh, q - dq)
        J[:3, i] = (T_plus[:3, 3] - T_minus[:3, 3]) / (2 * h)
        J[3:, i] = Rotation.from_matrix(T_plus[:3, :3] @ T_minus[:3, :3].T).as_rotvec() / (2 * h)
    return J


def test_shape(jacobian, rng):
    J = np.asarray(jacobian(IRB120, _random_q(rng)))
    assert J.shape == (6, 6), f"expected shape (6, 6), got {J.shape}"


def test_agrees_with_probrob(jacobian, exercise_reference, rng):
    for _ in range(10):
        q = _random_q(rng)
        np.testing.assert_allclose(jacobian(IRB120, q), exercise_reference(IRB120, q), rtol=1e-10,
                                   atol=1e-12)


def test_agrees_with_probrob_numerical_jacobian(jacobian, rng):
    for _ in range(5):
        q = _random_q(rng)
        np.testing.assert_allclose(jacobian(IRB120, q), numerical_jacobian(IRB120, q),
                                   atol=1e-7)


def test_agrees_with_central_differences(jacobian, rng):
    for _ in range(5):
        q = _random_q(rng)
        np.testing.assert_allclose(jacobian(IRB120, q), _central_differences(IRB120, q),
                                   atol=1e-7,
                                   err_msg="the analytic Jacobian disagrees with central differences")


def test_planar_two_link_closed_form(jacobian, rng):
    """x = l1 c1 + l2 c12, y = l1 s1 + l2 s12, rotation about z by q1 + q2."""
    l1, l2 = 0.4, 0.25
    arm = DHTable(a=[l1, l2], alpha=[0.0, 0.0], d=[0.0, 0.0])
    for _ in range(5):
        q1, q2 = rng.uniform(-np.pi, np.pi, 2)
        s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
        expected = np.array([[-l1 * s1 - l2 * s12, -l2 * s12],
                             [l1 * c1 + l2 * c12, l2 * c12],
                             [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
        np.testing.assert_allclose(jacobian(arm, [q1, q2]), expected, atol=1e-12)


def test_angular_rows_are_joint_axes(jacobian, rng):
    J = np.asarray(jacobian(IRB120, _random_q(rng)))
    np.testing.assert_allclose(np.linalg.norm(J[3:], axis=0), 1.0, rtol=1e-12,
                               err_msg="each angular column is the unit axis z_{i-1}")
    np.testing.assert_allclose(J[3:, 0], [0.0, 0.0, 1.0], atol=1e-12,
                               err_msg="joint 1 turns about the base z axis")
    np.testing.assert_allclose(J[2, 0], 0.0, atol=1e-12,
                               err_msg="joint 1 cannot move the flange vertically")


def test_predicts_small_motion(jacobian, rng):
    """p(q + dq) - p(q) = J[:3] dq to first order (error O(|dq|^2))."""
    q = _random_q(rng)
    J = np.asarray(jacobian(IRB120, q))
    for eps in (1e-3, 1e-4):
        dq = eps * rng.normal(size=6)
        moved = forward_kinematics(IRB120, q + dq)[:3, 3] - forward_kinematics(IRB120, q)[:3, 3]
        assert np.linalg.norm(moved - J[:3] @ dq) < 5 * eps ** 2


def test_wrist_singularity(jacobian):
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.0, 0.5])          # q_5 = 0: axes 4 and 6 line up
    s = np.linalg.svd(np.asarray(jacobian(IRB120, q)), compute_uv=False)
    assert s[-1] < 1e-10 * s[0], f"expected rank 5 at the wrist singularity, singular values {s}"
    q[4] = 0.6
    s = np.linalg.svd(np.asarray(jacobian(IRB120, q)), compute_uv=False)
    assert s[-1] > 1e-3, f"expected full rank away from singularities, singular values {s}"


def test_q_not_changed(jacobian, rng):
    q = _random_q(rng)
    q0 = q.copy()
    jacobian(IRB120, q)
    np.testing.assert_array_equal(q, q0, err_msg="q was modified in place")


@pytest.mark.parametrize("q", [np.zeros(5), np.zeros(7), [0.0, 0.0, 0.0, np.nan, 0.0, 0.0]],
                         ids=["five", "seven", "nan"])
def test_bad_q_raises_value_error(jacobian, q):
    with pytest.raises(ValueError):
        jacobian(IRB120, q)
