"""The ``*_realistic`` worlds: up to date with their generator, and degrading depth as stated."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from probrob.sim.rgbd_sensor import axial_std, depth_edges, incidence_angles
from probrob.sim.world import World

WORLDS = Path(__file__).resolve().parents[2] / "worlds"


def _generator():
    spec = importlib.util.spec_from_file_location("make_realistic_worlds",
                                                  WORLDS / "assets" / "make_realistic_worlds.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


@pytest.mark.parametrize("name, variant", GEN.VARIANTS)
def test_realistic_world_is_its_clean_world_plus_the_sensor(name, variant):
    """Re-run worlds/assets/make_realistic_worlds.py if this fails (a clean world changed)."""
    assert (WORLDS / f"{name}_{variant}.toml").read_text() == GEN.realistic(name, variant)


def test_coop_lab_realistic_depth_has_the_models_statistics():
    with World.from_file("coop_lab") as world:
        cam = world.camera("r0_rgbd")
        clean = cam.render().depth.astype(np.float64)
        K = cam.K
    with World.from_file("coop_lab_realistic") as world:
        cam = world.camera("r0_rgbd")
        cam.reset(3)
        real = cam.render().depth.astype(np.float64)
        model, cal = cam.spec.sensor, cam.calibration
        assert not np.array_equal(cam.K_calibrated, K)         # the run's intrinsics error
        assert np.allclose(cam.K_calibrated, K, rtol=0.05, atol=6.0)
        cam.reset(3)
        np.testing.assert_array_equal(cam.render().depth, real)  # same seed, same depth
    assert 0.005 < np.mean(real == 0) < 0.1                     # dropouts; the clean view has none
    assert np.all(clean > 0)
    ok = real > 0
    np.testing.assert_allclose(real[ok] * 1e3, np.rint(real[ok] * 1e3), atol=1e-3)   # integer mm
    edge, _, _ = depth_edges(clean, 0.01)
    m = ok & ~edge & (clean < 5.0)
    diff = real[m] - clean[m] - cal.depth_bias_m
    robust_std = 1.4826 * np.median(np.abs(diff - np.median(diff)))
    # axial sigma_z(z, theta) and the quantisation; lateral noise and misregistration add a
    # little on the slanted floor
    expected = np.sqrt(np.mean(axial_std(clean[m], incidence_angles(clean, K)[m], model) ** 2)
                       + 1e-6 / 12)
    assert 0.8 * expected < robust_std < 2.0 * expected
    assert abs(np.median(diff)) < 1.5e-3


def test_arm_cell_realistic_tells_the_estimators_miscalibrated_values():
    from probrob.sim.arm import ArmCellScenario

    real = ArmCellScenario("arm_cell_realistic", n_steps=1)
    try:
        frame, info = real.reset(seed=0)
        # the truth: the world frame is the base frame of the arm cell
        T_bb = next(b for b in real.world.spec.bodies if b.name == "charuco_board").pose
        T_fc, K = real.camera.mount_from_camera, real.camera.K
        first = (real.T_base_board.copy(), real.T_flange_camera.copy(), real.K.copy())
        board_mm = 1e3 * np.linalg.norm(real.T_base_board[:3, 3] - T_bb[:3, 3])
        hand_eye_mm = 1e3 * np.linalg.norm(real.T_flange_camera[:3, 3] - T_fc[:3, 3])
        assert 0.05 < board_mm < 20 and 0.05 < hand_eye_mm < 15
        assert not np.array_equal(real.K, K) and np.allclose(real.K, K, rtol=0.05, atol=6.0)
        np.testing.assert_array_equal(frame.K, real.K)           # the frames carry the told K
        assert np.mean(frame.depth == 0) > 0.005
        real.reset(seed=0)
        for a, b in zip(first, (real.T_base_board, real.T_flange_camera, real.K)):
            np.testing.assert_array_equal(a, b)
        real.reset(seed=1)
        assert not np.array_equal(first[0], real.T_base_board)
    finally:
        real.close()
