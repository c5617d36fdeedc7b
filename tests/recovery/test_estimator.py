"""The recovery state as an Estimator and the three levels as Policies, on rendered images.

The sample episode: a synthetic scene with a blurred first view; the camera moves to an
overview viewpoint (no image yet), takes a black image at a tiny exposure (not recognised:
the moved pose stays), then a good one. Every image is a real render of
:mod:`probrob.recovery.synthetic` (the interpretation keeps one hypothesis per image, to
keep the conformance runs short).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core import GaussianBelief
from probrob.core.se3 import invert, pose_to_vector, vector_to_pose
from probrob.recovery.estimator import DEFAULT_PRIOR, ExecutedAction, RecoveryBelief, RecoveryEstimator, move_pose
from probrob.recovery.indicators import FaultKind, IndicatorContext
from probrob.recovery.models import wedge
from probrob.recovery.observations import ImageObservation
from probrob.recovery.planner import CameraSettings, RecoveryAction, RecoveryLimits, RecoveryOperator, StopReason
from probrob.recovery.policies import AcceptUnchecked, RecoveryPlanner, ReportFaults, Stop
from probrob.recovery.recognition import Interpretation, build_view_model
from probrob.recovery.synthetic import InjectedFault, SyntheticPerception, make_scene
from probrob.testing import CheckBeliefs, CheckEpisode, check_estimator, check_policy


@pytest.fixture(scope="module")
def vm():
    return build_view_model(wedge())


@pytest.fixture(scope="module")
def sample(vm):
    """(episode, perception, scene): the check episode described in the module docstring."""
    scene = make_scene(vm, (InjectedFault.BLUR,), rng=3)
    p = SyntheticPerception(scene)
    req0 = replace(scene.initial_request(), interpretation=Interpretation(max_hypotheses=1))
    move = RecoveryAction(RecoveryOperator.MOVE_CAMERA, FaultKind.BLUR, "viewpoint 1", replace(req0, viewpoint=1),
                          ("move",))
    dark = RecoveryAction(RecoveryOperator.ADAPT_CAMERA, FaultKind.CONTRAST, "exposure x0.01",
                          replace(move.request, camera=replace(move.request.camera, exposure=0.01)),
                          ("exposure_down",))
    light = RecoveryAction(RecoveryOperator.ADAPT_CAMERA, FaultKind.BAD_IMAGE, "exposure x1.00",
                           replace(dark.request, camera=replace(dark.request.camera, exposure=1.0)),
                           ("exposure_up",))
    obs0 = p.capture(req0)
    obs2 = p.capture(dark.request)
    obs3 = p.capture(light.request)
    motion = invert(obs2.T_world_camera) @ obs0.T_world_camera
    episode = CheckEpisode(
        controls=[ExecutedAction(req0), ExecutedAction.of(move, motion), ExecutedAction.of(dark),
                  ExecutedAction.of(light)],
        observations=[obs0, None, obs2, obs3],
        bad_controls=[None, "move", move, np.eye(4)],
        bad_observations=[np.zeros((480, 640), np.uint8), p(req0), replace(obs0, K=-np.eye(3))])
    return episode, p, scene


def _run(vm, episode):
    est = RecoveryEstimator(vm).reset(rng=0)
    beliefs, estimates = [], []
    for u, z in zip(episode.controls, episode.observations):
        estimates.append(est.step(u, z))
        beliefs.append(est.belief_)
    return est, beliefs, estimates


def test_passes_check_estimator(vm, sample):
    check_estimator(RecoveryEstimator(vm), sample[0])


def test_the_belief_follows_the_images_and_the_moves(vm, sample):
    episode, p, scene = sample
    est, beliefs, estimates = _run(vm, episode)
    first, moved, dark, last = estimates
    # the blurred first view: recognised, the blur suspected, the refinement's covariance
    assert first.info["recognised"] and first.info["faults"] == ("blur",) and not first.info["reliable"]
    loc = beliefs[0].localisation
    np.testing.assert_allclose(first.state, pose_to_vector(loc.T_camera_object))
    np.testing.assert_allclose(first.cov, 0.5 * (loc.pose.covariance + loc.pose.covariance.T))
    # the move: the pose follows the known camera motion, before any image from there
    motion = episode.controls[1].T_new_old
    np.testing.assert_allclose(vector_to_pose(moved.state), motion @ loc.T_camera_object, atol=1e-12)
    assert beliefs[1].request.viewpoint == 1 and beliefs[1].actions == (episode.controls[1].action,)
    # the black image: not recognised, the moved pose kept, a bad image suspected
    assert not dark.info["recognised"] and dark.info["faults"] == ("bad image",)
    np.testing.assert_allclose(dark.state, moved.state, rtol=0, atol=1e-12)   # (numpy versions round the no-op move differently)
    assert dark.info["T_camera_object"] is None
    # the good overview image agrees with the pose moved from the first view
    assert last.info["recognised"] and last.info["reliable"] and last.info["n_images"] == 3
    T_pred, T_seen = vector_to_pose(moved.state), last.info["T_camera_object"]
    assert np.linalg.norm(T_pred[:3, 3] - T_seen[:3, 3]) < 0.005
    angle = Rotation.from_matrix(T_pred[:3, :3].T @ T_seen[:3, :3]).magnitude()
    assert np.degrees(angle) < 1.0
    assert beliefs[-1].initial_request == episode.controls[0].request
    assert beliefs[-1].ladder_steps() == {"move": 1, "exposure_down": 1, "exposure_up": 1}
    assert beliefs[-1].n_camera_moves == 1


def test_move_pose_propagates_the_covariance_to_first_order(rng=np.random.default_rng(4)):
    mean = np.array([0.02, -0.01, 0.6, 0.4, -1.1, 2.0])
    A = rng.normal(size=(6, 6)) * 1e-3
    prior = GaussianBelief(mean, A @ A.T)
    M = vector_to_pose([0.1, 0.05, -0.2, 0.3, 0.2, -0.5])
    moved = move_pose(prior, M)
    # finite differences of x -> vec(M pose(x))
    J = np.empty((6, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = 1e-6
        J[:, k] = (pose_to_vector(M @ vector_to_pose(mean + d)) - pose_to_vector(M @ vector_to_pose(mean - d))) / 2e-6
    np.testing.assert_allclose(moved.cov_, J @ prior.cov_ @ J.T, rtol=1e-5, atol=1e-14)
    np.testing.assert_allclose(vector_to_pose(moved.mean_), M @ vector_to_pose(mean), atol=1e-12)
    extra = np.eye(6) * 1e-6
    np.testing.assert_allclose(move_pose(prior, M, extra).cov_, moved.cov_ + extra)


def test_an_unusable_refinement_covariance_falls_back_to_the_prior(vm, sample):
    episode = sample[0]
    est = RecoveryEstimator(vm).reset(rng=0).update(episode.observations[0])
    loc = est.belief_.localisation
    broken = replace(loc, pose=replace(loc.pose, covariance=np.full((6, 6), np.inf)))
    np.testing.assert_array_equal(est._pose_of(broken).cov_, DEFAULT_PRIOR.cov_)
    negative = replace(loc, pose=replace(loc.pose, covariance=-np.eye(6)))
    np.testing.assert_array_equal(est._pose_of(negative).cov_, DEFAULT_PRIOR.cov_)


def test_bad_parameters_and_controls(vm):
    with pytest.raises(ValueError, match="view_model"):
        RecoveryEstimator("wedge").reset()
    with pytest.raises(ValueError, match="prior"):
        RecoveryEstimator(vm).reset(prior=GaussianBelief(np.zeros(3), np.eye(3)))
    with pytest.raises(ValueError, match="cov"):
        RecoveryEstimator(vm, motion_cov=-np.eye(6)).reset()
    with pytest.raises(ValueError, match="request"):
        ExecutedAction(CameraSettings(), np.eye(4))
    req = make_scene(vm, rng=0).initial_request()
    with pytest.raises(ValueError, match="T_new_old"):
        ExecutedAction(req, np.diag([2.0, 1.0, 1.0, 1.0]))
    report = RecoveryAction(RecoveryOperator.REPORT_EXTERNAL, FaultKind.BLUR, "x", req, ("report",))
    with pytest.raises(ValueError, match="REPORT_EXTERNAL"):
        ExecutedAction.of(report)
    with pytest.raises(ValueError, match="T_world_camera"):
        ImageObservation(np.zeros((480, 640)), None, IndicatorContext(), req, np.eye(3))
    with pytest.raises(ValueError, match="context"):
        ImageObservation(np.zeros((480, 640)), None, None, req, np.eye(4))


# -- the policies ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def beliefs(vm, sample):
    return _run(vm, sample[0])[1]


def _cases(beliefs):
    return CheckBeliefs(beliefs=[beliefs[0], beliefs[2], beliefs[3]],
                        bad_beliefs=[RecoveryBelief(DEFAULT_PRIOR), DEFAULT_PRIOR, None, "blur"])


@pytest.mark.parametrize("policy", [AcceptUnchecked(), ReportFaults(), RecoveryPlanner()], ids=type)
def test_policies_pass_check_policy(policy, beliefs):
    check_policy(policy, _cases(beliefs))


def test_what_each_level_does_with_the_blurred_view(beliefs):
    blurred, dark, good = beliefs[0], beliefs[2], beliefs[3]
    assert AcceptUnchecked().reset().propose(blurred) == Stop(StopReason.ACCEPTED_UNCHECKED, "ok")
    stop = ReportFaults().reset().propose(blurred)
    assert stop.reason is StopReason.REPORTED and stop.report.operator is RecoveryOperator.REPORT_EXTERNAL
    assert stop.message.startswith("blur: ")
    act = RecoveryPlanner().reset().propose(blurred)
    assert act.operator is RecoveryOperator.ADAPT_CAMERA and act.fault is FaultKind.BLUR
    assert act.request.camera.focus == pytest.approx(blurred.request.camera.focus + 0.1)
    # the black image: more exposure from the ladder's first step not yet used
    act = RecoveryPlanner().reset().propose(dark)
    assert act.operator is RecoveryOperator.ADAPT_CAMERA and act.key == ("exposure_up",)
    for policy in (ReportFaults(), RecoveryPlanner()):
        assert policy.reset().propose(good) == Stop(StopReason.RELIABLE, "reliable")
    assert RecoveryPlanner(RecoveryLimits(max_actions=2)).reset().propose(dark).reason is StopReason.BUDGET  # two taken
