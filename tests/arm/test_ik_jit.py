"""The compiled LM attempt of MatrixErrorLM against the numpy loop it replaces, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.arm import lm_jit
from probrob.arm.ik import JointLimits, LMSolver, MatrixErrorLM
from probrob.arm.kernels import lm_step, matrix_error
from probrob.arm.trajectories import smooth_random_path
from probrob.geometry.dh import IRB120, DHTable, _link_frames, forward_kinematics


class NumpyMatrixErrorLM(MatrixErrorLM):
    """The reference: the base class's numpy loop on the same residual and Jacobian."""

    _attempt = LMSolver._attempt


def _same(a, b):
    return (np.array_equal(a.q, b.q) and a.iterations == b.iterations and a.residual == b.residual
            and a.reason is b.reason and a.restarts == b.restarts)


def test_kernels_bit_identical_to_numpy():
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, qd = rng.uniform(-3, 3, (2, 6))
        F = _link_frames(IRB120, q)
        G = lm_jit.link_frames_jit(IRB120._B, IRB120.theta_offset, q)
        assert np.array_equal(F, G)
        T_D = forward_kinematics(IRB120, qd)
        R_Dt = np.ascontiguousarray(T_D[:3, :3]).T
        r = matrix_error(T_D, F[-1])
        assert np.array_equal(r, lm_jit.matrix_error_jit(R_Dt, T_D[:3, 3].copy(), G[-1]))
        J = MatrixErrorLM(IRB120).jacobian(T_D, F)
        assert np.array_equal(J, lm_jit._jacobian(R_Dt, G))
        assert np.array_equal(lm_step(J, r, 1e-3), lm_jit._lm_step(J, r, 1e-3))


@pytest.mark.parametrize("mode", list(JointLimits))
def test_tracking_and_cold_solves_bit_identical(mode):
    q_path, targets = smooth_random_path(40)
    fast, ref = MatrixErrorLM(IRB120, joint_limits=mode), NumpyMatrixErrorLM(IRB120, joint_limits=mode)
    assert all(_same(a, b) for a, b in zip(fast.solve_trajectory(targets, q_path[0]),
                                            ref.solve_trajectory(targets, q_path[0])))
    rng = np.random.default_rng(7)
    cold = [forward_kinematics(IRB120, q) for q in rng.uniform(-2.5, 2.5, (8, 6))]   # some beyond the limits
    res = [(fast.solve(T), ref.solve(T)) for T in cold]
    assert all(_same(a, b) for a, b in res)
    assert any(a.success for a, _ in res) and any(a.restarts for a, _ in res)


def test_a_subclass_with_its_own_error_keeps_the_numpy_loop():
    calls = []

    class Scaled(MatrixErrorLM):
        def residual(self, T_D, frames):
            calls.append(1)
            return 2.0 * super().residual(T_D, frames)

        def jacobian(self, T_D, frames):
            return 2.0 * super().jacobian(T_D, frames)

    q = np.array([0.3, -0.2, 0.4, 0.1, 0.5, -0.3])
    res = Scaled(IRB120).solve(forward_kinematics(IRB120, q), q + 0.05)
    assert res.success and calls


def test_other_arm_and_limits_bit_identical():
    dh = DHTable(a=[0.0, 0.4, 0.3], alpha=[np.pi / 2, 0.0, 0.0], d=[0.3, 0.0, 0.0],
                 lower=[-1.0, -1.0, -np.inf], upper=[1.0, 1.0, np.inf])
    rng = np.random.default_rng(3)
    fast, ref = MatrixErrorLM(dh, restarts=3), NumpyMatrixErrorLM(dh, restarts=3)
    for q in rng.uniform(-1, 1, (10, 3)):
        T = forward_kinematics(dh, q)
        assert _same(fast.solve(T, q + 0.3, rng=1), ref.solve(T, q + 0.3, rng=1))
