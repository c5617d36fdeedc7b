"""The eye-in-hand arm cell scenario: frames, truth and calibrations agree with the pure layer."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.arm.charuco import estimate_board_pose
from probrob.arm.frames import anchor_camera_pose
from probrob.arm.slam import RGBDFrame, backproject
from probrob.core.errors import NotResetError
from probrob.core.se3 import invert
from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.sim.arm import ArmCellScenario


@pytest.fixture(scope="module")
def scenario():
    with ArmCellScenario("arm_cell", "move_lin", n_steps=3, stride=30) as sc:
        yield sc


def test_episode_is_deterministic_and_seeded(scenario):
    obs_a, _ = scenario.reset(seed=4)
    dt, step_a, _ = scenario.step()
    obs_b, _ = scenario.reset(seed=4)
    _, step_b, _ = scenario.step()
    obs_c, _ = scenario.reset(seed=5)
    assert isinstance(obs_a, RGBDFrame)
    np.testing.assert_array_equal(obs_a.rgb, obs_b.rgb)
    np.testing.assert_array_equal(step_a.depth, step_b.depth)
    assert not np.array_equal(obs_a.rgb, obs_c.rgb)          # pixel noise from the seed
    assert dt == pytest.approx(30 / 30.0)
    np.testing.assert_allclose(obs_a.K, scenario.K)


def test_truth_is_the_trajectory_and_the_urdf_matches_the_dh_table(scenario):
    _, info = scenario.reset(seed=0)
    for k in range(scenario.n_steps + 1):
        if k:
            _, _, info = scenario.step()
        q = scenario.trajectory.q[k * scenario.stride]
        np.testing.assert_allclose(info["truth"], q)
        np.testing.assert_allclose(info["T_base_flange"], forward_kinematics(IRB120, q), atol=1e-6)
        np.testing.assert_allclose(info["T_base_camera"],
                                   info["T_base_flange"] @ scenario.T_flange_camera, atol=1e-9)
    with pytest.raises(ValueError, match="step"):
        scenario.step()


def test_the_rendered_board_gives_the_true_camera_pose(scenario):
    from probrob.arm.slam import BoardAnchor

    anchor = BoardAnchor(scenario.board, scenario.T_base_board)
    for seed in (1, 2):
        obs, info = scenario.reset(seed=seed)
        pose = estimate_board_pose(obs.gray, scenario.board, obs.K)
        assert pose is not None and pose.n_corners == 24 and pose.reprojection_rms_px < 0.6
        T_plain = anchor_camera_pose(scenario.T_base_board, pose.T_camera_board)
        T, n = anchor.camera_pose(obs.gray, obs.K, obs.depth)     # the IPPE pair told apart
        assert n == 24
        for T_est, mm, mrad in ((T, 4.0, 8.0), (T_plain, 12.0, 30.0)):   # measured 1-3 mm
            E = invert(info["T_base_camera"]) @ T_est
            assert np.linalg.norm(E[:3, 3]) < mm / 1e3
            assert np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)) < mrad / 1e3


def test_depth_puts_the_board_on_its_plane(scenario):
    obs, info = scenario.reset(seed=2)
    T_board_camera = invert(scenario.T_base_board) @ info["T_base_camera"]
    h, w = obs.depth.shape
    uv = np.array([[w / 2, h / 2], [w / 2 + 10, h / 2 - 8], [w / 2 - 12, h / 2 + 6]])
    z = obs.depth[uv[:, 1].astype(int), uv[:, 0].astype(int)]
    p = backproject(uv.astype(int), z, obs.K) @ T_board_camera[:3, :3].T + T_board_camera[:3, 3]
    np.testing.assert_allclose(p[:, 2], 0.0, atol=0.006)       # depth noise 1.5 mm


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="trajectory"):
        ArmCellScenario("arm_cell", "move_circle")
    with pytest.raises(ValueError, match="stride"):
        ArmCellScenario("arm_cell", "move_j", stride=0)
    with pytest.raises(ValueError, match="n_steps"):
        ArmCellScenario("arm_cell", "move_lin", n_steps=10 ** 6)
    with pytest.raises(ValueError, match="camera"):
        ArmCellScenario("arm_cell", "move_lin", n_steps=1, camera="nope")
    with ArmCellScenario("arm_cell", "move_rot", n_steps=1, stride=50) as sc:
        with pytest.raises(NotResetError):
            sc.step()


def test_compare_arm_runs_one_fast_episode_with_table_one_metrics():
    from probrob.experiments.registry import get_scenario
    from probrob.experiments.runner import run_episode

    spec = get_scenario("arm")
    out = run_episode(spec, 0, np.random.SeedSequence(3), spec.resolve_estimators("slam_ik"),
                      profile=spec.resolve_profile("fast"))
    m = out["estimators"]["slam_ik"]["metrics"]
    assert {"joint_rms_mrad_1", "joints_rms_mrad", "tr_rms_mm", "orientation_rms_mrad_theta",
            "joints_bias_mrad", "crosstalk", "interference_percent"} <= set(m)
    assert m["joints_rms_mrad"] < 10.0 and m["tr_rms_mm"] < 5.0     # the paper: 23 mrad, 7.6 mm
    np.testing.assert_allclose(m["joints_rms_mrad"] ** 2,
                               np.mean([m[f"joint_rms_mrad_{j}"] ** 2 for j in range(1, 7)]))
