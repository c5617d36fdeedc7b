"""The synthetic experiments: calibration chain after IRB 120 moves, recognition trials."""

from __future__ import annotations

import numpy as np

from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.recovery.evaluation import (DEFAULT_TABLE_CENTRE, DEFAULT_X, calibration_chain, calibration_viewpoints,
                                         recognition_trials)
from probrob.recovery.handeye import HandEyeMethod
from probrob.recovery.models import wedge
from probrob.recovery.recognition import build_view_model


def test_viewpoints_look_at_the_table():
    q = calibration_viewpoints(5, DEFAULT_X, DEFAULT_TABLE_CENTRE, rng=3)
    T_bc = forward_kinematics(IRB120, q) @ DEFAULT_X
    to_centre = DEFAULT_TABLE_CENTRE - T_bc[:, :3, 3]
    cos = np.einsum("ij,ij->i", T_bc[:, :3, 2], to_centre) / np.linalg.norm(to_centre, axis=1)
    np.testing.assert_allclose(cos, 1.0, atol=1e-6)                   # optical axis through the centre
    tilt = np.degrees(np.arccos(-T_bc[:, 2, 2]))
    assert np.all(tilt <= 35.0 + 1e-6) and np.ptp(tilt) > 5.0


def test_calibration_chain_scores():
    r = calibration_chain(6, rng=1)
    assert r.n_views_used == 6 and r.rms_px < 0.1
    assert r.intrinsics.mapping_error_px < 0.5
    for m in HandEyeMethod:
        assert r.hand_eye[m].rotation_error_deg < 0.1, m
        assert r.hand_eye[m].translation_error_mm < 2.0, m


def test_recognition_trials_seeded_and_accurate():
    vm = build_view_model(wedge())
    a = recognition_trials(vm, 3, rng=11)
    b = recognition_trials(vm, 3, rng=11)
    assert a.status == b.status and [e.adds_mm for e in a.errors] == [e.adds_mm for e in b.errors]
    assert sum(a.status.values()) == 3
    assert a.success_rate >= 2 / 3 and a.median_adds_mm < 2.0
