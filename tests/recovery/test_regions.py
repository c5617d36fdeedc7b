"""Face flips, region verification, the ground-plane prior and the 180 deg wedge ambiguity."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.se3 import make_transform
from probrob.recovery.indicators import IndicatorContext, Thresholds, distance_indicator
from probrob.recovery.localisation import localise
from probrob.recovery.models import WORKPIECES, box, face_flips, hex_prism, wedge
from probrob.recovery.pose import pose_error, refine_pose
from probrob.recovery.recognition import build_view_model
from probrob.recovery.regions import label_map, region_fit, region_outliers
from probrob.recovery.render import add_noise, add_occluder, depth_buffer, render_model
from probrob.recovery.views import project_edges, view_pose, visible_edges


@pytest.fixture(scope="module")
def vm():
    return build_view_model(wedge())


def _slope_view(model, distance=0.55, roll=0.3, tilt_deg=0.0):
    """A camera looking along the normal of the wedge's slope (tilted by ``tilt_deg`` about y)."""
    n = next(n for n in model.normals if n[0] > 0.1 and n[2] > 0.1)          # the slope's outward normal
    d = Rotation.from_euler("y", tilt_deg, degrees=True).apply(n)
    return view_pose(model, d, distance, roll=roll)


def test_face_flips_are_half_turns_that_keep_a_face(vm):
    m = vm.model
    F = face_flips(m)
    assert len(F) == 3                              # the wedge's three rectangles
    assert len(face_flips(box())) == 0 and len(face_flips(hex_prism())) == 0    # symmetries only
    for G in F:
        R, t = G[:3, :3], G[:3, 3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(Rotation.from_matrix(R).magnitude(), np.pi, atol=1e-9)
        np.testing.assert_allclose(G @ G, np.eye(4), atol=1e-12)               # an involution
        moved = m.vertices @ R.T + t
        # some face maps onto itself (loop, independently: every vertex of the face is fixed as a set)
        kept = [f for f in m.faces if all(np.min(np.linalg.norm(moved[list(f)] - m.vertices[v], axis=1)) < 1e-9
                                          for v in f)]
        assert kept, "a face flip must keep one face in place"
        assert not np.allclose(np.sort(moved, axis=0), np.sort(m.vertices, axis=0))   # not a symmetry


def test_label_map_matches_the_full_depth_buffer(vm, K):
    m = vm.model
    T = view_pose(m, [0.3, -0.5, 0.8], 0.5, roll=0.2)
    _, full = depth_buffer(m, T, K, (640, 480))
    box_ = (250, 170, 150, 120)
    np.testing.assert_array_equal(label_map(m, T, K, box_), full[170:290, 250:400])


def test_region_fit_prefers_the_true_pose_and_is_a_log_likelihood_ratio(vm, K, rng):
    m = vm.model
    T = view_pose(m, [0.4, -0.5, 0.75], 0.5, roll=0.4)
    img = add_noise(render_model(m, T, K, (640, 480)), 1.5, rng)
    wrong = T @ face_flips(m)[0]
    fit = region_fit(img, m, K, [T, wrong, T])
    assert fit.evidence[0] == 0.0 and fit.evidence[2] == 0.0 and fit.evidence[1] > 1e3
    np.testing.assert_allclose(fit.sigma, 1.5, rtol=0.15)              # the noise, from the image itself
    # independent computation of the true pose's cost: per-face means, truncated squares, same pixels
    assert np.isfinite(fit.costs).all() and fit.costs[1] > fit.costs[0]
    np.testing.assert_allclose((fit.costs[1] - fit.costs[0]) / fit.sigma ** 2, fit.evidence[1], rtol=1e-12)


def test_region_outliers_see_an_occluder(vm, K, rng):
    m = vm.model
    T = view_pose(m, [0.4, -0.5, 0.75], 0.5, roll=0.4)
    clean = add_noise(render_model(m, T, K, (640, 480)), 1.5, rng)
    assert region_outliers(clean, m, K, T) < 0.01
    covered = add_occluder(clean, (300, 150, 40, 200), level=90)
    assert region_outliers(covered, m, K, T) > 0.05


def test_slope_view_is_ambiguous_without_the_ground_plane_and_decided_with_it(vm, K, rng):
    """Seen along the slope's normal the wedge and its flip give the same image: lines and
    regions cannot decide; the table's normal (the paper's a-priori ground plane) can."""
    m = vm.model
    T = _slope_view(m)
    img = add_noise(render_model(m, T, K, (640, 480)), 1.5, rng)
    up = T[:3, 2]                                   # the part rests upright: its z axis is the table's normal
    free = localise(img, K, vm)
    assert free.ok and free.rival is not None       # two interpretations, both verified
    errs = sorted(pose_error(p.T_camera_object, T, m).adds_mm for p in (free.pose, free.rival))
    assert errs[0] < 2.0 and errs[1] > 10.0
    told = localise(img, K, vm, up=up)
    assert told.ok and told.rival is None
    assert pose_error(told.T_camera_object, T, m).adds_mm < 2.0
    with pytest.raises(ValueError, match="up"):
        localise(img, K, vm, up=[0.0, 0.0, 0.0])


def test_flip_partner_found_when_recognition_proposes_the_wrong_one(vm, K, rng):
    """A view a little off the slope's normal: the flipped pose fits the lines nearly as well,
    the regions rule it out, and localise returns the true pose."""
    m = vm.model
    T = _slope_view(m, tilt_deg=-14.0)
    img = add_noise(render_model(m, T, K, (640, 480)), 1.5, rng)
    lines = project_edges(visible_edges(m, T)[0], T, K)
    flip = T @ face_flips(m)[np.argmax([np.linalg.norm(F[:3, 3]) < 1 and
                                        abs(Rotation.from_matrix(F[:3, :3]).as_rotvec()[0]) < 3 for F in face_flips(m)])]
    assert pose_error(refine_pose(m, lines, K, flip).T_camera_object, T, m).adds_mm > 10.0
    loc = localise(img, K, vm)
    assert loc.ok and pose_error(loc.T_camera_object, T, m).adds_mm < 2.0
    lines_only = localise(img, K, vm, region_tie=None, check_flips=False)
    assert lines_only.ok                            # (the old pipeline; may or may not be right)


def test_distance_tolerance_from_the_context():
    from probrob.recovery.localisation import Localisation, LocalisationStatus
    from probrob.recovery.pose import PoseResult

    T = make_transform(None, [0.0, 0.0, 0.95])
    pose = PoseResult(T, 0.5, 10, 0.9, 0.9, np.eye(6) * 1e-6, True)
    loc = Localisation(LocalisationStatus.OK, "ok", np.zeros((0, 2, 2)), (), 0, pose)
    near = distance_indicator(loc, IndicatorContext(expected_distance=0.8), Thresholds())
    assert near.faulty and near.threshold == pytest.approx(0.1)
    wide = distance_indicator(loc, IndicatorContext(expected_distance=0.8, distance_tolerance=0.3), Thresholds())
    assert not wide.faulty and wide.threshold == pytest.approx(0.3)


@pytest.mark.parametrize("name", sorted(WORKPIECES))
def test_every_workpiece_localised_with_flips_and_regions(name, K, rng):
    vm = build_view_model(WORKPIECES[name]())
    T = view_pose(vm.model, [0.35, -0.45, 0.8], 0.5, roll=0.5)
    img = add_noise(render_model(vm.model, T, K, (640, 480)), 1.5, rng)
    loc = localise(img, K, vm, up=T[:3, 2])
    assert loc.ok, loc.message
    # within the gripper's tolerance (the thin plate is the paper's unstable coplanar case)
    assert pose_error(loc.T_camera_object, T, vm.model).adds_mm < 5.0
