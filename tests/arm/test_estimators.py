"""The eye-in-hand IK estimator and the joint-space Kalman filter: conformance and behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise

from probrob.arm.estimator import CameraIKEstimator
from probrob.arm.frames import camera_from_flange
from probrob.arm.kalman import MAX_TIME_STEP_S, JointKalmanFilter
from probrob.arm.trajectories import smooth_random_path
from probrob.core.beliefs import GaussianBelief
from probrob.core.se3 import make_transform
from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.geometry.frames import perturb_pose
from probrob.testing import CheckEpisode, check_estimator

T_FLANGE_CAMERA = make_transform(None, [0.0, 0.05, 0.03])      # camera 5 cm beside the flange
DT = 1 / 30


def _camera_poses(n=12, seed=0):
    q, T = smooth_random_path(n, seed=seed)
    return q, camera_from_flange(T, T_FLANGE_CAMERA)


def test_camera_ik_estimator_conformance():
    _, cams = _camera_poses()
    observations = list(cams)
    observations[3] = None                                       # tracking lost once
    episode = CheckEpisode(controls=[DT] * len(cams), observations=observations,
                           bad_observations=[np.full((4, 4), np.nan), np.eye(3),
                                             np.diag([1.0, 2.0, 1.0, 1.0]), "pose"])
    check_estimator(CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA), episode)


def test_joint_kalman_filter_conformance():
    q, _ = smooth_random_path(12)
    observations = list(q)
    observations[5] = None
    episode = CheckEpisode(controls=[DT] * len(q), observations=observations,
                           bad_controls=[0.0, -DT, np.nan, "dt", np.zeros(2)],
                           bad_observations=[np.zeros(5), np.full(6, np.nan), "q"])
    check_estimator(JointKalmanFilter(), episode)


def test_camera_ik_estimator_tracks_the_true_joints():
    q_true, cams = _camera_poses(60)
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA)
    est.reset(GaussianBelief(q_true[0], 0.01 * np.eye(6)))
    states = np.array([est.step(DT, T).state for T in cams])
    np.testing.assert_allclose(states, q_true, atol=1e-7)
    e = est.estimate()
    assert e.info["ik_success"] and e.info["ik_reason"] == "converged"
    assert np.all(np.linalg.eigvalsh(e.cov) > 0)


def test_camera_ik_estimator_cold_start_from_the_default_prior():
    q_true, cams = _camera_poses(3, seed=2)
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA).reset()
    est.update(cams[0])
    assert est.estimate().info["ik_success"]
    T = camera_from_flange(forward_kinematics(IRB120, est.estimate().state), T_FLANGE_CAMERA)
    np.testing.assert_allclose(T, cams[0], atol=1e-8)              # some branch of the pose


def test_unreachable_camera_pose_keeps_the_belief_and_says_so():
    q_true, cams = _camera_poses(3)
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA)
    est.reset(GaussianBelief(q_true[0], 0.01 * np.eye(6))).update(cams[0])
    before = est.belief_
    far = make_transform(None, [3.0, 0.0, 0.5])
    e = est.step(DT, far)
    assert est.belief_ is before and not e.info["ik_success"]
    assert e.info["ik_reason"] == "out_of_reach"


def test_camera_pose_noise_gives_the_pulled_back_covariance():
    q_true, cams = _camera_poses(1)
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA, translation_std=0.002,
                            rotation_std=0.004)
    est.reset(GaussianBelief(q_true[0], 0.01 * np.eye(6))).update(cams[0])
    cov = est.estimate().cov
    # Monte Carlo: perturb the flange pose in the base frame with the same (v, w) noise
    rng = np.random.default_rng(0)
    T_flange = forward_kinematics(IRB120, q_true[0])
    draws = []
    for _ in range(300):
        noisy = T_flange.copy()
        noisy[:3, 3] += rng.normal(0, 0.002, 3)
        noisy = make_transform(None, noisy[:3, 3]) @ perturb_pose(np.eye(4), 0.0, 0.004, rng) \
            @ make_transform(None, -noisy[:3, 3]) @ noisy          # rotation about the flange
        res = est.solver_.solve(noisy, q_true[0])
        draws.append(res.q)
    emp = np.cov(np.array(draws).T)
    np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov)), rtol=0.2)


def _reference_kf(z, dt, a, sigma, x0, P0):
    """Textbook Kalman equations written out (no filterpy), for the agreement test."""
    n = z.shape[1]
    F = np.block([[np.eye(n), dt * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
    Q = a ** 2 * np.block([[dt ** 3 / 3 * np.eye(n), dt ** 2 / 2 * np.eye(n)],
                           [dt ** 2 / 2 * np.eye(n), dt * np.eye(n)]])
    H = np.hstack([np.eye(n), np.zeros((n, n))])
    R = sigma ** 2 * np.eye(n)
    x, P, out = x0.copy(), P0.copy(), []
    for zk in z:
        x, P = F @ x, F @ P @ F.T + Q                               # predict
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ (zk - H @ x)                                    # update
        P = (np.eye(2 * n) - K @ H) @ P
        out.append(x)
    return np.array(out), P


def test_kalman_filter_agrees_with_the_textbook_equations(rng):
    q, _ = smooth_random_path(40)
    z = q + rng.normal(0, 0.01, q.shape)
    kf = JointKalmanFilter(acceleration_std=0.8, measurement_std=0.01, prior_std=1.0,
                           prior_rate_std=0.5).reset()
    states = np.array([kf.step(DT, zk).state for zk in z])
    P0 = np.diag(np.r_[np.ones(6), np.full(6, 0.25)])
    ref, P = _reference_kf(z, DT, 0.8, 0.01, np.zeros(12), P0)
    np.testing.assert_allclose(states, ref, atol=1e-9)
    np.testing.assert_allclose(kf.estimate().cov, P, atol=1e-12)
    # filterpy's Q with block_size=n, order_by_dim=False is the block matrix written above
    Q = Q_continuous_white_noise(dim=2, dt=DT, spectral_density=0.64, block_size=6,
                                 order_by_dim=False)
    np.testing.assert_allclose(Q[:6, 6:], 0.64 * DT ** 2 / 2 * np.eye(6), atol=1e-15)


def test_kalman_filter_smooths_noisy_ik_joints(rng):
    q, _ = smooth_random_path(300)
    z = q + rng.normal(0, 0.01, q.shape)
    kf = JointKalmanFilter(acceleration_std=0.2, measurement_std=0.01)   # path: <= 0.8 rad/s^2
    kf.reset(GaussianBelief(np.r_[z[0], np.zeros(6)], np.diag(np.r_[np.full(6, 1e-4), np.ones(6)])))
    states = np.array([kf.step(DT, zk).state[:6] for zk in z])
    raw = np.sqrt(np.mean((z[50:] - q[50:]) ** 2))
    filtered = np.sqrt(np.mean((states[50:] - q[50:]) ** 2))
    assert filtered < 0.7 * raw                                     # 0.59 measured


def test_kalman_gate_rejects_a_jump():
    kf = JointKalmanFilter(gate=16.8).reset(GaussianBelief(np.zeros(12), 1e-4 * np.eye(12)))
    kf.predict(DT).update(np.zeros(6))
    before = kf.belief_
    kf.predict(DT)
    predicted = kf.belief_
    kf.update(np.full(6, 1.0))                                       # an IK branch flip
    assert kf.belief_ is predicted and kf.estimate().info["n_rejected"] == 1
    assert before is not predicted


def test_kalman_refuses_a_time_step_past_the_limit_and_keeps_the_belief():
    """Past ten days Q's condition number 4 dt^2 / 3 leaves float64 (dt = 1e8 s gave a
    covariance with a negative eigenvalue, 1e120 s an OverflowError): a ValueError naming
    the control and the limit, before anything changes. At the limit the covariance is
    still positive definite."""
    assert 8e5 < MAX_TIME_STEP_S < 9e5
    kf = JointKalmanFilter().reset()
    before, x, P = kf.belief_, kf.kf_.x.copy(), kf.kf_.P.copy()
    for dt in (1e120, 1e8, 1.01 * MAX_TIME_STEP_S):
        with pytest.raises(ValueError, match=r"control: .*at most 8\.66e\+05 s"):
            kf.predict(dt)
        assert kf.belief_ is before and kf.n_predicts_ == 0
        np.testing.assert_array_equal(kf.kf_.x, x)
        np.testing.assert_array_equal(kf.kf_.P, P)
    kf.predict(MAX_TIME_STEP_S)
    assert kf.belief_.is_normalized() and np.linalg.eigvalsh(kf.belief_.cov_).min() > 0


def test_camera_ik_work_does_not_grow_with_the_target_distance():
    """The reachability pre-check answers a target 1e9 m away without one LM iteration
    (the iterations are bounded by the solver's max_iterations * (restarts + 1) anyway)."""
    est = CameraIKEstimator(T_flange_camera=T_FLANGE_CAMERA).reset()
    before = est.belief_
    for distance in (1e3, 1e9, 1e150):
        e = est.step(DT, make_transform(None, [distance, 0.0, 0.5]))
        assert est.belief_ is before
        assert e.info["ik_reason"] == "out_of_reach" and e.info["ik_iterations"] == 0


@pytest.mark.parametrize("kwargs, field", [(dict(n_joints=0), "n_joints"),
                                           (dict(measurement_std=0.0), "measurement_std"),
                                           (dict(gate=-1.0), "gate")])
def test_kalman_bad_parameters_raise_at_reset(kwargs, field):
    with pytest.raises(ValueError, match=field):
        JointKalmanFilter(**kwargs).reset()


def test_camera_ik_bad_parameters_raise_at_reset():
    with pytest.raises(ValueError, match="T_flange_camera"):
        CameraIKEstimator(T_flange_camera=np.diag([2.0, 1, 1, 1])).reset()
    with pytest.raises(ValueError, match="prior"):
        CameraIKEstimator().reset(GaussianBelief(np.zeros(3), np.eye(3)))
