"""The tracking_table world, TrackingScenario and the PyBullet codebooks (issue 4)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.sim.tracking import TrackingScenario, model_points, object_codebook
from probrob.tracking import CameraMotion, MultiViewObservation, RotationGrid

GRID = RotationGrid(15.0)


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    sc = TrackingScenario(object="duck", n_steps=2, grid=GRID,
                          cache_dir=tmp_path_factory.mktemp("cache"))
    obs, info = sc.reset(seed=4)
    steps = [sc.step() for _ in range(2)]
    yield sc, obs, info, steps
    sc.close()


def _project(K, T_c_o):
    uvw = K @ T_c_o[:3, 3]
    return uvw[:2] / uvw[2]


def _T(truth):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(truth[3:]).as_matrix()
    T[:3, 3] = truth[:3]
    return T


def test_truth_projects_onto_the_segmented_object_in_every_camera(episode):
    sc, obs, info, steps = episode
    T_cr_o = _T(info["truth"])
    for view in obs.views:
        assert view.sees_object
        mask = np.asarray(view.image) > 0
        v, u = np.nonzero(mask)
        T_c_o = np.linalg.inv(np.asarray(view.pose)) @ T_cr_o     # step 0: odometry exact
        np.testing.assert_allclose(_project(view.intrinsics, T_c_o), [u.mean(), v.mean()],
                                   atol=12.0)


def test_controls_are_noisy_odometry_of_the_true_motion(episode):
    sc, obs, info, steps = episode
    control, obs1, info1 = steps[0]
    assert isinstance(control, CameraMotion) and isinstance(obs1, MultiViewObservation)
    true_motion = np.linalg.inv(info1["T_world_camera"]) @ info["T_world_camera"]
    np.testing.assert_allclose(control.robot_motion[:3, 3], true_motion[:3, 3], atol=0.03)
    assert np.linalg.norm(true_motion[:3, 3]) > 0.05                    # the robot moved
    # the object is static, so T^cr_1_o = motion T^cr_0_o
    np.testing.assert_allclose(_T(info1["truth"]), true_motion @ _T(info["truth"]), atol=1e-9)
    assert set(control.external_poses) == {"external_1", "external_2"}


def test_prior_from_first_detection_is_near_the_truth(episode):
    sc, obs, info, steps = episode
    assert sc.prior.means.shape == (3, 3)
    np.testing.assert_allclose(sc.prior.means, np.tile(info["truth"][:3], (3, 1)), atol=0.12)


def test_same_seed_same_frames(tmp_path):
    a = TrackingScenario(object="cube", n_steps=1, grid=GRID, cache_dir=tmp_path)
    b = TrackingScenario(object="cube", n_steps=1, grid=GRID, cache_dir=tmp_path)
    try:
        for sc in (a, b):
            sc.reset(seed=9)
        (ca, oa, ia), (cb, ob, ib) = a.step(), b.step()
        np.testing.assert_array_equal(oa.views[0].image, ob.views[0].image)
        np.testing.assert_array_equal(ca.robot_motion, cb.robot_motion)
        np.testing.assert_array_equal(ia["truth"], ib["truth"])
    finally:
        a.close()
        b.close()


def test_object_chosen_by_seed_and_bad_arguments(tmp_path):
    sc = TrackingScenario(n_steps=1, grid=GRID, objects=("duck", "mug"), cache_dir=tmp_path)
    try:
        sc.reset(seed=3)
        assert sc.object_name == "mug"
        sc.reset(seed=2)
        assert sc.object_name == "duck"
        sc.select_run(5)                       # the run's index chooses, not the seed
        sc.reset(seed=2)
        assert sc.object_name == "mug"
        sc.select_run(4)
        sc.reset(seed=3)
        assert sc.object_name == "duck"
        for bad in (-1, 1.5, True):
            with pytest.raises(ValueError, match="run"):
                sc.select_run(bad)
    finally:
        sc.close()
    with pytest.raises(ValueError, match="object"):
        TrackingScenario(object="banana")
    with pytest.raises(ValueError, match="cameras"):
        TrackingScenario(cameras=("external_1",))


def test_codebook_is_cached_and_matches_its_renders(episode, tmp_path):
    sc, *_ = episode
    cb1, enc1, info1 = object_codebook(sc.spec, "lego", GRID, cache_dir=tmp_path)
    cb2, enc2, info2 = object_codebook(sc.spec, "lego", GRID, cache_dir=tmp_path)
    assert not info1["cached"]["codebook"] and info2["cached"]["codebook"]
    assert enc1.fingerprint == enc2.fingerprint
    np.testing.assert_allclose(cb1.embeddings, cb2.embeddings)
    assert cb1.n_rotations == GRID.n_rotations
    np.testing.assert_allclose(np.linalg.norm(cb1.embeddings, axis=1), 1.0, atol=1e-5)


def test_model_points_fit_the_object_size(episode):
    sc, *_ = episode
    pts = model_points(sc.spec, "cube")
    np.testing.assert_allclose(pts.max(axis=0) - pts.min(axis=0), [0.12] * 3, atol=1e-6)
