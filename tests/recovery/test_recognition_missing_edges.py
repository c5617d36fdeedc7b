"""Hypotheses when some of the visible edges are missing, and symmetric equivalents.

In the PyBullet cell a dark side face of the box has no edges against the dark floor, so
the image shows fewer lines than the model view; normalising both over all their lines
shifted the view onto the wrong place (the cell's clean-episode false alarm, issue 6).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.se3 import invert
from probrob.recovery.camera import look_at
from probrob.recovery.models import WORKPIECES, box, hex_prism, symmetry_rotations, wedge
from probrob.recovery.pose import pose_error, refine_pose
from probrob.recovery.recognition import Interpretation, build_view_model, generate_hypotheses, line_groups
from probrob.recovery.views import project_edges, visible_edges


@pytest.fixture(scope="module")
def box_views():
    return build_view_model(box())


def _pose(model, yaw, elevation, distance=0.55):
    d = np.array([np.cos(elevation) * np.cos(yaw), np.cos(elevation) * np.sin(yaw), np.sin(elevation)])
    return invert(look_at(model.centre + distance * d, model.centre, up=(0, 0, 1)))


def _without_side_face_outline(model, T, K, which):
    """The projected visible edges without those that only one visible side face owns
    (its outline against the floor): a side face as dark as the floor."""
    segs, eidx = visible_edges(model, T)
    lines = project_edges(segs, T, K)
    cam = -T[:3, :3].T @ T[:3, 3]
    seen = [k for k, n in enumerate(model.normals)
            if n @ (cam - model.vertices[list(model.faces[k])].mean(axis=0)) > 0]
    sides = [k for k in seen if abs(model.normals[k][2]) < 0.5]
    f = sides[which % len(sides)]
    keep = [not (f in model.edge_faces[e] and not any(g in seen for g in model.edge_faces[e] if g != f))
            for e in eidx]
    return lines[np.array(keep)]


def test_symmetry_rotations_map_the_solid_onto_itself():
    counts = {"box": 4, "plate": 4, "hex_prism": 12, "wedge": 1, "l_block": 1}
    for name, make in WORKPIECES.items():
        m = make()
        S = symmetry_rotations(m)
        assert len(S) == counts[name], name
        np.testing.assert_allclose(S[0], np.eye(3), atol=1e-12)
        V = m.vertices - m.centre
        for R in S:
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
            assert np.linalg.det(R) == pytest.approx(1.0)
            assert np.linalg.norm((V @ R.T)[:, None] - V[None], axis=2).min(axis=1).max() < 1e-9
    # the box's: the identity and the half turns about x, y and z
    want = [np.eye(3)] + [Rotation.from_rotvec(np.pi * a).as_matrix() for a in np.eye(3)]
    got = symmetry_rotations(box())
    for R in want:
        assert min(np.abs(R - G).max() for G in got) < 1e-9
    # the hexagonal prism's sixth turn about its axis is one of them, a fifth turn is not
    S = symmetry_rotations(hex_prism())
    for angle, present in ((np.pi / 3, True), (2 * np.pi / 5, False)):
        R = Rotation.from_rotvec([0, 0, angle]).as_matrix()
        assert bool(min(np.abs(R - G).max() for G in S) < 1e-9) is present
    assert len(symmetry_rotations(wedge())) == 1


def test_no_two_hypotheses_are_symmetric_equivalents(box_views, K):
    m = box_views.model
    S = box_views.symmetries
    dup = np.radians(Interpretation().duplicate_angle_deg)
    for yaw in np.radians([10.0, 100.0, 220.0]):
        T = _pose(m, yaw, np.radians(55.0))
        hyps = generate_hypotheses(project_edges(visible_edges(m, T)[0], T, K), K, box_views)
        assert len(hyps) >= 4
        for i, a in enumerate(hyps):
            for b in hyps[:i]:
                angles = Rotation.from_matrix(a.T_camera_object[:3, :3]
                                              @ np.swapaxes(b.T_camera_object[:3, :3] @ S, 1, 2)).magnitude()
                assert angles.min() >= dup


def test_hypotheses_survive_a_side_face_without_outline(box_views, K):
    """Realigned over the labelled lines, the true view is among the first three hypotheses
    in every case; normalised over all lines only (``realign_iterations=0``), not."""
    m = box_views.model

    def found(params):
        n = 0
        for yaw in np.radians(np.arange(0.0, 360.0, 15.0)):
            T = _pose(m, yaw, np.radians(55.0))
            for which in (0, 1):
                lines = _without_side_face_outline(m, T, K, which)
                hyps = generate_hypotheses(lines, K, box_views, params)
                n += any(pose_error(refine_pose(m, lines, K, h.T_camera_object).T_camera_object, T, m).adds_mm < 1.0
                         for h in hyps[:3])
        return n

    assert found(Interpretation()) == 48
    assert found(Interpretation(realign_iterations=0)) <= 44


def _angle_up_to_symmetry(Ra, Rb, S) -> float:
    return float(np.degrees(Rotation.from_matrix(Ra @ np.swapaxes(Rb @ S, 1, 2)).magnitude().min()))


def test_realignment_raises_the_true_views_confidence(box_views, K):
    m, S = box_views.model, box_views.symmetries
    rises, near = 0, {0: 0, 2: 0}
    for yaw in np.radians(np.arange(0.0, 360.0, 15.0)):
        T = _pose(m, yaw, np.radians(55.0))
        for which in (0, 1):
            lines = _without_side_face_outline(m, T, K, which)
            hyps = {it: generate_hypotheses(lines, K, box_views, Interpretation(realign_iterations=it))
                    for it in (0, 2)}
            rises += hyps[2][0].confidence > hyps[0][0].confidence + 0.1
            for it, hs in hyps.items():
                near[it] += _angle_up_to_symmetry(hs[0].T_camera_object[:3, :3], T[:3, :3], S) < 12.0
    assert rises == 48, rises
    assert near[2] >= 32 and near[0] <= near[2] - 10, near


def test_realign_iterations_validated():
    with pytest.raises(ValueError, match="realign_iterations"):
        Interpretation(realign_iterations=-1)
    with pytest.raises(ValueError, match="realign_iterations"):
        Interpretation(realign_iterations=1.5)


def test_line_groups_split_at_gaps():
    square = np.array([[[0, 0], [100, 0]], [[100, 0], [100, 100]], [[100, 100], [0, 100]], [[0, 100], [0, 0]]],
                      float)
    far = square + 400.0
    lone = np.array([[[250.0, 0.0], [250.0, 60.0]]])
    lines = np.concatenate([square, lone, far[:3]])
    groups = line_groups(lines, 12.0)
    assert [g.tolist() for g in groups] == [list(range(8)), [0, 1, 2, 3], [5, 6, 7]]  # lone line: no group
    assert [g.tolist() for g in line_groups(lines, 12.0, max_groups=1)] == [list(range(8)), [0, 1, 2, 3]]
    assert [g.tolist() for g in line_groups(lines, 0.0)] == [list(range(8))]
    assert [g.tolist() for g in line_groups(square, 12.0)] == [[0, 1, 2, 3]]            # one component
    # a gap of 10 px joins at 12 px, not at 8 px
    gapped = square.copy()
    gapped[1] += [10.0, 0.0]
    at8, at12 = (line_groups(np.concatenate([gapped, far]), gap) for gap in (8.0, 12.0))
    assert [g.tolist() for g in at8[1:]] == [[4, 5, 6, 7], [0, 2, 3]]                   # by length
    assert [g.tolist() for g in at12[1:]] == [[0, 1, 2, 3], [4, 5, 6, 7]]


def test_a_clutter_line_far_from_the_object_does_not_break_recognition(box_views, K):
    """One long line 300 px away moves the centroid and the spread of all lines; the group
    of the object's own lines still gives the right hypothesis."""
    m = box_views.model
    clutter = np.array([[[20.0, 30.0], [20.0, 200.0]]])
    found = {}
    for params in (Interpretation(), Interpretation(group_gap_px=0.0)):
        n = 0
        for yaw in np.radians(np.arange(0.0, 360.0, 15.0)):
            T = _pose(m, yaw, np.radians(55.0))
            lines = np.concatenate([project_edges(visible_edges(m, T)[0], T, K), clutter])
            hyps = generate_hypotheses(lines, K, box_views, params)
            n += any(pose_error(refine_pose(m, lines, K, h.T_camera_object).T_camera_object, T, m).adds_mm < 1.0
                     for h in hyps[:3])
        found[params.group_gap_px] = n
    assert found[12.0] == 24 and found[0.0] <= 4, found


def test_group_parameters_validated():
    for kw in ({"group_gap_px": -1.0}, {"group_gap_px": float("nan")}, {"max_groups": -1}, {"max_groups": 0.5}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            Interpretation(**kw)
