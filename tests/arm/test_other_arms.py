"""The xArm 6 and KUKA iiwa DH tables agree with pybullet's FK of the pybullet_data URDFs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from probrob.geometry.dh import DH_TABLES, KUKA_IIWA, XARM6, forward_kinematics

pybullet = pytest.importorskip("pybullet")
pybullet_data = pytest.importorskip("pybullet_data")

#: The URDF's last link frame in the DH flange frame: T_link = FK_dh(q) @ T_FLANGE_LINK
#: (both tables put the flange frame on the URDF's last link, so this is the identity).
T_FLANGE_LINK = {"xarm6": np.eye(4), "kuka_iiwa": np.eye(4)}
URDF = {"xarm6": ("xarm/xarm6_robot.urdf", XARM6), "kuka_iiwa": ("kuka_iiwa/model.urdf", KUKA_IIWA)}


@pytest.fixture
def rng():
    return np.random.default_rng(5)


def _pybullet_fk(urdf: str):
    """A function q -> T_base_lastlink from pybullet (DIRECT), and the joint names."""
    cid = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(Path(pybullet_data.getDataPath()) / urdf), useFixedBase=True,
                             physicsClientId=cid)
    revolute = [j for j in range(pybullet.getNumJoints(body, physicsClientId=cid))
                if pybullet.getJointInfo(body, j, physicsClientId=cid)[2] == pybullet.JOINT_REVOLUTE]
    names = [pybullet.getJointInfo(body, j, physicsClientId=cid)[1].decode() for j in revolute]

    def fk(q):
        for j, v in zip(revolute, q):
            pybullet.resetJointState(body, j, float(v), physicsClientId=cid)
        s = pybullet.getLinkState(body, revolute[-1], computeForwardKinematics=True,
                                  physicsClientId=cid)
        T = np.eye(4)
        T[:3, :3] = np.reshape(pybullet.getMatrixFromQuaternion(s[5]), (3, 3))
        T[:3, 3] = s[4]                                   # the link (URDF) frame, not the CoM
        return T
    return cid, fk, names


@pytest.mark.parametrize("arm", sorted(URDF))
def test_dh_forward_kinematics_matches_pybullet(arm, rng):
    urdf, dh = URDF[arm]
    assert DH_TABLES[arm] is dh
    cid, fk, names = _pybullet_fk(urdf)
    try:
        assert tuple(names) == dh.names                   # the scenario sets joints by name
        for q in rng.uniform(dh.lower, dh.upper, size=(40, dh.n_joints)):
            T_pb = fk(q)
            T_dh = forward_kinematics(dh, q) @ T_FLANGE_LINK[arm]
            np.testing.assert_allclose(T_dh[:3, 3], T_pb[:3, 3], atol=1e-6)
            E = T_dh[:3, :3].T @ T_pb[:3, :3]
            angle = np.arccos(np.clip((np.trace(E) - 1) / 2, -1, 1))
            assert angle < 1e-6
    finally:
        pybullet.disconnect(cid)


def test_joint_limits_are_the_urdfs():
    import xml.etree.ElementTree as ET

    for urdf, dh in URDF.values():
        root = ET.parse(Path(pybullet_data.getDataPath()) / urdf).getroot()
        lim = {j.get("name"): j.find("limit") for j in root.iter("joint")
               if j.get("type") == "revolute"}
        np.testing.assert_allclose(dh.lower, [float(lim[n].get("lower")) for n in dh.names])
        np.testing.assert_allclose(dh.upper, [float(lim[n].get("upper")) for n in dh.names])
    assert KUKA_IIWA.n_joints == 7 and XARM6.n_joints == 6


def test_wrong_intrinsics_moves_fx_fy_cx_only():
    from probrob.experiments.arm import ESTIMATORS, INTRINSICS_OFFSET, wrong_intrinsics

    K = np.array([[228.125, 0.0, 159.5], [0.0, 228.125, 119.5], [0.0, 0.0, 1.0]])
    K2 = wrong_intrinsics(K)
    assert INTRINSICS_OFFSET == (0.02, 0.02, 3.0, 0.0)
    np.testing.assert_allclose(K2, [[232.6875, 0.0, 162.5], [0.0, 232.6875, 119.5], [0, 0, 1]])
    np.testing.assert_array_equal(K, [[228.125, 0.0, 159.5], [0.0, 228.125, 119.5], [0, 0, 1]])
    assert "slam_ik_intrinsics_offset" in ESTIMATORS


WORLDS = {"xarm6": "arm_cell_xarm6.toml", "kuka_iiwa": "arm_cell_iiwa.toml"}


@pytest.mark.parametrize("arm", sorted(WORLDS))
def test_the_cell_runs_each_arm_and_its_urdf_matches_the_dh_table(arm):
    from probrob.arm.charuco import estimate_board_pose
    from probrob.sim.arm import ArmCellScenario

    world = Path(__file__).resolve().parents[2] / "worlds" / WORLDS[arm]
    with ArmCellScenario(world, "move_j", n_steps=2, stride=100) as sc:
        assert sc.dh is DH_TABLES[arm]
        obs, info = sc.reset(seed=0)
        pose = estimate_board_pose(obs.gray, sc.board, obs.K)
        assert pose is not None and pose.n_corners == 24        # the board in view at the start
        for k in range(sc.n_steps + 1):
            if k:
                _, _, info = sc.step()
            np.testing.assert_allclose(info["T_base_flange"],
                                       forward_kinematics(sc.dh, info["truth"]), atol=1e-6)
            np.testing.assert_allclose(info["T_base_camera"],
                                       info["T_base_flange"] @ sc.T_flange_camera, atol=1e-9)


@pytest.mark.parametrize("arm", sorted(WORLDS))
def test_compare_arm_runs_on_the_other_arms(arm):
    from probrob.experiments.registry import get_scenario
    from probrob.experiments.runner import run_episode

    world = str(Path(__file__).resolve().parents[2] / "worlds" / WORLDS[arm])
    spec = get_scenario("arm")
    out = run_episode(spec, 0, np.random.SeedSequence(3), spec.resolve_estimators("slam_ik"),
                      world=world, profile=spec.resolve_profile("fast"))
    m = out["estimators"]["slam_ik"]["metrics"]
    n = DH_TABLES[arm].n_joints
    assert f"joint_rms_mrad_{n}" in m and f"joint_rms_mrad_{n + 1}" not in m
    assert np.isfinite(m["joints_rms_mrad"]) and m["joints_rms_mrad"] < 50.0   # measured ~2
    assert m["tr_rms_mm"] < 5.0
    np.testing.assert_allclose(m["joints_rms_mrad"] ** 2,
                               np.mean([m[f"joint_rms_mrad_{j}"] ** 2 for j in range(1, n + 1)]))


def test_a_world_whose_start_joints_do_not_fit_its_dh_table_is_refused(tmp_path):
    from probrob.core.errors import WorldError
    from probrob.sim.arm import ArmCellScenario

    worlds = Path(__file__).resolve().parents[2] / "worlds"
    (tmp_path / "assets").symlink_to(worlds / "assets")
    text = (worlds / "arm_cell_xarm6.toml").read_text()
    bad = tmp_path / "bad_dh.toml"
    bad.write_text(text.replace('dh = "xarm6"', 'dh = "kuka_iiwa"'))       # 6 joints for 7
    with pytest.raises(WorldError, match="q_start"):
        ArmCellScenario(bad, "move_lin", n_steps=1)
    bad.write_text(text.replace('dh = "xarm6"', 'dh = "ur5"'))
    with pytest.raises(WorldError, match="dh"):
        ArmCellScenario(bad, "move_lin", n_steps=1)
