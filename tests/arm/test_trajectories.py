"""The paper's four test motions: each moves only its active axis, as specified."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.arm.trajectories import (HEAD_DOWN_IRB120, move_j, move_lin, move_rnd, move_rot,
                                      paper_scenarios)
from probrob.geometry.dh import IRB120, forward_kinematics, within_limits

RATE = 10.0                                             # Hz: coarse, to keep the tests fast


def test_head_down_start_looks_at_the_base_plate():
    T = forward_kinematics(IRB120, HEAD_DOWN_IRB120)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)


def test_move_lin_translates_along_the_end_effector_axes_only():
    traj = move_lin(rate_hz=RATE)
    T0 = forward_kinematics(IRB120, HEAD_DOWN_IRB120)
    np.testing.assert_allclose(traj.T_flange[:, :3, :3], np.broadcast_to(T0[:3, :3], (len(traj), 3, 3)),
                               atol=1e-8)                                  # orientation fixed
    local = (traj.T_flange[:, :3, 3] - T0[:3, 3]) @ T0[:3, :3]             # in the EE frame
    expected = np.zeros_like(local)
    expected[np.arange(len(traj)), traj.segment] = traj.active
    np.testing.assert_allclose(local, expected, atol=1e-8)
    first = traj.segment == 0
    assert traj.active[first].max() == pytest.approx(0.1)
    k = int(np.argmax(traj.active[first]))
    assert traj.t[k] == pytest.approx(10.0, abs=0.15)                      # 10 mm/s for 10 s
    assert np.sum(first) / RATE == pytest.approx(10 + 8 + 4, abs=0.2)      # then 25 mm/s


def test_move_rot_turns_about_the_base_axes_with_the_tcp_fixed():
    traj = move_rot(rate_hz=RATE)
    T0 = forward_kinematics(IRB120, HEAD_DOWN_IRB120)
    np.testing.assert_allclose(traj.T_flange[:, :3, 3], np.broadcast_to(T0[:3, 3], (len(traj), 3)),
                               atol=1e-8)
    rotvec = Rotation.from_matrix(traj.T_flange[:, :3, :3] @ T0[:3, :3].T).as_rotvec()
    expected = np.zeros_like(rotvec)
    expected[np.arange(len(traj)), traj.segment] = traj.active
    np.testing.assert_allclose(rotvec, expected, atol=1e-8)
    assert np.abs(traj.active).max() == pytest.approx(0.314)


def test_move_j_moves_one_joint_at_a_time():
    traj = move_j(rate_hz=RATE)
    dq = traj.q - HEAD_DOWN_IRB120
    expected = np.zeros_like(dq)
    expected[np.arange(len(traj)), traj.segment] = traj.active
    np.testing.assert_allclose(dq, expected, atol=1e-12)
    assert set(traj.segment.tolist()) == set(range(6))
    assert np.abs(traj.active).max() == pytest.approx(0.5)
    np.testing.assert_allclose(traj.T_flange, forward_kinematics(IRB120, traj.q), atol=1e-12)


def test_move_rnd_is_seeded_and_within_limits():
    a, b = move_rnd(10.0, rate_hz=RATE, seed=4), move_rnd(10.0, rate_hz=RATE, seed=4)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, move_rnd(10.0, rate_hz=RATE, seed=5).q)
    assert len(a) == 100 and np.all(within_limits(IRB120, a.q))


def test_paper_scenarios_are_the_four_columns():
    scenarios = paper_scenarios(rate_hz=5.0)
    assert list(scenarios) == ["Move_lin", "Move_rot", "Move_J", "Move_rnd"]
    assert all(s.name == k for k, s in scenarios.items())


def test_unreachable_or_out_of_limit_motions_raise():
    with pytest.raises(ValueError, match="reachable"):
        move_lin(distance=0.5, rate_hz=RATE)
    q = HEAD_DOWN_IRB120.copy()
    q[2] = 1.0                                           # +0.5 rad would pass +70 deg
    with pytest.raises(ValueError, match="joint limits"):
        move_j(q, rate_hz=RATE)
    with pytest.raises(ValueError, match="rate_hz"):
        move_rot(rate_hz=0.0)
