"""Line extraction, hypotheses, pose refinement and motion stereo on synthetic images."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.core.se3 import invert, make_transform
from probrob.geometry.frames import perturb_pose
from probrob.recovery.camera import look_at
from probrob.recovery.lines import LineDetector, Preprocessing, extract_lines, merge_collinear, segment_lengths
from probrob.recovery.localisation import LocalisationStatus, localise
from probrob.recovery.models import l_block, plate, wedge
from probrob.recovery.pose import camera_motion, pose_error, refine_pose
from probrob.recovery.recognition import (Interpretation, build_view_model, generate_hypotheses,
                                          normalise_lines, to_normalised)
from probrob.recovery.render import add_noise, render_model
from probrob.recovery.views import project_edges, view_pose, visible_edges

SIZE = (640, 480)


@pytest.fixture(scope="module")
def l_views():
    return build_view_model(l_block())


def _scene(model, rng, direction=(1.0, 0.6, 0.7), distance=0.6, roll=0.3, noise=2.0):
    T = view_pose(model, direction, distance, roll=roll)
    T[:2, 3] += [0.02, -0.015]
    img = add_noise(render_model(model, T, np.array([[800.0, 0, 322], [0, 805, 238], [0, 0, 1]]), SIZE), noise, rng)
    return T, img


def _line_match(lines, truth, max_angle_deg=3.0):
    """Per true segment: smallest perpendicular distance (px, max over both endpoints) of an
    extracted segment of similar direction that covers at least 60 % of it."""
    out = []
    for t in truth:
        d = t[1] - t[0]
        L = np.linalg.norm(d)
        u, n = d / L, np.array([-d[1], d[0]]) / L
        best = np.inf
        for q in lines:
            dq = q[1] - q[0]
            if abs(u @ dq) / np.linalg.norm(dq) < np.cos(np.radians(max_angle_deg)):
                continue
            along = (q - t[0]) @ u
            cover = (min(along.max(), L) - max(along.min(), 0.0)) / L
            if cover >= 0.6:
                best = min(best, float(np.abs((q - t[0]) @ n).max()))
        out.append(best)
    return np.array(out)


@pytest.mark.parametrize("detector", list(LineDetector))
def test_extracted_lines_are_the_projected_visible_edges(detector, K, rng):
    m = l_block()
    T, img = _scene(m, rng)
    lines = extract_lines(img, Preprocessing(detector=detector))
    segs, _ = visible_edges(m, T)
    truth = project_edges(segs, T, K)
    long = segment_lengths(truth) > 40
    err = _line_match(lines, truth[long])
    tol = 1.0 if detector is LineDetector.LSD else 2.0
    assert np.mean(err < tol) >= 0.8 and np.median(err) < tol / 2
    assert np.all(np.diff(segment_lengths(lines)) <= 0)                 # longest first


def test_merge_collinear_joins_fragments_only():
    frags = np.array([[[0, 0], [40, 0]], [[45, 0.5], [90, 0.5]], [[0, 10], [40, 10]], [[0, 0], [0, 30]]], float)
    out = merge_collinear(frags)
    assert len(out) == 3
    np.testing.assert_allclose(sorted(segment_lengths(out)), [30, 40, 90], atol=0.1)


def test_extract_lines_bad_input():
    with pytest.raises(ValueError, match="NaN"):
        extract_lines(np.full((40, 40), np.nan))
    assert extract_lines(np.zeros((40, 40), np.uint8)).shape == (0, 2, 2)     # black: no lines
    with pytest.raises(ValueError, match="detector"):
        Preprocessing(detector="lsd")


def test_normalisation_is_similarity_invariant(rng):
    lines = rng.uniform(0, 1, (7, 2, 2))
    mid, c, r = normalise_lines(lines)
    a, s, t = 0.7, 2.5, np.array([3.0, -1.0])
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    mid2, c2, r2 = normalise_lines(s * lines @ R.T + t)
    np.testing.assert_allclose(mid2, mid @ R.T, atol=1e-12)
    np.testing.assert_allclose([r2, *c2], [s * r, *(s * R @ c + t)], atol=1e-12)
    # the spread is the RMS distance of all points on the lines (numerical integral)
    u = (np.arange(2000) + 0.5) / 2000
    L = np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1)
    pts = lines[:, None, 0] + u[None, :, None] * (lines[:, None, 1] - lines[:, None, 0])
    w = np.repeat(L / L.sum() / len(u), len(u))
    assert r == pytest.approx(np.sqrt(w @ np.sum((pts.reshape(-1, 2) - c) ** 2, axis=1)), rel=1e-6)


def test_true_view_hypothesis_ranks_high(l_views, K):
    m = l_views.model
    T = view_pose(m, l_views.views[40].direction, 0.6, roll=0.8)
    truth = project_edges(visible_edges(m, T)[0], T, K)
    hyps = generate_hypotheses(truth, K, l_views)
    assert 1 <= len(hyps) <= Interpretation().max_hypotheses
    assert all(a.confidence >= b.confidence for a, b in zip(hyps, hyps[1:]))
    best = pose_error(hyps[0].T_camera_object, T, m)
    # the true view or a neighbour (12 degrees apart) that looks the same
    assert best.rotation_deg < 10.0 and best.translation_mm < 40.0 and hyps[0].confidence > 0.8
    for a in hyps[0].associations:                                     # consistent labeling
        assert a.view == hyps[0].view and 0 <= a.model_edge < m.n_edges
    assert len({a.image_line for a in hyps[0].associations}) == len(hyps[0].associations)
    assert generate_hypotheses(truth[:2], K, l_views) == ()


def test_refinement_recovers_pose_from_rough_start(K, rng):
    m = l_block()
    T = view_pose(m, [1, 0.6, 0.7], 0.6, roll=0.3)
    lines = project_edges(visible_edges(m, T)[0], T, K) + rng.normal(0, 0.3, (15, 2, 2))
    T0 = perturb_pose(T, 0.004, np.radians(2), rng)
    r = refine_pose(m, lines, K, T0)
    e = pose_error(r.T_camera_object, T, m)
    assert r.success and r.matched_fraction > 0.95 and r.rms_px < 0.6
    assert e.translation_mm < 2.0 and e.rotation_deg < 0.3
    # covariance is an honest scale of the error (within a factor ~5 of the 1-sigma spread)
    sd = np.sqrt(np.diag(r.covariance))
    assert np.all(np.isfinite(sd)) and np.linalg.norm(T[:3, 3] - r.T_camera_object[:3, 3]) < 10 * np.linalg.norm(sd[:3])


def test_point_correspondences_alone_fix_the_pose(K, rng):
    m = wedge()
    T = view_pose(m, [0.3, -0.8, 0.6], 0.5, roll=-0.2)
    from probrob.geometry.camera import project_from_pose
    q, _ = project_from_pose(T, K, m.vertices)
    r = refine_pose(m, np.zeros((0, 2, 2)), K, perturb_pose(T, 0.005, 0.03, rng), points=(m.vertices, q))
    np.testing.assert_allclose(r.T_camera_object, T, atol=1e-6)


def test_motion_stereo_stabilises_the_far_coplanar_case(K):
    """A thin plate from 1.5 m straight above: one image leaves tilt and depth loose."""
    rng = np.random.default_rng(5)
    m = plate()
    T = view_pose(m, [0.05, 0.03, 1.0], 1.5, roll=0.3)
    W1 = invert(T)
    W2 = look_at(W1[:3, 3] + 0.5 * W1[:3, 0], m.centre, up=-W1[:3, 1])
    T21 = invert(W2) @ W1

    def lines(Tc):
        P = project_edges(visible_edges(m, Tc)[0], Tc, K)
        return P + rng.normal(0, 0.5, P.shape)

    mono, stereo, sd_mono, sd_stereo = [], [], [], []
    for _ in range(6):
        T0 = perturb_pose(T, 0.01, np.radians(3), rng)
        L1, L2 = lines(T), lines(T21 @ T)
        a = refine_pose(m, L1, K, T0)
        b = refine_pose(m, L1, K, T0, extra_views=[(T21, L2)])
        mono.append(pose_error(a.T_camera_object, T, m).rotation_deg)
        stereo.append(pose_error(b.T_camera_object, T, m).rotation_deg)
        sd_mono.append(np.sqrt(np.diag(a.covariance)[3:5]).max())
        sd_stereo.append(np.sqrt(np.diag(b.covariance)[3:5]).max())
    assert np.mean(stereo) < 0.5 * np.mean(mono)
    assert np.mean(sd_stereo) < 0.5 * np.mean(sd_mono)


def test_camera_motion_from_flange_moves():
    X = make_transform(None, [0.0, 0.05, 0.1])
    A1 = make_transform(None, [0.4, 0.0, 0.5])
    A2 = A1 @ make_transform(None, [0.1, 0.0, 0.0])
    T21 = camera_motion(A1, A2, X)
    # a point fixed in the base frame seen from both cameras
    P = np.array([0.5, 0.1, 0.0, 1.0])
    p1 = invert(A1 @ X) @ P
    p2 = invert(A2 @ X) @ P
    np.testing.assert_allclose(T21 @ p1, p2, atol=1e-12)


def test_localise_end_to_end(l_views, K, rng):
    m = l_views.model
    errors = []
    for direction, roll in [((1, 0.6, 0.7), 0.3), ((-0.4, 0.8, 0.6), -1.2), ((0.2, -0.9, 0.8), 2.0)]:
        T, img = _scene(m, rng, direction=direction, roll=roll)
        loc = localise(img, K, l_views)
        assert loc.status is LocalisationStatus.OK, loc.message
        errors.append(pose_error(loc.T_camera_object, T, m))
    assert max(e.translation_mm for e in errors) < 3.0
    assert max(e.rotation_deg for e in errors) < 1.0


def test_localise_never_raises_on_bad_images(l_views, K):
    assert localise(np.full((480, 640), np.nan), K, l_views).status is LocalisationStatus.BAD_IMAGE
    assert localise(np.zeros((480, 640), np.uint8), K, l_views).status is LocalisationStatus.BAD_IMAGE
    assert localise("image", K, l_views).status is LocalisationStatus.BAD_IMAGE
    flat = np.full((480, 640), 100, np.uint8)
    assert localise(flat, K, l_views).status is LocalisationStatus.TOO_FEW_LINES


def test_to_normalised_inverts_K(K, rng):
    x = rng.uniform(-0.3, 0.3, (4, 2, 2))
    pix = x @ K[:2, :2].T + K[:2, 2]
    np.testing.assert_allclose(to_normalised(pix, K), x, atol=1e-12)


def test_uncalibrated_camera_is_a_status_not_a_guess(l_views, K, rng):
    _, img = _scene(l_views.model, rng)
    loc = localise(img, None, l_views)
    assert loc.status is LocalisationStatus.UNCALIBRATED and loc.pose is None
    with pytest.raises(ValueError, match="K"):
        localise(img, np.eye(2), l_views)


def test_undistort_lines_inverts_opencv_distortion(K, rng):
    import cv2
    from probrob.recovery.lines import undistort_lines
    dist = np.array([-0.15, 0.08, 0.001, -0.0005, 0.0])
    ideal = rng.uniform([50, 50], [590, 430], (6, 2, 2))
    rays = np.column_stack([ideal.reshape(-1, 2), np.ones(12)]) @ np.linalg.inv(K).T
    distorted, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K, dist)
    np.testing.assert_allclose(undistort_lines(distorted.reshape(-1, 2, 2), K, dist), ideal, atol=1e-3)


def test_symmetric_equivalents_are_not_rivals(K, rng):
    from probrob.recovery.models import box
    vm = build_view_model(box())
    T, img = _scene(vm.model, rng, direction=(0.5, 0.3, 0.8), distance=0.5, roll=0.4)
    loc = localise(img, K, vm, n_verify=4)
    assert loc.ok and pose_error(loc.T_camera_object, T, vm.model).adds_mm < 2.0
    # a box has four poses that look alike: none of them counts as a rival
    assert loc.rival is None
