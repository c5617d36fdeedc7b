"""RGBDSlam and FrameToFrameVO on a short rendered Move_lin sequence of the arm cell."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from probrob.arm.slam import FrameToFrameVO, RGBDFrame, RGBDSlam, TrackState, VisualJointEstimator
from probrob.core.se3 import invert
from probrob.geometry.camera import project_from_pose

pytest.importorskip("pybullet")


@pytest.fixture(scope="module")
def sequence():
    """40 steps of Move_lin's first axis (stride 5: 1.7 mm per frame), QVGA, seed 0."""
    from probrob.sim.arm import ArmCellScenario

    with ArmCellScenario("arm_cell", "move_lin", n_steps=40, stride=5) as sc:
        obs, info = sc.reset(seed=0)
        frames, truth, joints, dts = [obs], [info["T_base_camera"]], [info["truth"]], []
        for _ in range(sc.n_steps):
            dt, obs, info = sc.step()
            frames.append(obs)
            truth.append(info["T_base_camera"])
            joints.append(info["truth"])
            dts.append(dt)
        return {"frames": frames, "truth": np.array(truth), "board": sc.board,
                "T_base_board": sc.T_base_board, "T_flange_camera": sc.T_flange_camera,
                "joints": np.array(joints), "dts": dts}


def _errors(poses, truth):
    """Translation (m) and rotation (rad) errors per frame."""
    E = invert(truth) @ poses
    angle = np.arccos(np.clip((np.trace(E[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1, 1))
    return np.linalg.norm(E[:, :3, 3], axis=1), angle


@pytest.fixture(scope="module")
def slam_run(sequence):
    slam = RGBDSlam(sequence["board"], sequence["T_base_board"])
    for frame in sequence["frames"]:
        slam.track(frame)
    return slam


def test_slam_tracks_move_lin_within_millimetres(sequence, slam_run):
    states = [r.state for r in slam_run.trajectory_]
    assert states[0] == TrackState.ANCHORED
    assert all(s == TrackState.TRACKING for s in states[1:])
    t_err, r_err = _errors(slam_run.trajectory(), sequence["truth"])
    assert np.sqrt(np.mean(t_err ** 2)) < 0.006               # measured 3 mm
    assert np.sqrt(np.mean(r_err ** 2)) < 0.012               # measured 6 mrad
    assert len(slam_run.map_.keyframes) >= 2 and slam_run.map_.n_points > 300


def test_vo_drifts_more_than_slam(sequence, slam_run):
    vo = FrameToFrameVO(sequence["board"], sequence["T_base_board"])
    for frame in sequence["frames"]:
        assert vo.track(frame).ok
    t_vo, _ = _errors(vo.trajectory(), sequence["truth"])
    t_slam, _ = _errors(slam_run.trajectory(), sequence["truth"])
    assert np.sqrt(np.mean(t_vo[20:] ** 2)) > 1.5 * np.sqrt(np.mean(t_slam[20:] ** 2))
    assert t_vo[-1] > t_slam[-1]


def _black(frame):
    return RGBDFrame(np.zeros_like(frame.rgb), np.zeros_like(frame.depth), frame.K)


def test_a_covered_camera_is_flagged_lost_and_relocalized(sequence):
    frames, truth = sequence["frames"], sequence["truth"]
    slam = RGBDSlam(sequence["board"], sequence["T_base_board"])
    for frame in frames[:20]:
        slam.track(frame)
    for _ in range(3):
        r = slam.track(_black(frames[20]))
        assert r.state == TrackState.LOST and r.T_world_camera is None and slam.lost
        assert "features" in r.reason
    r = slam.track(frames[24])                               # moved on while covered
    assert r.state == TrackState.RELOCALIZED and not slam.lost
    t_err, _ = _errors(r.T_world_camera[None], truth[24:25])
    assert t_err[0] < 0.01
    assert slam.track(frames[25]).state == TrackState.TRACKING
    vo = FrameToFrameVO(sequence["board"], sequence["T_base_board"])
    vo.track(frames[0])
    assert vo.track(_black(frames[1])).state == TrackState.LOST
    assert vo.track(frames[2]).state == TrackState.RELOCALIZED  # the board seen again


def test_no_board_in_view_waits_for_the_anchor(sequence):
    frame, T = sequence["frames"][0], sequence["truth"][0]
    sx, sy = sequence["board"].size
    m = 0.03
    corners = np.array([[-m, -m, 0], [sx + m, -m, 0], [sx + m, sy + m, 0], [-m, sy + m, 0]])
    corners_base = corners @ sequence["T_base_board"][:3, :3].T + sequence["T_base_board"][:3, 3]
    uv, _ = project_from_pose(invert(T), frame.K, corners_base)
    rgb = frame.rgb.copy()
    cv2.fillConvexPoly(rgb, np.round(uv).astype(np.int32), (128, 128, 128))
    covered = RGBDFrame(rgb, frame.depth, frame.K)
    slam = RGBDSlam(sequence["board"], sequence["T_base_board"])
    r = slam.track(covered)
    assert r.state == TrackState.WAITING_FOR_ANCHOR and r.T_world_camera is None
    assert "ChArUco" in r.reason and not slam.map_.keyframes
    assert slam.track(frame).state == TrackState.ANCHORED


def _joint_run(sequence, frames, **kwargs):
    est = VisualJointEstimator(sequence["board"], sequence["T_base_board"],
                               sequence["T_flange_camera"], **kwargs).reset()
    est.update(frames[0])
    out = [est.estimate()]
    for dt, frame in zip(sequence["dts"], frames[1:]):
        out.append(est.step(dt, frame))
    return out


def test_slam_ik_joints_match_the_encoders(sequence):
    q = sequence["joints"]
    slam = np.array([e.state for e in _joint_run(sequence, sequence["frames"])])
    vo = np.array([e.state for e in _joint_run(sequence, sequence["frames"], tracker="vo")])
    rms_slam = np.sqrt(np.mean((slam - q) ** 2))
    assert rms_slam < 0.010                                     # measured 4 mrad
    assert np.sqrt(np.mean((vo - q) ** 2)) > 1.5 * rms_slam
    kf = _joint_run(sequence, sequence["frames"], kalman=True)
    assert np.sqrt(np.mean((np.array([e.state for e in kf]) - q) ** 2)) < 0.010


def test_slam_ik_keeps_its_belief_while_lost(sequence):
    frames = list(sequence["frames"][:6])
    frames[4] = _black(frames[4])
    out = _joint_run(sequence, frames)
    assert out[4].info["lost"] and not out[4].info["tracking_ok"]
    np.testing.assert_array_equal(out[4].state, out[3].state)    # no silent wrong pose
    assert out[5].info["track_state"] == "relocalized"
    est = VisualJointEstimator(sequence["board"], sequence["T_base_board"],
                               sequence["T_flange_camera"]).reset()
    with pytest.raises(ValueError, match="observation"):
        est.update(np.eye(4))
    with pytest.raises(ValueError, match="tracker"):
        VisualJointEstimator(sequence["board"], sequence["T_base_board"],
                             sequence["T_flange_camera"], tracker="orb").reset()
