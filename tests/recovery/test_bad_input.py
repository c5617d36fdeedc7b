"""Bad input through the whole loop (issue 6, "Bad input"): black, saturated, NaN or wrongly
sized images, an uncalibrated camera, a loop that would not end -- clear outcomes, never a
hang or a silent wrong pose."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from probrob.recovery.images import ImageProblem
from probrob.recovery.indicators import FaultKind
from probrob.recovery.localisation import LocalisationStatus, localise
from probrob.recovery.models import wedge
from probrob.recovery.loop import run_recovery
from probrob.recovery.planner import (CameraSettings, ErrorHandling, PerceptionRequest, RecoveryLimits,
                                      RecoveryOperator, StopReason)
from probrob.recovery.pose import pose_error
from probrob.recovery.recognition import build_view_model

from .fake_perception import K, FakePerception


@pytest.fixture(scope="module")
def vm():
    return build_view_model(wedge())


class Saturating(FakePerception):
    """A sensor that saturates completely at exposure >= 1 (too much light)."""

    def capture(self, request):
        obs = super().capture(request)
        if request.camera.exposure < 1.0:
            return obs
        return replace(obs, image=np.full_like(obs.image, 255))


class WrongSize(FakePerception):
    """A camera that delivers half-size images (a driver misconfigured)."""

    def capture(self, request):
        obs = super().capture(request)
        return replace(obs, image=np.ascontiguousarray(obs.image[::2, ::2]))


def test_saturated_image_cleared_by_a_lower_exposure(vm):
    f = Saturating(vm)
    out = run_recovery(f)
    d0 = out.decisions[0]
    assert d0.faults == (FaultKind.BAD_IMAGE,) and d0.image_problem is ImageProblem.SATURATED
    assert out.actions[0].operator is RecoveryOperator.ADAPT_CAMERA and out.actions[0].detail == "exposure x0.50"
    assert out.stop is StopReason.RELIABLE and pose_error(out.T_camera_object, f.truth, vm.model).adds_mm < 2.0


def test_wrongly_sized_image_reported_at_once(vm):
    f = WrongSize(vm)
    out = run_recovery(f)
    assert out.stop is StopReason.REPORTED and out.T_camera_object is None and not out.success and f.calls == 1
    assert out.decisions[0].image_problem is ImageProblem.WRONG_SIZE
    assert "expected (width, height) (640, 480)" in out.message
    assert [a.operator for a in out.actions] == [RecoveryOperator.REPORT_EXTERNAL]


@pytest.mark.parametrize("kwargs", [dict(broken=True), dict(black_below=2.0)])
@pytest.mark.parametrize("mode", list(ErrorHandling))
def test_no_pose_from_a_nan_or_black_image_at_any_level(vm, kwargs, mode):
    out = run_recovery(FakePerception(vm, **kwargs), mode=mode, limits=RecoveryLimits(max_actions=0))
    assert out.T_camera_object is None and not out.success
    if mode is not ErrorHandling.NONE:
        assert out.decisions[0].faults == (FaultKind.BAD_IMAGE,)


def test_localise_never_returns_a_pose_from_a_bad_image(vm):
    nan = np.full((480, 640), np.nan)
    loc = localise(nan, K, vm)
    assert loc.status is LocalisationStatus.BAD_IMAGE and loc.pose is None and "NaN" in loc.message
    black = np.zeros((480, 640), np.uint8)
    loc = localise(black, K, vm)
    assert not loc.ok and loc.pose is None
    assert localise(black, None, vm).status is LocalisationStatus.UNCALIBRATED
    with pytest.raises(ValueError, match="K"):
        localise(black, np.eye(2), vm)


def test_uncalibrated_camera_at_every_level(vm):
    class Uncalibrated(FakePerception):
        def capture(self, request):
            return replace(super().capture(request), K=None)

    for mode in ErrorHandling:
        out = run_recovery(Uncalibrated(vm), mode=mode)
        assert out.T_camera_object is None and not out.success
    out = run_recovery(Uncalibrated(vm))
    assert out.stop is StopReason.REPORTED and "calibrated" in out.message


def test_a_loop_that_would_not_end_is_bounded_and_says_so(vm):
    f = FakePerception(vm, reflection_views=(0, 1, 2, 3))
    out = run_recovery(f, limits=RecoveryLimits(max_actions=3))
    assert out.stop is StopReason.BUDGET and len(out.actions) == 3 and f.calls == 4
    assert out.message.startswith("no reliable pose after 3 actions")
    assert out.T_camera_object is None
    out = run_recovery(FakePerception(vm, reflection_views=(0, 1, 2, 3)), limits=RecoveryLimits(max_actions=0))
    assert out.stop is StopReason.BUDGET and out.actions == ()
    # exposure requests stay finite and positive however long the ladder
    with pytest.raises(ValueError, match="exposure"):
        PerceptionRequest(camera=CameraSettings(exposure=float("inf")))
