"""Grading tests of the recovery_decision exercise.

Run by ``probrob exercise check recovery_decision DIR`` (the student's
``DIR/recovery_decision.py``) and by CI on the reference. ``exercise_impl`` is the function
under test. The observations come from the synthetic perception of ``probrob.recovery``
(rendered wedge workpieces, localised by the library), with and without injected faults.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from probrob.recovery.images import ImageProblem
from probrob.recovery.indicators import (FaultKind, IndicatorResult, Thresholds, ambiguity_indicator, blur_indicator,
                                         contrast_indicator, distance_indicator, hidden_object_indicator,
                                         image_indicator, reflection_indicator, stability_indicator,
                                         wrong_part_indicator)
from probrob.recovery.localisation import Localisation, LocalisationStatus
from probrob.recovery.models import wedge
from probrob.recovery.planner import Decision, Observation
from probrob.recovery.recognition import build_view_model
from probrob.recovery.synthetic import SyntheticPerception, make_scene

#: (name, injected faults, what the library's first decision must show): the scene is the first
#: of seeds 0-5 whose first view shows it (a clean reliable view, a clean view of any verdict,
#: one view per fault)
CASES = [
    ("clean", (), lambda d: d.reliable),
    ("clean-any", (), lambda d: True),
    ("reflection", ("reflection",), lambda d: FaultKind.REFLECTION in d.faults),
    ("blur", ("blur",), lambda d: FaultKind.BLUR in d.faults),
    ("occlusion", ("occlusion",), lambda d: d.faults[-1:] == (FaultKind.NOT_RECOGNISED,)),
    ("wrong-part", ("wrong part",), lambda d: FaultKind.WRONG_IMAGE_PART in d.faults),
    ("low-light", ("low light",), lambda d: d.faults == (FaultKind.CONTRAST,)),
    ("dark", ("dark",), lambda d: d.faults == (FaultKind.BAD_IMAGE,)),
]


@pytest.fixture
def decide(exercise_impl):
    return exercise_impl


@pytest.fixture(scope="module")
def observations(exercise_reference):
    """name -> the first Observation of a scene (what the loop decides on first)."""
    vm = build_view_model(wedge())
    ref = exercise_reference
    out = {}
    for name, faults, shows in CASES:
        for seed in range(6):
            scene = make_scene(vm, faults, rng=seed)
            obs = SyntheticPerception(scene)(scene.initial_request())
            if shows(ref(obs, Thresholds())):
                out[name] = obs
                break
        else:
            raise AssertionError(f"no scene of seeds 0-5 gives the case {name!r}: the library changed")
    return out


def _same_result(a: IndicatorResult, b: IndicatorResult) -> bool:
    same_value = (math.isnan(a.value) and math.isnan(b.value)) or a.value == b.value
    return (a.fault, a.threshold, a.faulty, a.message) == (b.fault, b.threshold, b.faulty, b.message) and same_value


def _assert_same_decision(got, want, name):
    assert isinstance(got, Decision), f"expected a Decision, got {type(got).__name__}"
    assert got.faults == want.faults, f"{name}: faults {got.faults}, expected {want.faults}"
    assert got.reliable == want.reliable, f"{name}: reliable {got.reliable}, expected {want.reliable}"
    assert got.image_problem is want.image_problem, f"{name}: image_problem"
    assert len(got.indicators) == len(want.indicators), f"{name}: run every indicator (run_indicators)"
    assert all(_same_result(a, b) for a, b in zip(got.indicators, want.indicators)), f"{name}: indicators"
    assert got.message == want.message, f"{name}: message {got.message!r}, expected {want.message!r}"


def _uncalibrated(obs):
    loc = Localisation(LocalisationStatus.UNCALIBRATED, "camera not calibrated: no K", np.zeros((0, 2, 2)), (), -1,
                       None)
    return replace(obs, localisation=loc)


def _not_verified(obs):
    return replace(obs, localisation=replace(obs.localisation, status=LocalisationStatus.NOT_VERIFIED,
                                             message="best matched fraction 0.41, rms 2.10 px"))


def test_agrees_with_probrob(decide, exercise_reference, observations):
    for name, obs in observations.items():
        for th in (Thresholds(), Thresholds(min_contrast=30.0, reflection_area_px=400.0)):
            _assert_same_decision(decide(obs, th), exercise_reference(obs, th), name)


def test_agrees_with_probrob_on_edited_observations(decide, exercise_reference, observations):
    clean = observations["clean"]
    for name, obs in [("uncalibrated", _uncalibrated(clean)), ("not verified", _not_verified(clean)),
                      ("occluded, uncalibrated", _uncalibrated(observations["occlusion"]))]:
        _assert_same_decision(decide(obs, Thresholds()), exercise_reference(obs, Thresholds()), name)


def test_faults_are_the_faulty_indicators_one_by_one(decide, observations):
    """The indicators computed one at a time, in run_indicators' order, plus NOT_RECOGNISED."""
    th = Thresholds()
    for name, obs in observations.items():
        im, loc, ctx = obs.image, obs.localisation, obs.context
        results = [image_indicator(im, ctx)]
        if not results[0].faulty:
            results += [reflection_indicator(im, ctx, th), blur_indicator(im, ctx, th), contrast_indicator(im, ctx, th),
                        wrong_part_indicator(loc.lines, ctx, th), hidden_object_indicator(loc, th),
                        distance_indicator(loc, ctx, th), stability_indicator(loc, th), ambiguity_indicator(loc, th)]
        want = [r.fault for r in results if r.faulty]
        if not loc.ok and FaultKind.BAD_IMAGE not in want:
            want.append(FaultKind.NOT_RECOGNISED)
        assert decide(obs, th).faults == tuple(want), name


def test_reliable_iff_no_fault(decide, observations):
    seen = set()
    for name, obs in observations.items():
        d = decide(obs, Thresholds())
        assert d.reliable == (len(d.faults) == 0), f"{name}: reliable must mean no fault"
        assert d.reliable == (d.message == "reliable"), f"{name}: message 'reliable' only when reliable"
        seen.add(d.reliable)
    assert seen == {True, False}
    assert decide(observations["clean"], Thresholds()).reliable, "a clean, verified view is reliable"


def test_never_reliable_without_a_verified_pose(decide, observations):
    obs = _not_verified(observations["clean"])
    d = decide(obs, Thresholds())
    assert not d.reliable
    assert d.faults == (FaultKind.NOT_RECOGNISED,), (
        f"every indicator passes, but the pose was not verified: got {d.faults}")
    assert d.message == obs.localisation.message, "no indicator is faulty: the localisation's message"
    occluded = decide(observations["occlusion"], Thresholds())
    assert occluded.faults[-1] is FaultKind.NOT_RECOGNISED and not occluded.reliable


def test_uncalibrated_goes_first(decide, observations):
    for name in ("clean", "occlusion", "low-light"):
        d = decide(_uncalibrated(observations[name]), Thresholds())
        assert not d.reliable and d.faults[0] is FaultKind.UNCALIBRATED, f"{name}: UNCALIBRATED first, got {d.faults}"
        assert FaultKind.NOT_RECOGNISED not in d.faults, "uncalibrated is the reason; not also NOT_RECOGNISED"


@pytest.mark.parametrize("image,problem", [
    (np.zeros((480, 640), np.uint8), ImageProblem.BLACK),
    (np.full((480, 640), 255, np.uint8), ImageProblem.SATURATED),
    (np.full((480, 640), np.nan), ImageProblem.NOT_FINITE),
    (np.full((240, 320), 100, np.uint8), ImageProblem.WRONG_SIZE),
], ids=["black", "saturated", "nan", "wrong-size"])
def test_bad_image_alone(decide, observations, image, problem):
    obs = replace(observations["clean"], image=image)          # the localisation of a good image
    d = decide(obs, Thresholds())
    assert d.faults == (FaultKind.BAD_IMAGE,), f"a bad image gives BAD_IMAGE alone, got {d.faults}"
    assert d.image_problem is problem and len(d.indicators) == 1 and not d.reliable
    dark = decide(observations["dark"], Thresholds())
    assert dark.faults == (FaultKind.BAD_IMAGE,) and dark.image_problem is ImageProblem.BLACK


def test_thresholds_are_used(decide, observations):
    clean, dim = observations["clean"], observations["low-light"]
    strict = decide(clean, Thresholds(min_contrast=255.0))
    assert FaultKind.CONTRAST in strict.faults and not strict.reliable, "pass th to the indicators"
    assert not decide(dim, Thresholds()).reliable
    loose = decide(dim, Thresholds(min_contrast=1.0))
    assert loose.reliable, f"with min_contrast 1 the dim view passes, got {loose.faults}"
    assert FaultKind.REFLECTION in decide(observations["reflection"], Thresholds()).faults
    assert FaultKind.REFLECTION not in decide(observations["reflection"], Thresholds(reflection_area_px=1e9)).faults


def test_message_names_the_faults(decide, observations):
    for name in ("reflection", "blur", "wrong-part"):
        d = decide(observations[name], Thresholds())
        faulty = [r for r in d.indicators if r.faulty]
        assert faulty and d.message == "; ".join(r.message for r in faulty), name


def test_observation_not_changed(decide, observations):
    for name in ("clean", "reflection", "occlusion"):
        obs = observations[name]
        image0, lines0 = obs.image.copy(), obs.localisation.lines.copy()
        decide(obs, Thresholds())
        np.testing.assert_array_equal(obs.image, image0, err_msg=f"{name}: the image was modified")
        np.testing.assert_array_equal(obs.localisation.lines, lines0, err_msg=f"{name}: the lines were modified")
        assert isinstance(obs, Observation)
