"""The recovery loop's perception in the PyBullet world: calibration, localisation, faults."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from probrob.recovery import (ErrorHandling, FaultKind, InjectedFault, LocalisationStatus,
                              build_view_model, decide, run_episode)
from probrob.recovery.handeye import HandEyeMethod
from probrob.recovery.indicators import blur_indicator
from probrob.recovery.models import box
from probrob.recovery.planner import CameraSettings, PerceptionRequest
from probrob.recovery.pose import pose_error
from probrob.recovery.synthetic import EXPECTED_FAULT
from probrob.sim.recovery.perception import SimPerceptionFactory


@pytest.fixture(scope="module")
def view_model():
    return build_view_model(box())


@pytest.fixture(scope="module")
def factory(tmp_path_factory):
    with SimPerceptionFactory(n_calibration_views=6, calibration_seed=3,
                              cache_dir=tmp_path_factory.mktemp("cache")) as f:
        yield f


def test_calibration_in_the_world_recovers_K_dist_and_the_hand_eye_transform(factory):
    cal = factory.calibration
    s = cal.intrinsics_score
    assert len(cal.intrinsics.used_views) == 6
    assert s.focal_error_px < 2.0 and s.principal_point_error_px < 2.0
    assert s.mapping_error_px < 0.5                     # true vs estimated lens model over the image
    assert set(cal.hand_eye_scores) == set(HandEyeMethod)
    for m, e in cal.hand_eye_scores.items():
        assert e.translation_error_mm < 3.0 and e.rotation_error_deg < 0.3, m
    # the nominal (design) X the robot planned the views with is off by degrees
    nominal = factory.world.T_flange_camera_nominal
    assert not np.allclose(nominal[:3, :3], cal.T_flange_camera[:3, :3], atol=0.01)


@pytest.mark.parametrize("seed", [3])
def test_a_clean_initial_view_localises_the_part_within_5_mm(factory, view_model, seed):
    perception, request = factory(view_model, (), seed)
    obs = perception(request)
    assert obs.localisation.status is LocalisationStatus.OK
    err = pose_error(obs.localisation.T_camera_object, perception.truth, view_model.model)
    assert err.adds_mm < 5.0
    d = decide(obs)
    assert d.reliable, d.message
    assert obs.image.shape == (480, 640) and obs.context.expected_distance == pytest.approx(0.55, abs=0.06)


@pytest.mark.parametrize("fault", list(InjectedFault))
def test_each_injected_fault_fires_its_indicator_on_the_initial_view(factory, view_model, fault):
    perception, request = factory(view_model, (fault,), 2)
    d = decide(perception(request))
    assert EXPECTED_FAULT[fault] in d.faults, (fault, d.faults, d.message)
    assert not d.reliable


def test_the_same_seed_gives_the_same_images_and_a_move_clears_the_reflection(factory, view_model):
    a, req = factory(view_model, (InjectedFault.REFLECTION,), 5)
    b, _ = factory(view_model, (InjectedFault.REFLECTION,), 5)
    oa, ob = a(req), b(req)
    np.testing.assert_array_equal(oa.image, ob.image)
    np.testing.assert_allclose(a.truth, b.truth)
    moved = a(replace(req, viewpoint=1))
    d = decide(moved)
    assert FaultKind.REFLECTION not in d.faults
    assert pose_error(moved.localisation.T_camera_object, a.truth, view_model.model).adds_mm < 5.0


def test_an_uncalibrated_camera_says_so(factory, view_model):
    f = SimPerceptionFactory.__new__(SimPerceptionFactory)          # share the world, no calibration
    f.world, f.config, f.calibration, f.workpiece = factory.world, factory.config, None, "box"
    perception, request = f(view_model, (), 1)
    obs = perception(request)
    assert obs.localisation.status is LocalisationStatus.UNCALIBRATED
    assert decide(obs).faults[0] is FaultKind.UNCALIBRATED


def test_full_error_handling_recovers_a_blurred_episode(factory, view_model):
    rec = run_episode(view_model, [InjectedFault.BLUR], ErrorHandling.FULL, seed=4, perception_factory=factory)
    assert rec.detected and rec.identified
    assert rec.success and rec.adds_mm < 5.0 and rec.n_actions >= 1
    assert rec.stop == "reliable" and rec.n_camera_moves == 0            # the focus ladder, no move


def test_bad_requests_raise(factory, view_model):
    perception, _ = factory(view_model, (), 1)
    with pytest.raises(ValueError, match="request"):
        perception("viewpoint 0")
    with pytest.raises(ValueError, match="calibration"):
        SimPerceptionFactory(calibration="yes please")


def test_overview_views_in_focus_are_not_blurred_and_defocused_ones_are(factory, view_model):
    """Issue 6: a thin dark side face between the bright top and the floor is no blur."""
    perception, _ = factory(view_model, (), 100)
    for v in (1, 2, 3):
        sharp = perception(PerceptionRequest(viewpoint=v, camera=CameraSettings(focus=0.65)))
        r = blur_indicator(sharp.image, sharp.context)
        assert not r.faulty, f"viewpoint {v} in focus: {r.message}"
        assert r.value > 0.4
    for v in (1, 3):
        blurred = perception(PerceptionRequest(viewpoint=v, camera=CameraSettings(focus=0.3)))
        r = blur_indicator(blurred.image, blurred.context)
        assert r.faulty, f"viewpoint {v} focused at 0.3 m: {r.message}"
