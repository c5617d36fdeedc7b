"""The recovery world: loading, errors, kinematics and the rendered camera against OpenCV."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core.errors import ClosedError, WorldError
from probrob.core.se3 import invert, make_transform
from probrob.geometry.dh import forward_kinematics
from probrob.recovery import CameraSettings, box, find_grid
from probrob.recovery.camera import look_at
from probrob.recovery.models import l_block
from probrob.sim.paths import worlds_dir
from probrob.sim.recovery import RecoveryWorld
from probrob.sim.recovery.assets import triangulate_polygon, workpiece_obj


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    with RecoveryWorld("recovery_cell", cache_dir=tmp_path_factory.mktemp("cache")) as w:
        yield w


def _view_table(world):
    centre = world.T_world_table @ np.append(world.grid.object_points.mean(axis=0), 1.0)
    assert world.move_camera_to(look_at(centre[:3] + [0.03, -0.02, 0.48], centre[:3], up=(0, 1, 0)))
    return centre[:3]


def test_the_world_loads_with_its_parts(world):
    assert world.lens.image_size == (640, 480)
    np.testing.assert_allclose(world.lens.K, [[800, 0, 322], [0, 805, 238], [0, 0, 1]])
    assert world.lens.pixel_pitch_m == pytest.approx(20e-6)
    assert world.workpiece == "box" and len(world.workpieces) == 2
    # the true X differs from the design drawing's (the estimators must calibrate it)
    E = invert(world.T_flange_camera_nominal) @ world.T_flange_camera
    assert 1.0 < np.degrees(Rotation.from_matrix(E[:3, :3]).magnitude()) < 5.0


def test_flange_and_camera_follow_the_joints_and_the_platform(world, rng):
    for x, y, yaw in ((0.0, 0.0, 0.0), (-0.2, 0.1, 0.3)):
        world.set_platform_pose(x, y, yaw)
        q = np.array([0.1, 0.2, 0.1, 0.3, 1.1, -0.4]) + rng.uniform(-0.1, 0.1, 6)
        world.set_joints(q)
        T_bullet = world.robot.link_pose("flange")
        np.testing.assert_allclose(world.T_world_flange, T_bullet, atol=1e-6)
        np.testing.assert_allclose(world.T_world_arm @ forward_kinematics(world.dh, q), T_bullet, atol=1e-6)
        np.testing.assert_allclose(world.T_world_camera, T_bullet @ world.T_flange_camera, atol=1e-6)
        # the table rides on the platform: fixed in the arm's frame
        np.testing.assert_allclose(invert(world.T_world_arm) @ world.T_world_table,
                                   invert(world._T_platform_arm) @ world._T_platform_table, atol=1e-9)
    world.set_platform_pose(0.0, 0.0, 0.0)


def test_move_camera_to_reaches_the_planned_pose(world):
    c = world.part_expected + [0.0, 0.0, 0.03]
    T = look_at(c + [-0.3, 0.05, 0.45], c)
    assert world.move_camera_to(T, world.T_flange_camera)               # planned with the true X
    np.testing.assert_allclose(world.T_world_camera, T, atol=1e-6)
    assert not world.move_camera_to(look_at(c + [3.0, 0, 0.5], c), allow_base_moves=False)


def test_rendered_marks_agree_with_opencv_projectpoints(world):
    """The true K and dist of the rendered image: circle centres vs cv2.projectPoints."""
    _view_table(world)
    w = dataclasses.replace(world.lens, noise_std=0.0)
    lens, world.lens = world.lens, w
    try:
        im = world.render(CameraSettings(focus=0.5), rng=0)
    finally:
        world.lens = lens
    found = find_grid(im.image, world.grid)
    assert found is not None
    T_ct = invert(im.T_world_camera) @ world.T_world_table
    rvec = cv2.Rodrigues(T_ct[:3, :3])[0]
    proj, _ = cv2.projectPoints(world.grid.object_points, rvec, T_ct[:3, 3], world.lens.K, world.lens.dist)
    err = np.linalg.norm(proj.reshape(-1, 2) - found, axis=1)
    assert err.max() < 0.35, err.max()
    # without the distortion the projection misses by pixels: the image is distorted
    proj0, _ = cv2.projectPoints(world.grid.object_points, rvec, T_ct[:3, 3], world.lens.K, None)
    assert np.linalg.norm(proj0.reshape(-1, 2) - found, axis=1).max() > 3.0


def test_exposure_and_aperture_scale_the_image_and_saturate(world):
    _view_table(world)
    lens, world.lens = world.lens, dataclasses.replace(world.lens, noise_std=0.0)
    try:
        a = world.render(CameraSettings(exposure=0.5, aperture=4.0, focus=0.5)).image.astype(float)
        b = world.render(CameraSettings(exposure=1.0, aperture=4.0, focus=0.5)).image.astype(float)
        c = world.render(CameraSettings(exposure=0.5, aperture=2.0, focus=0.5)).image.astype(float)
    finally:
        world.lens = lens
    ok = b < 250
    assert ok.mean() > 0.3
    np.testing.assert_allclose(b[ok], 2 * a[ok], atol=1.01)            # g = clip(e (4/N)^2 L)
    assert np.all(c[a > 64] == 255)                                     # f/2: x4, saturated
    k = np.ones((7, 7), np.uint8)
    flat = (cv2.dilate(a, k) - cv2.erode(a, k)) < 3                    # away from edges (f/2 defocus)
    m = flat & (a < 60)
    assert m.sum() > 1000
    np.testing.assert_allclose(c[m], 4 * a[m], atol=2.01)


def test_defocus_blurs_the_marks_by_the_thin_lens_disc(world):
    _view_table(world)
    lens, world.lens = world.lens, dataclasses.replace(world.lens, noise_std=0.0)
    try:
        sharp = world.render(CameraSettings(focus=0.5)).image
        blurred = world.render(CameraSettings(focus=0.2, aperture=2.0, exposure=0.25)).image
    finally:
        world.lens = lens
    grad = lambda g: np.percentile(np.hypot(*np.gradient(g.astype(float))), 99.5)
    assert grad(blurred) < 0.3 * grad(sharp)


def test_specular_highlight_depends_on_the_viewpoint(world):
    world.place_part(box(), make_transform(None, world.part_expected))
    top = world.part_expected + [0.0, 0.0, 0.05]
    eye = top + [-0.3, 0.0, 0.45]
    mirror = top + [0.3, 0.0, 0.45]
    world.set_lighting(lamp_position=mirror)
    try:
        assert world.move_camera_to(look_at(eye, top))
        hit = world.render(CameraSettings(focus=0.55), rng=1).image
        assert world.move_camera_to(look_at(top + [-0.25, 0.3, 0.4], top))
        away = world.render(CameraSettings(focus=0.55), rng=1).image
        assert world.move_camera_to(look_at(eye, top))
        dim = world.render(CameraSettings(focus=0.55, exposure=0.25), rng=1).image
    finally:
        world.set_lighting(lamp_position=world.default_lamp_position)
        world.remove_part()
    assert (hit >= 255).sum() > 200
    assert (away >= 250).sum() < 20 and (dim >= 250).sum() < 20


def test_bad_settings_and_closed_world(world, tmp_path):
    with pytest.raises(ValueError, match="settings"):
        world.render("f/4")
    with pytest.raises(ValueError, match="focus"):
        world.render(CameraSettings(focus=0.01))
    with pytest.raises(ValueError, match="q"):
        world.set_joints([0.0, 1.0])
    with pytest.raises(ValueError, match="lamp_position"):
        world.set_lighting(lamp_position=[0.0, np.nan, 1.0])
    w = RecoveryWorld("recovery_cell", cache_dir=tmp_path)
    w.close()
    w.close()
    with pytest.raises(ClosedError):
        w.render()


def test_missing_world_file_and_bad_keys_raise_world_errors(tmp_path):
    with pytest.raises(WorldError, match="not found"):
        RecoveryWorld(tmp_path / "nope.toml")
    text = (worlds_dir() / "recovery_cell.toml").read_text().replace('"assets/', f'"{worlds_dir()}/assets/')
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("focal_length_mm = 16.0", "focal_length_mm = 16.0\nfocal_lenght = 3"))
    with pytest.raises(WorldError, match="recovery.focal_lenght"):
        RecoveryWorld(bad, cache_dir=tmp_path)
    bad.write_text(text.replace("grid_cols = 8\n", ""))
    with pytest.raises(WorldError, match="recovery.grid_cols.*missing"):
        RecoveryWorld(bad, cache_dir=tmp_path)
    bad.write_text(text.replace('model = "wedge"', 'model = "teapot"'))
    with pytest.raises(WorldError, match=r"recovery.workpieces\[0\].model"):
        RecoveryWorld(bad, cache_dir=tmp_path)
    bad.write_text(text.replace('body = "tray_wall_far"', 'body = "no_such_body"'))
    with pytest.raises(WorldError, match=r"recovery.shiny\[0\].body"):
        RecoveryWorld(bad, cache_dir=tmp_path)
    with pytest.raises(WorldError, match="world.scenario"):
        RecoveryWorld("arm_cell", cache_dir=tmp_path)


def test_workpiece_meshes_are_closed_and_triangulated_correctly():
    sq = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)        # an L (non-convex)
    tris = triangulate_polygon(sq)
    def area2(a, b, c):
        (x1, y1), (x2, y2) = sq[b] - sq[a], sq[c] - sq[a]
        return x1 * y2 - y1 * x2

    assert all(area2(*t) > 0 for t in tris)                                  # counter-clockwise
    area = sum(0.5 * area2(*t) for t in tris)
    assert len(tris) == 4 and area == pytest.approx(3.0)
    m = l_block()
    text = workpiece_obj(m)
    V = np.array([[float(x) for x in ln.split()[1:]] for ln in text.splitlines() if ln.startswith("v ")])
    F = [ln.split()[1:] for ln in text.splitlines() if ln.startswith("f ")]
    assert len(V) == sum(len(f) for f in m.faces)
    # every triangle's winding agrees with its face normal (outward)
    for f in F:
        idx = [int(x.split("//")[0]) - 1 for x in f]
        k = int(f[0].split("//")[1]) - 1
        n = np.cross(V[idx[1]] - V[idx[0]], V[idx[2]] - V[idx[0]])
        assert n @ m.normals[k] > 0
