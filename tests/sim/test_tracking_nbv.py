"""Camera moves of the next-best-view comparison in the tracking_table world: candidates that
look at the estimated object, executed moves whose truth lands on the segmented object,
determinism, and the planner's noise-model calibration."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.sim.tracking import TrackingScenario, render_view_crops
from probrob.sim.tracking.nbv import (FIXED_MOVE, calibrate_observation_model, execute_move,
                                      find_move, object_estimate_world, orbit_candidates)
from probrob.tracking import CameraMotion, PCAEncoder, RotationGrid
from probrob.tracking.nbv import ViewCandidate


@pytest.fixture(scope="module")
def episode():
    sc = TrackingScenario(object="mug", n_steps=1, grid=RotationGrid(30.0), cameras=None)
    sc.reset(seed=2)
    _, obs, info = sc.step()
    yield sc, obs, info
    sc.close()


def _T(truth):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(truth[3:6]).as_matrix()
    T[:3, 3] = truth[:3]
    return T


def _centroid(image):
    v, u = np.nonzero(np.asarray(image) > 0)
    return np.array([u.mean(), v.mean()])


def _project(K, p):
    uvw = K @ p
    return uvw[:2] / uvw[2]


def test_orbit_candidates_look_at_the_estimated_object_from_the_asked_offsets(episode):
    sc, obs, info = episode
    T_w_cr = info["T_world_camera_odometry"]
    center = sc.T_world_object[:3, 3] + [0.01, -0.02, 0.0]            # an estimate
    cands = orbit_candidates(T_w_cr, center, azimuths_deg=(-40.0, 0.0, 40.0),
                             elevations_deg=(0.0, 20.0), distance_scales=(1.0, 0.8))
    assert cands[0].name == "stay"
    np.testing.assert_array_equal(cands[0].pose, np.eye(4))
    assert len(cands) == 1 + 3 * 2 * 2 - 1                            # (0, 0, 1) left out
    r0 = T_w_cr[:3, 3] - center
    a0, D = np.arctan2(r0[1], r0[0]), np.linalg.norm(r0)
    for c in cands[1:]:
        T_w_v = T_w_cr @ c.pose
        in_view = np.linalg.inv(T_w_v) @ np.r_[center, 1.0]
        np.testing.assert_allclose(in_view[:2], 0.0, atol=1e-9)       # on the optical axis
        r = T_w_v[:3, 3] - center
        np.testing.assert_allclose(np.linalg.norm(r), c.params["distance_scale"] * D, rtol=1e-9)
        da = np.rad2deg(np.angle(np.exp(1j * (np.arctan2(r[1], r[0]) - a0))))
        np.testing.assert_allclose(da, c.params["azimuth_deg"], atol=1e-6)
        assert T_w_v[2, 3] >= 0.55
        np.testing.assert_allclose(T_w_v[:3, :3] @ T_w_v[:3, :3].T, np.eye(3), atol=1e-12)
    assert cands[find_move(cands, {"azimuth_deg": 40.0, "elevation_deg": 0.0,
                                   "distance_scale": 1.0})].name == "az+40_el+0_d1"
    with pytest.raises(ValueError, match="params"):
        find_move(cands, {"azimuth_deg": 7.0})
    with pytest.raises(ValueError, match="object_world"):
        orbit_candidates(T_w_cr, T_w_cr[:3, 3])


def test_staying_puts_the_camera_where_it_was(episode):
    sc, obs, info = episode
    move = execute_move(sc, info, ViewCandidate("stay", np.eye(4)), seed=1)
    np.testing.assert_allclose(move.truth[:3], info["truth"][:3], atol=0.01)   # odometry noise
    robot = [v for v in move.observation.views if v.name == "robot"][0]
    before = [v for v in obs.views if v.name == "robot"][0]
    np.testing.assert_allclose(_centroid(robot.image), _centroid(before.image), atol=3.0)
    np.testing.assert_array_equal(move.control.robot_motion, np.eye(4))


def test_an_orbit_move_sees_the_object_where_the_truth_projects(episode):
    sc, obs, info = episode
    T_w_cr = info["T_world_camera_odometry"]
    cands = orbit_candidates(T_w_cr, object_estimate_world(T_w_cr, info["truth"][:3]))
    c = cands[find_move(cands, FIXED_MOVE)]
    move = execute_move(sc, info, c, seed=3)
    assert isinstance(move.control, CameraMotion)
    np.testing.assert_allclose(move.control.robot_motion, np.linalg.inv(c.pose), atol=1e-12)
    np.testing.assert_allclose(move.T_world_camera_odometry, T_w_cr @ c.pose, atol=1e-12)
    # the true camera is the commanded one up to the odometry noise
    np.testing.assert_allclose(move.T_world_camera[:3, 3], (T_w_cr @ c.pose)[:3, 3], atol=0.02)
    T_v_o = _T(move.truth)
    for view in move.observation.views:
        assert view.sees_object, view.name
        T_c_o = np.linalg.inv(np.asarray(view.pose)) @ T_v_o
        np.testing.assert_allclose(_project(view.intrinsics, T_c_o[:3, 3]),
                                   _centroid(view.image), atol=12.0)
    # the object sits near the new robot image's centre (the camera looks at it)
    robot = [v for v in move.observation.views if v.name == "robot"][0]
    K = robot.intrinsics
    np.testing.assert_allclose(_centroid(robot.image), K[:2, 2], atol=25.0)
    again = execute_move(sc, info, c, seed=3)
    for a, b in zip(move.observation.views, again.observation.views):
        np.testing.assert_array_equal(a.image, b.image)
    other = execute_move(sc, info, c, seed=4)
    assert not np.array_equal(move.T_world_camera, other.T_world_camera)


def test_execute_move_rejects_bad_input(episode):
    sc, obs, info = episode
    bent = np.eye(4)
    bent[0, 0] = 2.0
    with pytest.raises(ValueError, match="candidate.pose"):
        execute_move(sc, info, ViewCandidate("bent", bent))
    with pytest.raises(ValueError, match="candidate"):
        execute_move(sc, info, np.eye(4))
    with pytest.raises(ValueError, match="info"):
        execute_move(sc, {}, ViewCandidate("stay", np.eye(4)))


def _codebook(encoder, crops):
    from probrob.tracking import build_codebook

    return build_codebook(crops, RotationGrid(30.0), encoder, "mug")


def test_calibration_measures_noise_and_misalignment(episode):
    sc = episode[0]
    c = sc.config
    crops = render_view_crops(sc.spec, sc.object_name, RotationGrid(30.0),
                              distance_m=c.codebook_distance_m, crop_size_m=c.crop_size_m,
                              crop_pixels=c.crop_pixels)
    encoder = PCAEncoder(16).fit(crops, rng=0)
    cal = calibrate_observation_model(sc, encoder, n_crops=60, rng=0)
    assert 0 < cal["embedding_noise_std"] < 0.25
    assert 0 < cal["shift_cosine_median"] < 1
    # rho is the scale at which exp(-d / rho) gives the measured median cosine
    np.testing.assert_allclose(np.exp(-0.1 / cal["crop_offset_scale"]),
                               cal["shift_cosine_median"], rtol=1e-9)
    np.testing.assert_allclose(np.exp(-0.1 / cal["crop_zoom_scale"]),
                               cal["zoom_cosine_median"], rtol=1e-9)
    best = calibrate_observation_model(sc, encoder, codebook=_codebook(encoder, crops),
                                       n_crops=60, rng=0)
    assert best["embedding_noise_std"] == cal["embedding_noise_std"]
    # a shifted crop keeps more of its best codebook match than of its own code
    assert best["shift_cosine_median"] > cal["shift_cosine_median"]
    assert calibrate_observation_model(sc, encoder, n_crops=60, rng=0) == cal
    wide = calibrate_observation_model(sc, encoder, n_crops=60, rng=0, shift_fraction=0.2)
    assert wide["shift_cosine_median"] < cal["shift_cosine_median"]
