"""The recovery's fast kernels against the general path they replace, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative
from scipy.spatial.transform import Rotation

from probrob.recovery import recognition as rc
from probrob.recovery.bench import _images, reference_kernels
from probrob.recovery.lines import extract_lines
from probrob.recovery.localisation import localise
from probrob.recovery.models import box, wedge
from probrob.recovery.pose import _residuals, match_lines
from probrob.recovery.pose_residuals import LineResiduals, rotvec_matrix
from numba import njit

from probrob.recovery.recognition_jit import _mod_pi, confidences_at, confidences_views, max_confidences_views

mod_pi = njit(lambda x: _mod_pi(x))
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def wedge_vm():
    return rc.build_view_model(wedge())


def test_confidences_of_a_batch_equal_one_view_at_a_time(wedge_vm):
    p = rc.Interpretation()
    rng = np.random.default_rng(0)
    theta = np.radians(np.arange(0.0, 360.0, p.roll_step_deg))
    views, batches = rc._prepared(wedge_vm)
    img = rng.uniform(-1, 1, (11, 2, 2))
    i_mid, i_len, _, _ = rc._frame(img)
    i_phi = rc._angles(img)
    s2 = (2 * p.sigma_midpoint ** 2, 2 * np.radians(p.sigma_angle_deg) ** 2)
    for members, v_mid, v_phi, v_len in batches:
        fast = confidences_views(v_mid, v_phi, v_len, i_mid, i_phi, i_len, theta, *s2)
        best = max_confidences_views(v_mid, v_phi, v_len, i_mid, i_phi, i_len, theta, *s2)
        t = rng.integers(0, len(theta), len(members))
        at = confidences_at(v_mid, v_phi, v_len, i_mid, i_phi, i_len, theta[t], *s2)
        for k in range(len(members)):
            ref = rc._confidences(v_mid[k], v_phi[k], v_len[k], i_mid, i_phi, i_len, theta, p)
            assert np.array_equal(fast[k], ref)
            assert np.array_equal(best[k], ref.max(axis=-1))
            assert np.array_equal(at[k], ref[t[k]])


def test_largest_confidence_propagates_nan_like_numpy(wedge_vm):
    p = rc.Interpretation()
    theta = np.radians(np.arange(0.0, 360.0, 30.0))
    _, batches = rc._prepared(wedge_vm)
    _, v_mid, v_phi, v_len = batches[0]
    img = np.random.default_rng(5).uniform(-1, 1, (6, 2, 2))
    i_mid, i_len, _, _ = rc._frame(img)
    i_mid[2] = np.nan
    i_len[4] = 0.0                                                      # lr = 0, log lr = -inf
    s2 = (2 * p.sigma_midpoint ** 2, 2 * np.radians(p.sigma_angle_deg) ** 2)
    ref = confidences_views(v_mid, v_phi, v_len, i_mid, rc._angles(img), i_len, theta, *s2).max(axis=-1)
    got = max_confidences_views(v_mid, v_phi, v_len, i_mid, rc._angles(img), i_len, theta, *s2)
    assert np.isnan(got).all() and np.array_equal(got, ref, equal_nan=True)


def test_remainder_by_pi_is_pythons():
    rng = np.random.default_rng(4)
    x = np.r_[rng.uniform(-2 * np.pi - 1, 4.6 * np.pi, 20000), 0.0, -0.0, np.pi, -np.pi, 2 * np.pi,
              -2 * np.pi, 3 * np.pi, 4 * np.pi, np.nextafter(np.pi, 0), np.nextafter(-np.pi, -4)]
    got = np.array([mod_pi(v) for v in x])
    assert np.array_equal(got, x % np.pi) and np.array_equal(np.signbit(got), np.signbit(x % np.pi))


def test_rotvec_matrix_is_scipys():
    rng = np.random.default_rng(1)
    for scale in (3.0, 1.0, 1e-3, 1e-6, 0.0):
        for r in rng.normal(size=(200, 3)) * scale:
            assert np.array_equal(rotvec_matrix(r), Rotation.from_rotvec(r).as_matrix())


def test_line_residuals_and_jacobian_equal_the_general_path(wedge_vm):
    model = wedge_vm.model
    T = wedge_vm.views[10].T_camera_object.copy()
    T[:3, 3] = [0.01, -0.02, 0.5]
    from probrob.recovery.views import project_edges, visible_edges
    lines = project_edges(visible_edges(model, T)[0], T, K) + 0.3
    e, j, ov, _ = match_lines(model, T, K, lines, 10.0)
    motion = np.eye(4)
    motion[:3, 3] = [0.05, 0.0, 0.0]
    views = [(np.eye(4), e, lines[j], ov / 100.0), (motion, e, lines[j] + 1.0, ov / 100.0)]
    pts = (model.vertices[:4], np.full((4, 2), 300.0), np.ones(4))
    fast = LineResiduals(model.edge_points(), K, views, pts)
    rng = np.random.default_rng(2)
    for x in np.r_[[0.01, -0.02, 0.5, 0.1, -0.2, 0.3]] + rng.normal(0, 0.01, (5, 6)):
        f = _residuals(x, model, K, views, pts)
        assert np.array_equal(fast(x), f)
        J = approx_derivative(lambda v: _residuals(v, model, K, views, pts), x, method="2-point", f0=f)
        Jf = fast.jacobian(x)
        assert np.array_equal(Jf, J) and Jf.flags.f_contiguous == J.flags.f_contiguous


def test_duplicate_check_equals_the_rotation_magnitudes():
    sym = rc.symmetry_rotations(box())
    rng = np.random.default_rng(3)
    max_angle = np.radians(20.0)
    Rb = Rotation.random(random_state=4).as_matrix()
    for n in (0, 1, 5):
        for _ in range(40):
            R = (Rotation.from_matrix(Rb) * Rotation.from_rotvec(rng.normal(size=(n, 3)) * 0.4)).as_matrix() \
                if n else np.zeros((0, 3, 3))
            ref = any(rc._same_up_to_symmetry(Ra, Rb, sym, max_angle) for Ra in R)
            assert rc._duplicate(R, Rb, sym, max_angle) is ref
    on_threshold = (Rotation.from_matrix(Rb) * Rotation.from_rotvec([0.0, 0.0, max_angle])).as_matrix()[None]
    ref = rc._same_up_to_symmetry(on_threshold[0], Rb, np.eye(3)[None], max_angle)
    assert rc._duplicate(on_threshold, Rb, np.eye(3)[None], max_angle) is ref     # decided exactly


def test_hypotheses_and_localisation_equal_under_the_reference_kernels():
    vm = rc.build_view_model(box())
    for obs in _images(vm, 1)[:2]:
        lines = extract_lines(obs.image)
        fast = rc.generate_hypotheses(lines, obs.K, vm)
        loc = localise(obs.image, obs.K, vm, up=obs.up)
        with reference_kernels(vm.model):
            ref = rc.generate_hypotheses(lines, obs.K, vm)
            loc_ref = localise(obs.image, obs.K, vm, up=obs.up)
        assert [(h.view, h.roll_deg, h.scale, h.confidence, h.associations) for h in fast] == \
            [(h.view, h.roll_deg, h.scale, h.confidence, h.associations) for h in ref]
        assert all(np.array_equal(a.T_camera_object, b.T_camera_object) for a, b in zip(fast, ref))
        assert loc.status is loc_ref.status and loc.chosen == loc_ref.chosen
        assert np.array_equal(loc.pose.T_camera_object, loc_ref.pose.T_camera_object)
        assert np.array_equal(loc.pose.covariance, loc_ref.pose.covariance)
