"""Polyhedral models, the 320-view Gaussian sphere, hidden lines against a z-buffer, rendering."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from probrob.geometry.camera import project_from_pose
from probrob.recovery.models import WORKPIECES, PolyhedralModel, box, hex_prism, l_block, prism, wedge
from probrob.recovery.render import depth_buffer, render_model
from probrob.recovery.views import (icosphere, model_views, project_edges, view_directions, view_pose,
                                    visible_edges)


def _volume(m: PolyhedralModel) -> float:
    """Divergence theorem: V = 1/3 sum_f (p_f . n_f) A_f; positive iff normals point outwards."""
    vol = 0.0
    for f, n in zip(m.faces, m.normals):
        loop = m.vertices[list(f)]
        area = 0.25 * np.linalg.norm(np.cross(loop - np.roll(loop, -1, 0), loop + np.roll(loop, -1, 0)).sum(0))
        vol += (loop[0] @ n) * area / 3
    return vol


@pytest.mark.parametrize("s", [0, 1, 2, 3])
def test_icosphere_counts(s):
    V, F = icosphere(s)
    assert F.shape == (20 * 4 ** s, 3)
    assert V.shape == (10 * 4 ** s + 2, 3)
    edges = {tuple(sorted(e)) for t in F for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert len(V) - len(edges) + len(F) == 2                               # Euler
    np.testing.assert_allclose(np.linalg.norm(V, axis=1), 1.0, atol=1e-12)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n, V[F].mean(1)) > 0)              # CCW from outside


def test_320_views_are_uniform():
    d = view_directions(2)
    assert d.shape == (320, 3)
    V, F = icosphere(2)
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    assert area.max() / area.min() < 1.5
    np.testing.assert_allclose(area.sum(), 4 * np.pi, rtol=0.05)             # flat facets: a bit less
    cos = d @ d.T
    np.fill_diagonal(cos, -1)
    nearest = np.degrees(np.arccos(cos.max(axis=1)))
    assert nearest.max() / nearest.min() < 1.35 and 9 < nearest.mean() < 13
    np.testing.assert_allclose(d.mean(axis=0), 0, atol=1e-12)               # no preferred side


@pytest.mark.parametrize("name,volume", [
    ("box", 0.12 * 0.08 * 0.05), ("wedge", 0.12 * 0.06 / 2 * 0.07),
    ("l_block", (0.12 * 0.03 + 0.03 * 0.06) * 0.06), ("hex_prism", 1.5 * np.sqrt(3) * 0.04 ** 2 * 0.06),
    ("plate", 0.16 * 0.10 * 0.004)])
def test_models_closed_outward_and_resting(name, volume):
    m = WORKPIECES[name]()
    assert len(m.vertices) - m.n_edges + len(m.faces) == 2
    assert _volume(m) == pytest.approx(volume, rel=1e-9)
    assert m.vertices[:, 2].min() == pytest.approx(0.0)
    np.testing.assert_allclose(m.vertices[:, :2].min(0), -m.vertices[:, :2].max(0), atol=1e-12)


def test_model_bad_input():
    with pytest.raises(ValueError, match="counter-clockwise"):
        prism("cw", [[0, 0], [0, 1], [1, 0]], 1.0)
    with pytest.raises(ValueError, match="closed"):
        m = box()
        PolyhedralModel("open", m.vertices, m.faces[:-1], True)
    with pytest.raises(ValueError, match="thickness"):
        l_block(thickness=0.2)


def test_box_from_a_generic_direction_shows_nine_edges():
    m = box()
    segs, idx = visible_edges(m, view_pose(m, [0.5, 0.3, 0.8], 0.6))
    assert len(segs) == 9 and len(set(idx)) == 9
    segs, idx = visible_edges(m, view_pose(m, [0.0, 0.0, 1.0], 0.6))     # from straight above
    assert len(segs) == 4


@pytest.mark.parametrize("direction", [[1, 0.6, 0.7], [-1, 0.3, 0.3], [0.2, 1, 0.5], [-0.3, 0.5, 1]])
def test_hidden_lines_agree_with_z_buffer(direction, K):
    """Kept parts of edges border one of their faces in the z-buffer; removed parts do not."""
    m = l_block()
    T = view_pose(m, direction, 0.5, roll=0.2)
    segs, idx = visible_edges(m, T)
    _, face = depth_buffer(m, T, K, (640, 480))
    cam = np.linalg.inv(T)[:3, 3]
    E = m.edge_points()
    n_on = n_off = 0
    for e in range(m.n_edges):
        if not np.any(m.normals[m.edge_faces[e]] @ (cam - E[e, 0]) > 0):
            continue                                                # back-facing: culled
        length_px = np.linalg.norm(np.diff(project_from_pose(T, K, E[e])[0], axis=0))
        margin = 4.0 / length_px                                    # 4 px from run ends
        t = np.linspace(0.0, 1.0, 80)
        d = E[e, 1] - E[e, 0]
        runs = [sorted((x - E[e, 0]) @ d / (d @ d) for x in s) for s in segs[idx == e]]
        on = np.zeros(len(t), bool)
        off = (t > margin) & (t < 1 - margin)
        for a, b in runs:
            on |= (t > a + margin) & (t < b - margin)
            off &= (t < a - margin) | (t > b + margin)
        uv, _ = project_from_pose(T, K, E[e, 0] + t[:, None] * d)
        u = np.rint(uv).astype(int)
        window = np.stack([face[u[:, 1] + dy, u[:, 0] + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], 1)
        borders = np.isin(window, m.edge_faces[e]).any(axis=1)
        assert np.all(borders[on]), (e, direction)
        assert not np.any(borders[off]), (e, direction)
        n_on, n_off = n_on + on.sum(), n_off + off.sum()
    assert n_on > 200
    if direction == [-1, 0.3, 0.3]:
        assert n_off > 20                                           # the upright hides part of the foot


def test_model_views_normalised_and_cover_the_sphere():
    m = wedge()
    views = model_views(m)
    assert len(views) == 320
    up = model_views(m, upper_hemisphere=True)
    assert len(up) == int((view_directions(2)[:, 2] > 0).sum()) and 150 <= len(up) <= 170
    assert all(v.direction[2] > 0 for v in up)
    v = views[17]
    np.testing.assert_allclose(v.T_camera_object @ np.append(m.centre, 1), [0, 0, 8 * m.radius, 1], atol=1e-12)
    np.testing.assert_allclose(v.lines, project_edges(m.edge_points()[v.edge_index], v.T_camera_object, np.eye(3)))
    assert np.abs(v.lines).max() < 1 / np.sqrt(63)                   # within radius / distance


def test_render_silhouette_area_matches_projected_hull(K):
    m = hex_prism()
    T = view_pose(m, [0.4, -0.5, 0.8], 0.5, roll=-0.4)
    img = render_model(m, T, K, (640, 480), background=0, ambient=0.5)
    uv, _ = project_from_pose(T, K, m.vertices)
    hull = cv2.convexHull(uv.astype(np.float32))
    area, rim = cv2.contourArea(hull), cv2.arcLength(hull, True)
    _, face = depth_buffer(m, T, K, (640, 480))
    assert abs((face >= 0).sum() - area) < 0.005 * area + rim       # z-buffer coverage = hull
    darkest = 220 * 0.5
    assert abs((img > darkest / 2).sum() - area) < 0.005 * area + rim  # rendered coverage too
    with pytest.raises(ValueError, match="in front"):
        depth_buffer(m, np.diag([1, -1, -1, 1.0]) @ view_pose(m, [0, 0, 1], 0.5), K, (640, 480))
