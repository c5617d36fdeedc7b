"""The synthetic fault-injecting perception and the episode summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

from probrob.recovery.episodes import run_episode, run_episodes, summarise
from probrob.recovery.indicators import FaultKind
from probrob.recovery.models import wedge
from probrob.recovery.loop import run_recovery
from probrob.recovery.planner import ErrorHandling, StopReason, decide
from probrob.recovery.pose import pose_error
from probrob.recovery.recognition import build_view_model
from probrob.recovery.synthetic import EXPECTED_FAULT, InjectedFault, SyntheticPerception, make_scene


@pytest.fixture(scope="module")
def vm():
    return build_view_model(wedge())


def test_scenes_and_images_are_seeded(vm):
    a, b = make_scene(vm, ["blur"], rng=4), make_scene(vm, ["blur"], rng=4)
    np.testing.assert_array_equal(a.T_world_object, b.T_world_object)
    assert a.faults == {InjectedFault.BLUR} and abs(a.focus_error) == pytest.approx(0.2)
    ia = SyntheticPerception(a)(a.initial_request()).image
    ib = SyntheticPerception(b)(b.initial_request()).image
    np.testing.assert_array_equal(ia, ib)
    c = make_scene(vm, ["wrong part"], rng=4)
    shift = np.linalg.norm(c.T_world_object[:2, 3] - c.T_world_expected[:2, 3])
    assert 0.15 - 0.03 < shift < 0.15 + 0.03


@pytest.mark.parametrize("fault", [InjectedFault.REFLECTION, InjectedFault.DARK, InjectedFault.WRONG_PART])
def test_injected_fault_identified_and_recovered(vm, fault):
    scene = make_scene(vm, [fault], rng=8)
    p = SyntheticPerception(scene)
    first = decide(p(scene.initial_request()))
    assert EXPECTED_FAULT[fault] in first.faults and not first.reliable
    p = SyntheticPerception(scene)
    out = run_recovery(p, scene.initial_request())
    assert out.stop is StopReason.RELIABLE, out.message
    assert pose_error(out.T_camera_object, p.truth, vm.model).adds_mm < 5.0


def test_clean_scene_accepted_without_action(vm):
    scene = make_scene(vm, [], rng=8)
    out = run_recovery(SyntheticPerception(scene), scene.initial_request())
    assert out.stop is StopReason.RELIABLE and out.actions == ()


def test_episode_records_and_summary(vm):
    r = run_episode(vm, ["low light"], ErrorHandling.INDICATORS, seed=3)
    assert r.detected and r.identified and not r.returned_pose and not r.success and r.n_actions == 0
    recs = run_episodes(vm, [(), ("low light",)], runs=1, rng=2)
    assert len(recs) == 2 * len(ErrorHandling)
    s = summarise(recs)
    json.dumps(s, allow_nan=True)                                   # JSON-ready
    assert set(s["faults"]) == {"none", "low light"}
    full = s["faults"]["low light"]["full"]
    assert full["episodes"] == 1 and full["detection_rate"] == 1.0 and full["success_rate"] == 1.0
    assert s["faults"]["low light"]["indicators"]["success_rate"] == 0.0
    assert s["false_alarm_rate"] == 0.0 and s["detection_rate"] == 1.0 and s["recovery_rate"] == 1.0
    assert FaultKind.CONTRAST is EXPECTED_FAULT[InjectedFault.LOW_LIGHT]


def test_custom_perception_factory(vm):
    from .fake_perception import FakePerception
    from probrob.recovery.planner import PerceptionRequest

    def factory(view_model, faults, seed):
        return FakePerception(view_model, blur_gain=25.0, seed=seed), PerceptionRequest()

    r = run_episode(vm, ["blur"], ErrorHandling.FULL, seed=1, perception_factory=factory)
    assert r.success and r.flagged[0] == "blur" and r.n_actions >= 1
