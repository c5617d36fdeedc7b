"""LM inverse kinematics: round trips, warm-started tracking, limits, honest failures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from probrob.arm.ik import IKReason, IKResult, JointLimits, MatrixErrorLM, TwistErrorLM
from probrob.arm.kernels import lm_step, matrix_error, matrix_error_jacobian
from probrob.geometry.analytic_ik import analytic_ik
from probrob.geometry.dh import IRB120, forward_kinematics, within_limits
from probrob.geometry.jacobian import geometric_jacobian

SOLVERS = [MatrixErrorLM, TwistErrorLM]


def _pose_close(T, q):
    np.testing.assert_allclose(forward_kinematics(IRB120, q), T, atol=1e-8)


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_round_trip_from_a_nearby_start(solver_cls, random_q, rng):
    solver = solver_cls(IRB120)
    for q in random_q:
        T = forward_kinematics(IRB120, q)
        res = solver.solve(T, q + rng.normal(0, 0.1, 6))
        assert res.success and res.reason is IKReason.CONVERGED and res.residual <= 1e-9
        _pose_close(T, res.q)
        assert within_limits(IRB120, res.q)


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_round_trip_from_a_cold_start(solver_cls, rng):
    solver = solver_cls(IRB120)
    q_true = rng.uniform(IRB120.lower, IRB120.upper, size=(12, 6))
    results = [solver.solve(forward_kinematics(IRB120, q), rng=rng) for q in q_true]
    assert sum(r.success for r in results) >= 11        # 0-1 misses in 100 measured
    for q, res in zip(q_true, results):
        if res.success:
            _pose_close(forward_kinematics(IRB120, q), res.q)
            assert within_limits(IRB120, res.q)
        else:
            assert res.residual > solver.tolerance and res.reason is not IKReason.CONVERGED


def test_first_step_is_equation_one():
    """One iteration of MatrixErrorLM with a fixed lambda is q - (J'J + lam I)^-1 J' Delta_e."""
    q = np.array([0.2, 0.1, -0.3, 0.4, 0.6, -0.2])
    T_D = forward_kinematics(IRB120, q + 0.02)
    T_C = forward_kinematics(IRB120, q)
    J = matrix_error_jacobian(T_D, T_C, geometric_jacobian(IRB120, q))
    expected = q - lm_step(J, matrix_error(T_D, T_C), 0.01)
    solver = MatrixErrorLM(IRB120, max_iterations=1, restarts=0, lambda_init=0.01,
                           lambda_factor=1.0)
    res = solver.solve(T_D, q)
    np.testing.assert_allclose(res.q, expected, atol=1e-14)
    assert res.iterations == 1 and not res.success


def test_fixed_lambda_as_equation_one_reads_still_converges():
    q = np.array([0.2, 0.1, -0.3, 0.4, 0.6, -0.2])
    T = forward_kinematics(IRB120, q)
    res = MatrixErrorLM(IRB120, lambda_init=1e-4, lambda_factor=1.0).solve(T, q + 0.05)
    assert res.success
    _pose_close(T, res.q)


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_warm_started_tracking_of_a_smooth_trajectory(solver_cls):
    t = np.linspace(0, 4, 121)                                   # 4 s at 30 Hz
    centre = np.array([0.1, 0.2, -0.3, 0.2, 0.7, 0.1])
    q_path = centre + 0.5 * np.sin(np.outer(t, [0.7, 0.5, 0.9, 1.1, 0.6, 1.3]))
    targets = forward_kinematics(IRB120, q_path)
    results = solver_cls(IRB120).solve_trajectory(targets, q_path[0])
    assert len(results) == len(t) and all(r.success for r in results)
    q_est = np.array([r.q for r in results])
    np.testing.assert_allclose(q_est, q_path, atol=1e-7)        # stays on the true branch
    assert np.mean([r.iterations for r in results]) <= 6
    assert all(r.restarts == 0 for r in results)


def test_the_two_error_forms_find_the_same_joints(random_q, rng):
    for q in random_q[:4]:
        T = forward_kinematics(IRB120, q)
        q0 = q + rng.normal(0, 0.05, 6)
        np.testing.assert_allclose(MatrixErrorLM(IRB120).solve(T, q0).q,
                                   TwistErrorLM(IRB120).solve(T, q0).q, atol=1e-7)


def _tight_irb120(lower1, upper1):
    lower, upper = IRB120.lower.copy(), IRB120.upper.copy()
    lower[0], upper[0] = lower1, upper1
    return dataclasses.replace(IRB120, lower=lower, upper=upper)


@pytest.mark.parametrize("solver_cls", SOLVERS)
@pytest.mark.parametrize("mode, reason", [(JointLimits.CLIP, IKReason.NOT_CONVERGED),
                                          (JointLimits.RESTART, IKReason.OUTSIDE_LIMITS)])
def test_target_reachable_only_outside_the_limits_fails(solver_cls, mode, reason):
    dh = _tight_irb120(-0.1, 0.1)
    q = np.array([0.6, 0.2, -0.3, 0.1, 0.5, 0.0])               # axis 1 at 0.6 rad > 0.1
    res = solver_cls(dh, joint_limits=mode, restarts=3).solve(forward_kinematics(dh, q))
    assert not res.success and res.reason is reason
    assert res.residual > 1e-3                                  # not a silent wrong pose
    assert within_limits(dh, res.q)


def test_ignoring_limits_finds_the_pose_outside_them():
    dh = _tight_irb120(-0.1, 0.1)
    q = np.array([0.6, 0.2, -0.3, 0.1, 0.5, 0.0])
    T = forward_kinematics(dh, q)
    res = MatrixErrorLM(dh, joint_limits="ignore").solve(T, q + 0.05)
    assert res.success and not within_limits(dh, res.q)
    _pose_close(T, res.q)


def test_wound_up_joint_is_wrapped_into_its_range():
    q = np.array([0.0, 0.2, -0.3, 0.1, 0.5, 0.0])
    T = forward_kinematics(IRB120, q)
    q0 = q.copy()
    q0[3] += 2 * np.pi                                           # axis 4 one turn past +160 deg
    res = MatrixErrorLM(IRB120).solve(T, q0)
    assert res.success and res.iterations <= 2
    np.testing.assert_allclose(res.q, q, atol=1e-9)


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_far_target_is_out_of_reach_without_iterating(solver_cls):
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]
    res = solver_cls(IRB120).solve(T)
    assert not res.success and res.reason is IKReason.OUT_OF_REACH and res.iterations == 0
    assert res.residual > 1.0


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_just_unreachable_target_is_reported_after_trying(solver_cls):
    # 0.68 m from the shoulder: inside the conservative bound (0.714 m), beyond the arm's
    # real reach (0.27 + |(0.07, 0.302)| + 0.072 = 0.652 m)
    T = forward_kinematics(IRB120, np.zeros(6))
    direction = np.array([0.374, 0.0, 0.34]) / np.linalg.norm([0.374, 0.0, 0.34])
    T[:3, 3] = [0, 0, 0.29] + 0.68 * direction
    res = solver_cls(IRB120, restarts=2).solve(T)
    assert not res.success and res.reason is IKReason.NOT_CONVERGED
    assert res.iterations > 0 and res.residual > 1e-3


@pytest.mark.parametrize("bad", [
    np.full((4, 4), np.nan),
    np.diag([2.0, 1, 1, 1]),                                        # scaled rotation
    np.diag([-1.0, 1, 1, 1]),                                       # reflection
    np.eye(3),
    np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]),                       # bad last row
])
def test_invalid_targets_raise(bad):
    with pytest.raises(ValueError, match="target"):
        MatrixErrorLM(IRB120).solve(bad)


def test_invalid_arguments_raise():
    with pytest.raises(ValueError, match="q0"):
        MatrixErrorLM(IRB120).solve(np.eye(4), np.zeros(5))
    with pytest.raises(ValueError, match="tolerance"):
        MatrixErrorLM(IRB120, tolerance=-1.0)
    with pytest.raises(ValueError, match="joint_limits"):
        TwistErrorLM(IRB120, joint_limits="bounce")
    with pytest.raises(ValueError, match="dh"):
        TwistErrorLM("IRB120")
    with pytest.raises(ValueError, match=r"targets\[1\]"):
        MatrixErrorLM(IRB120).solve_trajectory([np.eye(4), np.zeros((4, 4))])


def test_same_seed_same_restarts(rng):
    q = rng.uniform(IRB120.lower, IRB120.upper)
    T = forward_kinematics(IRB120, q)
    a = MatrixErrorLM(IRB120, max_iterations=5).solve(T, rng=7)
    b = MatrixErrorLM(IRB120, max_iterations=5).solve(T, rng=np.random.default_rng(7))
    c = MatrixErrorLM(IRB120, max_iterations=5, seed=7).solve(T)
    assert a.restarts > 0
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.q, c.q)
    assert a.iterations == b.iterations == c.iterations


def test_result_is_frozen():
    res = MatrixErrorLM(IRB120).solve(forward_kinematics(IRB120, np.zeros(6)), np.zeros(6))
    assert isinstance(res, IKResult) and res.success and res.iterations == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.success = False


def test_result_does_not_alias_the_start():
    q0 = np.zeros(6)
    res = MatrixErrorLM(IRB120).solve(forward_kinematics(IRB120, q0), q0)
    q0[0] = 1.0
    assert res.q[0] == 0.0


@pytest.mark.parametrize("solver_cls", SOLVERS)
def test_lm_solutions_are_closed_form_branches(solver_cls, rng):
    solver = solver_cls(IRB120)
    for q in rng.uniform(IRB120.lower, IRB120.upper, size=(8, 6)):
        T = forward_kinematics(IRB120, q)
        res = solver.solve(T, rng=rng)
        if res.success:
            assert np.abs(analytic_ik(IRB120, T) - res.q).max(axis=1).min() < 1e-6
