"""The generated URDF: its joint chain is the DH forward kinematics (parsed, and in PyBullet)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.geometry.dh import IRB120, DHTable, forward_kinematics
from probrob.geometry.urdf import IRB120_MAX_SPEED, dh_to_urdf


def _parse_chain(text):
    """Joint origins and axes from the URDF, in order from the base to the flange."""
    root = ET.fromstring(text)
    joints = root.findall("joint")
    chain = []
    for j in joints:
        o = j.find("origin")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in o.get("rpy").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in o.get("xyz").split()]
        axis = j.find("axis")
        chain.append((j.get("type"), T, None if axis is None else
                      np.array([float(v) for v in axis.get("xyz").split()])))
    return root, chain


def _urdf_fk(chain, q):
    T, k = np.eye(4), 0
    for kind, origin, axis in chain:
        T = T @ origin
        if kind != "fixed":
            R = np.eye(4)
            R[:3, :3] = Rotation.from_rotvec(axis * q[k]).as_matrix()
            T, k = T @ R, k + 1
    return T


def test_urdf_chain_is_the_dh_forward_kinematics(random_q):
    root, chain = _parse_chain(dh_to_urdf(IRB120, max_speed=IRB120_MAX_SPEED))
    assert [j.get("name") for j in root.findall("joint")][:6] == list(IRB120.names)
    for q in random_q:
        np.testing.assert_allclose(_urdf_fk(chain, q), forward_kinematics(IRB120, q), atol=1e-10)
    limits = [(float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
              for j in root.findall("joint")[:6]]
    np.testing.assert_allclose(limits, IRB120.limits, atol=1e-10)


def test_unlimited_joints_are_continuous():
    dh = DHTable(a=[0.3, 0.2], alpha=[0, 0], d=[0, 0])
    root, _ = _parse_chain(dh_to_urdf(dh))
    assert [j.get("type") for j in root.findall("joint")] == ["continuous", "continuous", "fixed"]


def test_pybullet_loads_it_and_agrees(tmp_path, random_q):
    pb = pytest.importorskip("pybullet")
    path = tmp_path / "irb120.urdf"
    path.write_text(dh_to_urdf(IRB120, max_speed=IRB120_MAX_SPEED))
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
        names = [pb.getJointInfo(robot, i, physicsClientId=client)[1].decode()
                 for i in range(pb.getNumJoints(robot, physicsClientId=client))]
        assert names == list(IRB120.names) + ["flange_joint"]
        for q in random_q[:4]:
            for i, v in enumerate(q):
                pb.resetJointState(robot, i, v, physicsClientId=client)
            state = pb.getLinkState(robot, 6, computeForwardKinematics=True,
                                    physicsClientId=client)
            T = forward_kinematics(IRB120, q)
            np.testing.assert_allclose(state[4], T[:3, 3], atol=1e-6)     # link frame position
            R = Rotation.from_quat(state[5]).as_matrix()
            np.testing.assert_allclose(R, T[:3, :3], atol=1e-6)
    finally:
        pb.disconnect(client)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="max_speed"):
        dh_to_urdf(IRB120, max_speed=[1.0, 2.0])
    with pytest.raises(ValueError, match="radius"):
        dh_to_urdf(IRB120, radius=0.0)
