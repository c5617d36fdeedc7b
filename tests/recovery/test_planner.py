"""Decision, recovery plans and the closed loop against a fake perception."""

from __future__ import annotations

from dataclasses import replace

import pytest

from probrob.recovery.images import ImageProblem
from probrob.recovery.indicators import FaultKind, IndicatorResult
from probrob.recovery.models import wedge
from probrob.recovery.loop import run_recovery
from probrob.recovery.planner import (CameraSettings, Decision, ErrorHandling, PerceptionRequest, RecoveryLimits,
                                      RecoveryOperator, StopReason, plan_recovery)
from probrob.recovery.pose import pose_error
from probrob.recovery.recognition import build_view_model

from .fake_perception import FakePerception


@pytest.fixture(scope="module")
def vm():
    return build_view_model(wedge())


def _decision(*faults, problem=ImageProblem.NONE):
    ind = tuple(IndicatorResult(f, 1.0, 0.0, True, f.value) for f in faults)
    return Decision(not faults, tuple(faults), ind, problem, "x")


@pytest.mark.parametrize("fault,first", [
    (FaultKind.REFLECTION, RecoveryOperator.MOVE_CAMERA), (FaultKind.BLUR, RecoveryOperator.ADAPT_CAMERA),
    (FaultKind.CONTRAST, RecoveryOperator.ADAPT_CAMERA), (FaultKind.WRONG_IMAGE_PART, RecoveryOperator.MOVE_CAMERA),
    (FaultKind.HIDDEN_OBJECT, RecoveryOperator.MOVE_CAMERA),
    (FaultKind.IMPLAUSIBLE_DISTANCE, RecoveryOperator.NEXT_HYPOTHESIS),
    (FaultKind.UNSTABLE_POSE, RecoveryOperator.MOVE_CAMERA),
    (FaultKind.NOT_RECOGNISED, RecoveryOperator.NEXT_HYPOTHESIS)])
def test_plan_per_fault(fault, first):
    req = PerceptionRequest()
    plan = plan_recovery(_decision(fault), req, req)
    assert plan[0].operator is first and plan[0].fault is fault
    assert plan[-1].operator is RecoveryOperator.REPORT_EXTERNAL
    assert plan[0].request != req                                    # the action changes something
    assert plan_recovery(_decision(), req, req) == ()


def test_plan_orders_causes_first_and_reports_broken_cameras():
    req = PerceptionRequest()
    plan = plan_recovery(_decision(FaultKind.CONTRAST, FaultKind.WRONG_IMAGE_PART), req, req)
    assert plan[0].fault is FaultKind.WRONG_IMAGE_PART                 # low contrast of an empty region
    plan = plan_recovery(_decision(FaultKind.BAD_IMAGE, problem=ImageProblem.NOT_FINITE), req, req)
    assert [a.operator for a in plan] == [RecoveryOperator.REPORT_EXTERNAL]
    plan = plan_recovery(_decision(FaultKind.BAD_IMAGE, problem=ImageProblem.SATURATED), req, req)
    assert plan[0].operator is RecoveryOperator.ADAPT_CAMERA and plan[0].request.camera.exposure == 0.5


def test_ladders_run_out():
    req = PerceptionRequest()
    lim = RecoveryLimits(focus_offsets=(0.1, -0.1))
    d = _decision(FaultKind.BLUR)
    assert plan_recovery(d, req, req, {"focus": 1}, lim)[0].request.camera.focus == pytest.approx(0.5)
    assert plan_recovery(d, req, req, {"focus": 2}, lim)[0].operator is RecoveryOperator.REPORT_EXTERNAL
    last = replace(req, viewpoint=lim.n_viewpoints - 1)
    plan = plan_recovery(_decision(FaultKind.WRONG_IMAGE_PART), last, req, {}, lim)
    assert [a.operator for a in plan] == [RecoveryOperator.REPORT_EXTERNAL]


def test_clean_episode_needs_no_action(vm):
    f = FakePerception(vm)
    out = run_recovery(f)
    assert out.success and out.stop is StopReason.RELIABLE and out.actions == ()
    assert pose_error(out.T_camera_object, f.truth, vm.model).adds_mm < 2.0


@pytest.mark.parametrize("faults,operators", [
    (dict(blur_gain=25.0), [RecoveryOperator.ADAPT_CAMERA]),
    (dict(reflection_views=(0,)), [RecoveryOperator.MOVE_CAMERA]),
    (dict(contrast_gain=0.3), [RecoveryOperator.ADAPT_CAMERA]),
    (dict(wrong_part_views=(0,)), [RecoveryOperator.MOVE_CAMERA]),
    (dict(reflection_views=(0,), blur_gain=25.0), [RecoveryOperator.MOVE_CAMERA, RecoveryOperator.ADAPT_CAMERA]),
])
def test_each_fault_cleared_by_its_operator(vm, faults, operators):
    f = FakePerception(vm, **faults)
    out = run_recovery(f)
    assert out.stop is StopReason.RELIABLE, out.message
    # the operators that clear the injected faults, in order (a degraded image may also
    # leave the interpretation ambiguous: then motion stereo follows)
    ops = [a.operator for a in out.actions]
    assert ops[:len(operators)] == operators
    extra = [a for a in out.actions[len(operators):]]
    assert all(a.fault is FaultKind.AMBIGUOUS for a in extra)
    assert out.detected_faults and out.decisions[-1].reliable
    assert out.n_camera_moves == ops.count(RecoveryOperator.MOVE_CAMERA)
    assert pose_error(out.T_camera_object, f.truth, vm.model).adds_mm < 2.0


def test_black_image_exposure_ladder(vm):
    f = FakePerception(vm, black_below=0.05)
    out = run_recovery(f, PerceptionRequest(camera=CameraSettings(exposure=0.02)))
    assert out.success and [a.detail for a in out.actions] == ["exposure x0.04", "exposure x0.08"]
    assert out.decisions[0].faults == (FaultKind.BAD_IMAGE,)


def test_broken_camera_reported_at_once(vm):
    f = FakePerception(vm, broken=True)
    out = run_recovery(f)
    assert not out.success and out.stop is StopReason.REPORTED and f.calls == 1
    assert [a.operator for a in out.actions] == [RecoveryOperator.REPORT_EXTERNAL]


def test_persistent_fault_ends_bounded(vm):
    f = FakePerception(vm, reflection_views=(0, 1, 2, 3))
    lim = RecoveryLimits(max_actions=20)
    out = run_recovery(f, limits=lim)
    assert not out.success and out.stop is StopReason.REPORTED
    assert out.actions[-1].operator is RecoveryOperator.REPORT_EXTERNAL
    assert len(out.actions) <= lim.max_actions + 1 and f.calls == len(out.actions)
    assert out.n_camera_moves == lim.n_viewpoints - 1
    out = run_recovery(FakePerception(vm, reflection_views=(0, 1, 2, 3)), limits=RecoveryLimits(max_actions=2))
    assert out.stop is StopReason.BUDGET and len(out.actions) == 2 and out.T_camera_object is None


def test_modes_and_failing_perception(vm):
    out = run_recovery(FakePerception(vm, blur_gain=25.0), mode=ErrorHandling.INDICATORS)
    assert not out.success and out.detected_faults[0] is FaultKind.BLUR
    assert [a.operator for a in out.actions] == [RecoveryOperator.REPORT_EXTERNAL]
    out = run_recovery(FakePerception(vm, raises=True))
    assert out.stop is StopReason.PERCEPTION_FAILED and "camera unplugged" in out.message
    with pytest.raises(ValueError, match="mode"):
        run_recovery(FakePerception(vm), mode="full")
    # without checks a pose is accepted even from a blurred image (or none at all)
    out = run_recovery(FakePerception(vm, blur_gain=25.0), mode=ErrorHandling.NONE)
    assert out.stop is StopReason.ACCEPTED_UNCHECKED and out.decisions == ()


def test_uncalibrated_camera_reported(vm):
    from dataclasses import replace as with_fields

    class Uncalibrated(FakePerception):
        def capture(self, request):
            return with_fields(super().capture(request), K=None)

    out = run_recovery(Uncalibrated(vm))
    assert out.stop is StopReason.REPORTED and out.decisions[0].faults[0] is FaultKind.UNCALIBRATED
    assert [a.operator for a in out.actions] == [RecoveryOperator.REPORT_EXTERNAL]


def test_unstable_far_coplanar_pose_cleared_by_motion_stereo():
    from probrob.recovery.indicators import Thresholds
    from probrob.recovery.models import plate
    vm_plate = build_view_model(plate())
    eyes = ((0.05, 0.03, 1.6), (0.5, 0.03, 1.5), (-0.5, 0.2, 1.4), (0.1, -0.5, 1.4))
    f = FakePerception(vm_plate, eyes=eyes, seed=0)
    # one image: rotation sd 0.84 deg; with the second image 0.27-0.34 deg, depending on which
    # of the verified starts refines best (0.33 since symmetric twins no longer fill the list)
    out = run_recovery(f, thresholds=Thresholds(max_rotation_sd_deg=0.4))
    assert out.stop is StopReason.RELIABLE
    assert [a.detail for a in out.actions] == ["second image (motion stereo)"]
    assert out.actions[0].operator is RecoveryOperator.MOVE_CAMERA and out.n_camera_moves == 1
    sd = [next(r.value for r in d.indicators if r.fault is FaultKind.UNSTABLE_POSE) for d in out.decisions]
    assert out.decisions[0].faults == (FaultKind.UNSTABLE_POSE,) and sd[1] < 0.5 * sd[0]
    assert pose_error(out.T_camera_object, f.truth, vm_plate.model).adds_mm < 2.0


def test_occluded_object_recovered_by_a_camera_move(vm):
    f = FakePerception(vm, occluded_views=(0,))
    out = run_recovery(f)
    assert out.stop is StopReason.RELIABLE and out.n_camera_moves == 1
    assert out.actions[-1].operator is RecoveryOperator.MOVE_CAMERA
    assert not out.decisions[0].reliable
    assert pose_error(out.T_camera_object, f.truth, vm.model).adds_mm < 2.0


def test_settings_validated():
    with pytest.raises(ValueError, match="exposure"):
        CameraSettings(exposure=0.0)
    with pytest.raises(ValueError, match="focus"):
        CameraSettings(focus=float("nan"))
    with pytest.raises(ValueError, match="max_actions"):
        RecoveryLimits(max_actions=-1)
    with pytest.raises(ValueError, match="n_viewpoints"):
        RecoveryLimits(n_viewpoints=0)
