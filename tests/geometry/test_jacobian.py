"""Analytic geometric Jacobian against the numerical one and against FK differences."""

from __future__ import annotations

import numpy as np

from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.geometry.jacobian import geometric_jacobian, numerical_jacobian


def test_analytic_equals_numerical_at_random_configurations(random_q):
    for q in random_q:
        np.testing.assert_allclose(geometric_jacobian(IRB120, q),
                                   numerical_jacobian(IRB120, q), atol=1e-8)


def test_linear_rows_are_the_flange_velocity(random_q):
    h = 1e-6
    q = random_q[0]
    J = geometric_jacobian(IRB120, q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        dp = (forward_kinematics(IRB120, q + dq)[:3, 3]
              - forward_kinematics(IRB120, q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, i], dp, atol=1e-8)


def test_home_columns_by_hand():
    J = geometric_jacobian(IRB120, np.zeros(6))
    # joint 1: axis z, flange at (0.374, 0, 0.63): v = z x p = (0, 0.374, 0)
    np.testing.assert_allclose(J[:, 0], [0, 0.374, 0, 0, 0, 1], atol=1e-12)
    # joint 2: axis +y through (0, 0, 0.29): v = y x (0.374, 0, 0.34) = (0.34, 0, -0.374)
    np.testing.assert_allclose(J[:, 1], [0.34, 0, -0.374, 0, 1, 0], atol=1e-12)
    # joint 6: axis +x through the flange: no linear velocity
    np.testing.assert_allclose(J[:, 5], [0, 0, 0, 1, 0, 0], atol=1e-12)


def test_batched_jacobian_equals_loop(random_q):
    batch = geometric_jacobian(IRB120, random_q)
    assert batch.shape == (8, 6, 6)
    for k, q in enumerate(random_q):
        np.testing.assert_allclose(batch[k], geometric_jacobian(IRB120, q), atol=1e-14)
