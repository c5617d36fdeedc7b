"""pose_error up to the model's symmetries (the box on the PyBullet cell reported a median
rotation error of 179 degrees for poses within 0.3 mm ADD-S)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.se3 import make_transform
from probrob.recovery.models import box, hex_prism, wedge
from probrob.recovery.pose import pose_error


def _about_centre(model, rotvec):
    R = Rotation.from_rotvec(rotvec).as_matrix()
    c = model.centre
    return make_transform(Rotation.from_matrix(R), c - R @ c)


@pytest.fixture
def T_true():
    return make_transform(Rotation.from_euler("xyz", [2.1, -0.4, 0.9]), [0.03, -0.02, 0.55])


def test_symmetric_equivalent_has_no_error(T_true):
    m = box()
    small = make_transform(Rotation.from_rotvec([0.0, 0.01, 0.0]), [0.001, 0.0, 0.0])
    for axis in np.eye(3):
        T_est = small @ T_true @ _about_centre(m, np.pi * axis)      # a half-turned box, slightly off
        e = pose_error(T_est, T_true, m)
        raw = pose_error(T_est, T_true, m, symmetric=False)
        assert e.rotation_deg == pytest.approx(np.degrees(0.01), abs=1e-6)
        assert raw.rotation_deg > 170.0
        # the same as the error of the estimate written without the half turn
        same = pose_error(small @ T_true, T_true, m, symmetric=False)
        assert e.translation_mm == pytest.approx(same.translation_mm, abs=1e-9)
        assert e.adds_mm == pytest.approx(same.adds_mm, abs=1e-9)
        assert raw.add_mm == e.add_mm > 10 * e.adds_mm                # ADD stays correspondence-based


def test_hex_prism_sixth_turn_and_asymmetric_wedge(T_true):
    h = hex_prism()
    T_est = T_true @ _about_centre(h, [0.0, 0.0, np.pi / 3])
    e = pose_error(T_est, T_true, h)
    assert e.rotation_deg < 1e-6 and e.translation_mm < 1e-9
    assert pose_error(T_est, T_true, h, symmetric=False).rotation_deg == pytest.approx(60.0)
    w = wedge()                                                       # no symmetry: nothing changes
    T_est = T_true @ _about_centre(w, [0.0, 0.0, np.pi])
    a, b = pose_error(T_est, T_true, w), pose_error(T_est, T_true, w, symmetric=False)
    assert a == b and a.rotation_deg == pytest.approx(180.0)
