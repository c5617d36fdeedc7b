"""IK kernels: the paper's error vector (eq. 2), its Jacobian, the LM step (eq. 1)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.arm.kernels import (lm_step, matrix_error, matrix_error_jacobian, rotation_vector,
                                 twist_error)
from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.geometry.jacobian import geometric_jacobian


def test_matrix_error_is_vec_of_the_relative_transform_minus_identity(random_q):
    T_D = forward_kinematics(IRB120, random_q[0])
    T_C = forward_kinematics(IRB120, random_q[1])
    E = np.linalg.inv(T_D) @ T_C - np.eye(4)
    np.testing.assert_allclose(E[3], 0, atol=1e-12)             # the row vec() leaves out
    np.testing.assert_allclose(matrix_error(T_D, T_C), E[:3].flatten(order="F"), atol=1e-12)
    np.testing.assert_allclose(matrix_error(T_D, T_D), 0, atol=1e-14)


def test_matrix_error_jacobian_equals_finite_differences(random_q):
    h = 1e-6
    for q in random_q[:4]:
        T_D = forward_kinematics(IRB120, q + 0.1)
        J = matrix_error_jacobian(T_D, forward_kinematics(IRB120, q), geometric_jacobian(IRB120, q))
        assert J.shape == (12, 6)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            col = (matrix_error(T_D, forward_kinematics(IRB120, q + dq))
                   - matrix_error(T_D, forward_kinematics(IRB120, q - dq))) / (2 * h)
            np.testing.assert_allclose(J[:, i], col, atol=1e-8)


def test_lm_step_solves_the_damped_normal_equations(rng):
    J = rng.normal(size=(12, 6))
    e = rng.normal(size=12)
    lam = 0.3
    # min |J dq - e|^2 + lam |dq|^2  as an ordinary least-squares problem
    stacked = np.vstack([J, np.sqrt(lam) * np.eye(6)])
    expected = np.linalg.lstsq(stacked, np.concatenate([e, np.zeros(6)]), rcond=None)[0]
    np.testing.assert_allclose(lm_step(J, e, lam), expected, atol=1e-12)
    square = rng.normal(size=(6, 6))
    np.testing.assert_allclose(lm_step(square, e[:6], 0.0), np.linalg.solve(square, e[:6]),
                               atol=1e-9)


def test_lm_step_does_not_modify_its_inputs(rng):
    J = rng.normal(size=(12, 6))
    e = rng.normal(size=12)
    J0, e0 = J.copy(), e.copy()
    lm_step(J, e, 1.0)
    np.testing.assert_array_equal(J, J0)
    np.testing.assert_array_equal(e, e0)


def test_twist_error_and_geometric_jacobian_agree_to_first_order(random_q, rng):
    q = random_q[2]
    T_C = forward_kinematics(IRB120, q)
    np.testing.assert_allclose(twist_error(T_C, T_C), 0, atol=1e-14)
    dq = 1e-5 * rng.normal(size=6)
    e = twist_error(forward_kinematics(IRB120, q + dq), T_C)
    np.testing.assert_allclose(e, geometric_jacobian(IRB120, q) @ dq, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-5, 0.3, 2.0, 3.0, np.pi - 1e-4, np.pi])
def test_rotation_vector_matches_scipy(angle, rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = Rotation.from_rotvec(angle * axis).as_matrix()
    expected = Rotation.from_matrix(R).as_rotvec()
    got = rotation_vector(R)
    if angle > np.pi - 1e-3:                 # +-pi axis: both signs are the same rotation
        np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(), R, atol=1e-9)
    else:
        np.testing.assert_allclose(got, expected, atol=1e-12)
