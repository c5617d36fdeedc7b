"""localise verifies past the first n_verify hypotheses while no verified pose explains most
of the model (issue 6: on the PyBullet cell a rough pose from a view with another thin side
face refined into a local minimum that still verified at 0.71, 7.9 mm off, while the fifth
hypothesis refined to 0.3 mm)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import probrob.recovery.localisation as localisation
from probrob.core.se3 import make_transform
from probrob.recovery.localisation import LocalisationStatus, localise
from probrob.recovery.models import wedge
from probrob.recovery.pose import pose_error
from probrob.recovery.recognition import build_view_model, generate_hypotheses
from probrob.recovery.render import add_noise, render_model
from probrob.recovery.views import view_pose


@pytest.fixture(scope="module")
def wedge_views():
    return build_view_model(wedge())


@pytest.fixture
def scene(wedge_views, K):
    m = wedge_views.model
    T = view_pose(m, (0.8, 0.5, 0.9), 0.6, roll=0.4)
    img = add_noise(render_model(m, T, K, (640, 480)), 1.5, np.random.default_rng(3))
    return T, img


def _with_bad_first(monkeypatch, n_bad):
    """generate_hypotheses with n_bad far-off rough poses (turned 90 deg) put in front."""
    real = localisation.generate_hypotheses

    def fake(lines, K, vm, params):
        hyps = real(lines, K, vm, params)
        turn = make_transform(Rotation.from_rotvec([0.0, 0.0, np.pi / 2]), [0.0, 0.0, 0.0])
        bad = tuple(replace(hyps[0], T_camera_object=hyps[0].T_camera_object @ turn) for _ in range(n_bad))
        return bad + hyps
    monkeypatch.setattr(localisation, "generate_hypotheses", fake)


def test_verification_goes_on_past_bad_first_hypotheses(wedge_views, K, scene, monkeypatch):
    T, img = scene
    _with_bad_first(monkeypatch, 3)
    old = localise(img, K, wedge_views, max_verify=3)                # the first three only
    new = localise(img, K, wedge_views)
    assert old.status is LocalisationStatus.NOT_VERIFIED
    assert new.status is LocalisationStatus.OK and new.chosen >= 3
    assert pose_error(new.T_camera_object, T, wedge_views.model).adds_mm < 2.0
    # max_verify bounds it: five bad ones in front and max_verify=5 find nothing either
    _with_bad_first(monkeypatch, 5)
    assert localise(img, K, wedge_views, max_verify=5).status is LocalisationStatus.NOT_VERIFIED


def test_no_extra_refinement_once_a_good_pose_verified(wedge_views, K, scene, monkeypatch):
    T, img = scene
    calls = []
    real = localisation.refine_pose

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(localisation, "refine_pose", counting)
    loc = localise(img, K, wedge_views, check_flips=False)
    assert loc.status is LocalisationStatus.OK and loc.pose.matched_fraction >= 0.9
    assert len(calls) == 3                                          # n_verify, not max_verify
    assert len(generate_hypotheses(loc.lines, K, wedge_views)) > 3
