"""Closed-form IK of the IRB 120: every branch (tests/arm/test_ik.py: the LM solvers agree)."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.geometry.analytic_ik import analytic_ik
from probrob.geometry.dh import IRB120, DHTable, forward_kinematics, within_limits


def test_the_true_joints_are_among_the_closed_form_solutions(rng):
    for q in rng.uniform(IRB120.lower, IRB120.upper, size=(40, 6)):
        T = forward_kinematics(IRB120, q)
        solutions = analytic_ik(IRB120, T)
        assert np.abs(solutions - q).max(axis=1).min() < 1e-8
        np.testing.assert_allclose(forward_kinematics(IRB120, solutions),
                                   np.broadcast_to(T, (len(solutions), 4, 4)), atol=1e-8)
        assert np.all(within_limits(IRB120, solutions))


def test_without_limits_there_are_up_to_eight_branches(rng):
    q = np.array([0.3, 0.2, -0.4, 0.5, 0.8, -0.2])
    free = analytic_ik(IRB120, forward_kinematics(IRB120, q), within_limits=False)
    assert len(free) == 8                                # shoulder x elbow x wrist
    assert np.all(np.abs(free) <= np.pi + 1e-9)
    assert len(np.unique(np.sign(free[:, 4]))) == 2      # both wrist flips


def test_unreachable_target_has_no_solution():
    T = np.eye(4)
    T[:3, 3] = [0.9, 0.0, 0.3]
    assert analytic_ik(IRB120, T).shape == (0, 6)


def test_other_layouts_are_refused():
    planar = DHTable(a=[0, 1, 1, 0, 0, 0], alpha=[0] * 6, d=[0] * 6)
    with pytest.raises(ValueError, match="twists"):
        analytic_ik(planar, np.eye(4))
    with pytest.raises(ValueError, match="target"):
        analytic_ik(IRB120, np.full((4, 4), np.nan))
