"""The realistic Kinect v2 model (probrob.sim.rgbd_sensor), one effect at a time on synthetic planes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from probrob.core.errors import WorldError
from probrob.sim.rgbd_sensor import (Calibration, RGBDSensorModel, axial_std, degrade_rgbd,
                                     draw_calibration, dropout_probability, incidence_angles)

H, W = 240, 320
K = np.array([[300.0, 0.0, 159.5], [0.0, 300.0, 119.5], [0.0, 0.0, 1.0]])
#: every effect off: each test switches on the one it measures
OFF = RGBDSensorModel(axial_scale=0.0, lateral_std_px=0.0, flying_pixel_prob=0.0,
                      depth_bias_std_m=0.0, quantization_m=0.0, dropout_prob=0.0,
                      dark_dropout_prob=0.0, glancing_start_deg=89.0, glancing_end_deg=90.0,
                      misregistration_std_m=0.0, misregistration_std_deg=0.0)
GREY = np.full((H, W, 3), 128, dtype=np.uint8)


def _no_error(bias: float = 0.0, E: np.ndarray | None = None) -> Calibration:
    return Calibration(K.copy(), np.eye(4), np.eye(4) if E is None else E, bias)


def _tilted_plane(angle_deg: float, z0: float = 2.0) -> np.ndarray:
    """Depth of a plane through (0, 0, z0) turned by angle_deg about the camera's y axis."""
    v, u = np.indices((H, W), dtype=np.float64)
    x = (u - K[0, 2]) / K[0, 0]
    n = np.array([np.sin(np.radians(angle_deg)), 0.0, -np.cos(np.radians(angle_deg))])
    # ray (x, y, 1) t meets n . p = n . (0, 0, z0): t = n_z z0 / (n_x x + n_z)
    return n[2] * z0 / (n[0] * x + n[2])


def test_axial_formula_values():
    """Fankhauser et al.'s sigma_z at 2 m, theta 0: 1.5 - 1.0 + 1.2 = 1.7 mm; at 60 deg + angle term."""
    m = RGBDSensorModel()
    assert axial_std(2.0, 0.0, m) == pytest.approx(1.7e-3)
    th = np.radians(60)
    assert axial_std(2.0, th, m) == pytest.approx(1e-3 * (1.7 + 0.1 * 2 ** 1.5 * th ** 2
                                                          / (np.pi / 2 - th) ** 2))
    assert axial_std(1.0, 0.0, dataclasses.replace(m, axial_scale=2.0)) == pytest.approx(2.6e-3)


def test_flat_wall_at_2m_has_the_formula_sigma():
    depth = np.full((H, W), 2.0)
    model = dataclasses.replace(OFF, axial_scale=1.0)
    z, _ = degrade_rgbd(depth, GREY, K, model, rng=0, calibration=_no_error())
    centre = (slice(80, 160), slice(110, 210))        # rays within 10 deg of the axis
    expected = np.sqrt(np.mean(axial_std(2.0, incidence_angles(depth, K)[centre], model) ** 2))
    measured = np.std(z[centre].astype(np.float64) - 2.0)
    assert measured == pytest.approx(expected, rel=0.04)
    assert expected == pytest.approx(1.7e-3, rel=0.02)


def test_incidence_angle_of_a_tilted_plane():
    for angle in (0.0, 30.0, 60.0):
        theta = incidence_angles(_tilted_plane(angle), K)
        # the central pixel looks along the optical axis: theta = the plane's tilt
        assert np.degrees(theta[H // 2, W // 2]) == pytest.approx(angle, abs=0.3)


def test_noise_grows_with_incidence_angle():
    model = dataclasses.replace(OFF, axial_scale=1.0)
    spreads = []
    for angle in (0.0, 45.0, 70.0):
        clean = _tilted_plane(angle)
        z, _ = degrade_rgbd(clean, GREY, K, model, rng=1, calibration=_no_error())
        c = (slice(100, 140), slice(140, 180))
        spreads.append(np.std(z[c] - clean[c]))
    assert spreads[0] < spreads[1] < spreads[2]
    assert spreads[2] > 2 * spreads[0]


def test_quantisation_to_millimetres_and_the_run_bias():
    depth = np.full((H, W), 1.2345)
    model = dataclasses.replace(OFF, quantization_m=0.001)
    z, _ = degrade_rgbd(depth, GREY, K, model, rng=0, calibration=_no_error(bias=0.0031))
    np.testing.assert_allclose(z, 1.238, atol=1e-6)     # 1.2345 + 0.0031 -> 1.2376 -> 1.238 mm
    z2, _ = degrade_rgbd(depth + 0.0004, GREY, K, dataclasses.replace(model, axial_scale=1.0),
                         rng=0, calibration=_no_error())
    steps = z2.astype(np.float64) / 0.001
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-3)
    assert len(np.unique(np.rint(steps))) > 3             # noise spreads over several steps


def _step_scene(near: float = 1.0, far: float = 3.0) -> np.ndarray:
    depth = np.full((H, W), far)
    depth[:, :W // 2] = near
    return depth


def test_flying_pixels_only_at_depth_edges():
    depth = _step_scene()
    model = dataclasses.replace(OFF, flying_pixel_prob=0.5)
    z, _ = degrade_rgbd(depth, GREY, K, model, rng=3, calibration=_no_error())
    between = (z > 1.01) & (z < 2.99)
    cols = np.unique(np.nonzero(between)[1])
    assert set(cols) <= {W // 2 - 1, W // 2}                # only beside the edge
    edge = z[:, W // 2 - 1:W // 2 + 1]
    assert np.mean((edge > 1.01) & (edge < 2.99)) == pytest.approx(0.5, abs=0.06)
    z_flat, _ = degrade_rgbd(np.full((H, W), 2.0), GREY, K, model, rng=3, calibration=_no_error())
    assert np.all(z_flat == np.float32(2.0))                 # no edge, no flying pixel


def test_lateral_noise_moves_the_edge_by_the_stated_pixels():
    depth = _step_scene()
    model = dataclasses.replace(OFF, lateral_std_px=0.5)
    z, _ = degrade_rgbd(depth, GREY, K, model, rng=4, calibration=_no_error())
    # column W/2 - 1 reads the far side when its displacement rounds to >= +1: P(N > 0.5 / sigma)
    p = np.mean(z[:, W // 2 - 1] == np.float32(3.0))
    assert p == pytest.approx(0.1587, abs=0.04)
    assert np.all(z[:, :W // 2 - 3] == np.float32(1.0))      # no effect away from the edge


def test_dropout_rate_rises_with_incidence_angle_and_darkness():
    model = dataclasses.replace(OFF, dropout_prob=0.01, glancing_start_deg=50.0,
                                glancing_end_deg=85.0)
    rates = []
    for angle in (0.0, 55.0, 65.0, 75.0):
        z, _ = degrade_rgbd(_tilted_plane(angle), GREY, K, model, rng=5, calibration=_no_error())
        c = (slice(100, 140), slice(150, 170))
        rates.append(np.mean(z[c] == 0))
        theta = incidence_angles(_tilted_plane(angle), K)[c]
        expected = np.mean(dropout_probability(theta, 128 / 255, model))
        assert rates[-1] == pytest.approx(expected, abs=0.04)
    assert rates == sorted(rates) and rates[-1] > 0.5 > rates[0]
    dark_model = dataclasses.replace(model, dark_dropout_prob=0.4, dark_luminance=0.2)
    dark = np.full((H, W, 3), 10, dtype=np.uint8)             # luminance 0.04: 0.4 * 0.8
    z, _ = degrade_rgbd(np.full((H, W), 2.0), dark, K, dark_model, rng=6, calibration=_no_error())
    assert np.mean(z == 0) == pytest.approx(0.01 + 0.4 * (1 - (10 / 255) / 0.2), abs=0.02)
    z, _ = degrade_rgbd(np.full((H, W), 2.0), GREY, K, dark_model, rng=6, calibration=_no_error())
    assert np.mean(z == 0) == pytest.approx(0.01, abs=0.005)  # a bright wall: the base rate


def test_misregistration_shifts_the_depth_by_the_parallax():
    v, u = np.indices((H, W))
    ridged = 1.0 + 0.001 * (u % 8 == 0)                       # depth ridges every 8 columns
    E = np.eye(4)
    E[0, 3] = 0.01                                            # colour camera 1 cm off in x
    z, rgb = degrade_rgbd(ridged, GREY, K, OFF, rng=0, calibration=_no_error(E=E))
    # at 1 m, fx = 300: 3 px of parallax, z'(u) = z(u + 3); the colour is untouched
    np.testing.assert_allclose(z[:, 10:-10], np.roll(ridged, -3, axis=1)[:, 10:-10], atol=1e-6)
    np.testing.assert_array_equal(rgb, GREY)
    E[:3, 3] = (0.0, 0.0, 0.02)                               # along the axis: no parallax
    z, _ = degrade_rgbd(ridged, GREY, K, OFF, rng=0, calibration=_no_error(E=E))
    np.testing.assert_allclose(z[100:140, 150:170], ridged[100:140, 150:170], atol=1e-6)


def test_calibration_errors_follow_their_distributions():
    model = RGBDSensorModel(intrinsics_rel_std=0.01, principal_point_std_px=2.0,
                            hand_eye_std_m=0.003, hand_eye_std_deg=0.5, depth_bias_std_m=0.002)
    draws = [draw_calibration(model, K, rng=s) for s in range(400)]
    fx = np.array([d.K_calibrated[0, 0] / K[0, 0] - 1 for d in draws])
    cx = np.array([d.K_calibrated[0, 2] - K[0, 2] for d in draws])
    t = np.array([d.hand_eye_error[:3, 3] for d in draws])
    bias = np.array([d.depth_bias_m for d in draws])
    assert np.std(fx) == pytest.approx(0.01, rel=0.15)
    assert np.std(cx) == pytest.approx(2.0, rel=0.15)
    assert np.std(t) == pytest.approx(0.003, rel=0.15)
    assert np.std(bias) == pytest.approx(0.002, rel=0.15)
    assert abs(np.mean(fx)) < 0.002
    none = draw_calibration(RGBDSensorModel(), K, rng=0)       # the defaults: K and hand-eye exact
    np.testing.assert_array_equal(none.K_calibrated, K)
    np.testing.assert_array_equal(none.hand_eye_error, np.eye(4))


def test_same_seed_same_images_and_another_seed_others():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = _step_scene() + 0.2 * _tilted_plane(40.0)
    model = RGBDSensorModel(intrinsics_rel_std=0.01)
    a = degrade_rgbd(depth, rgb, K, model, rng=7)
    b = degrade_rgbd(depth, rgb, K, model, rng=7)
    c = degrade_rgbd(depth, rgb, K, model, rng=8)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    assert a[0].dtype == np.float32 and a[1].dtype == np.uint8
    assert np.isnan(depth).sum() == 0 and np.all(degrade_rgbd(np.where(depth > 2, np.nan, depth),
                                                              rgb, K, model, rng=7)[0] >= 0)


@pytest.mark.parametrize("kwargs, key", [
    ({"flying_pixel_prob": 1.5}, "flying_pixel_prob"), ({"axial_scale": -1.0}, "axial_scale"),
    ({"model": "kinect_v1"}, "model"), ({"axial_coeffs_mm": (1.0, 2.0)}, "axial_coeffs_mm"),
    ({"glancing_start_deg": 80.0, "glancing_end_deg": 70.0}, "glancing_end_deg"),
    ({"max_incidence_deg": 90.0}, "max_incidence_deg"),
])
def test_bad_model_parameters_name_the_key(kwargs, key):
    with pytest.raises(ValueError, match=f"^{key}:"):
        RGBDSensorModel(**kwargs)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="depth"):
        degrade_rgbd(np.ones(5), GREY, K, OFF)
    with pytest.raises(ValueError, match="rgb"):
        degrade_rgbd(np.ones((H, W)), GREY[..., :2], K, OFF)
    with pytest.raises(ValueError, match="K"):
        degrade_rgbd(np.ones((H, W)), GREY, K[:2], OFF)
    with pytest.raises(ValueError, match="model"):
        degrade_rgbd(np.ones((H, W)), GREY, K, {"axial_scale": 1})


def _camera_world(tmp_path, sensor: str) -> str:
    text = f"""
[world]
name = "sensor_test"

[[bodies]]
name = "wall"
shape = "box"
size = [0.1, 6.0, 4.0]
position = [2.0, 0.0, 1.0]
color = [0.8, 0.8, 0.8]

[[cameras]]
name = "cam"
width = 64
height = 48
hfov_deg = 60
far = 8.0
position = [0.0, 0.0, 1.0]
look_at = [1.0, 0.0, 1.0]
{sensor}
"""
    path = tmp_path / "world.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("table, key", [
    ("flying_pixel_prob = 2.0", "cameras[0].sensor.flying_pixel_prob"),
    ("lateral_std_px = -1.0", "cameras[0].sensor.lateral_std_px"),
    ("glancing_start_deg = 89.5", "cameras[0].sensor.glancing_end_deg"),
    ("blur = 1.0", "cameras[0].sensor.blur"),
    ('model = "kinect_v1"', "cameras[0].sensor.model"),
])
def test_bad_world_file_sensor_keys_name_the_key(tmp_path, table, key):
    from probrob.sim.worldfile import read_world_file

    with pytest.raises(WorldError, match=key.replace("[", r"\[").replace("]", r"\]")):
        read_world_file(_camera_world(tmp_path, "[cameras.sensor]\n" + table))


def test_a_world_camera_renders_degraded_depth(tmp_path):
    from probrob.sim.world import World
    from probrob.sim.worldfile import read_world_file

    (tmp_path / "a").mkdir()
    with World(read_world_file(_camera_world(tmp_path / "a", ""))) as world:
        clean = world.camera("cam").render().depth
        assert world.camera("cam").calibration is None
    real_dir = tmp_path / "b"
    real_dir.mkdir()
    sensor = "[cameras.sensor]\nintrinsics_rel_std = 0.01"
    with World(read_world_file(_camera_world(real_dir, sensor))) as world:
        cam = world.camera("cam")
        cam.reset(5)
        first = cam.render().depth
        cam.reset(5)
        again = cam.render().depth
        assert cam.K_calibrated[0, 0] != cam.K[0, 0]
    np.testing.assert_array_equal(first, again)
    ok = first > 0
    assert 0.9 < ok.mean() < 1.0                              # a few dropouts, mostly returns
    assert not np.array_equal(first[ok], clean[ok])
    np.testing.assert_allclose(first[ok] * 1000, np.rint(first[ok] * 1000), atol=2e-3)  # mm
    assert np.median(np.abs(first[ok] - clean[ok])) < 0.01
