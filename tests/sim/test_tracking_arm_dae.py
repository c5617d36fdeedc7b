"""Issue 4 audit on the PyBullet side: the robot camera moves on its arm as well as with the
base, its odometry is noisy, the prior has one component per camera that sees the object,
DAE codebooks are cached beside PCA ones, and bad cameras / codebooks are clear errors."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.sim.tracking import (DAE_FAST_OPTIONS, EncoderKind, TrackingScenario,
                                  camera_look_at, make_encoder, object_codebook)
from probrob.tracking import CameraView, DenoisingAutoencoder, MultiViewRBPF, RotationGrid

GRID = RotationGrid(15.0)
TINY_DAE = DAE_FAST_OPTIONS | {"hidden_layer_sizes": (32, 8, 32), "max_iter": 2}


@pytest.fixture
def rng():
    return np.random.default_rng(11)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def cube_pca(episode):
    """The cube's PCA codebook (renders cached in the module's cache folder)."""
    sc, _ = episode
    return object_codebook(sc.spec, "cube", GRID, cache_dir=sc.cache_dir)


@pytest.fixture(scope="module")
def episode(cache):
    sc = TrackingScenario(object="mug", n_steps=4, grid=GRID, cache_dir=cache)
    obs, info = sc.reset(seed=6)
    frames = [(None, obs, info)] + [sc.step() for _ in range(4)]
    yield sc, frames
    sc.close()


def test_arm_lifts_swings_and_points_the_camera(episode):
    sc, frames = episode
    c = sc.config
    assert c.has_arm and c.arm_height_m == (1.05, 0.75) and c.arm_look_at_object
    heights = [f[2]["T_world_camera"][2, 3] for f in frames]
    np.testing.assert_allclose(heights, np.linspace(1.05, 0.75, 5), atol=1e-6)   # the lift
    # the swing: off the straight approach line in the middle, on it at both ends
    h = sc._heading
    normal = np.array([-np.sin(h), np.cos(h)])
    side = [float((f[2]["T_world_camera"][:2, 3] - sc.T_world_object[:2, 3]) @ normal)
            for f in frames]
    np.testing.assert_allclose([side[0], side[4]], 0.0, atol=1e-6)
    np.testing.assert_allclose(abs(side[2]), c.arm_sweep_m, atol=1e-6)
    np.testing.assert_allclose(abs(side[1]), c.arm_sweep_m * np.sin(np.pi / 4), atol=1e-6)
    # the wrist points the camera at the object: its centre on the optical axis
    for _, obs, info in frames:
        t = info["truth"][:3]
        np.testing.assert_allclose(t[:2] / t[2], 0.0, atol=1e-9)
        assert obs.views[0].sees_object


def test_camera_look_at_is_a_right_handed_opencv_frame(rng):
    for _ in range(5):
        pos, tgt = rng.normal(size=3), rng.normal(size=3)
        T = camera_look_at(pos, tgt)
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        local = R.T @ (tgt - pos)                                 # target on +z
        np.testing.assert_allclose(local[:2], 0.0, atol=1e-12)
        assert local[2] > 0 and R[2, 1] <= 1e-12                  # image y points down
    with pytest.raises(ValueError, match="target"):
        camera_look_at([0, 0, 1], [0, 0, 1])
    with pytest.raises(ValueError, match="up"):
        camera_look_at([0, 0, 0], [0, 0, 1])


def test_odometry_of_base_and_arm_is_noisy_but_close(episode):
    sc, frames = episode
    errors = []
    for (_, _, prev), (control, _, now) in zip(frames[:-1], frames[1:]):
        true = np.linalg.inv(now["T_world_camera"]) @ prev["T_world_camera"]
        odo = np.asarray(control.robot_motion)
        errors.append(np.linalg.norm(odo[:3, 3] - true[:3, 3]))
        rot = (Rotation.from_matrix(odo[:3, :3]).inv() * Rotation.from_matrix(true[:3, :3]))
        assert rot.magnitude() < np.deg2rad(1.0)
    assert 0 < max(errors) < 0.02 and min(errors) > 0              # noisy, but millimetres
    # the odometry estimate drifts from the true camera pose
    last = frames[-1][2]
    assert not np.allclose(last["T_world_camera_odometry"], last["T_world_camera"])


def test_prior_has_one_component_per_camera_that_sees_the_object(tmp_path, episode):
    sc, frames = episode
    assert sc.prior.names == ("robot", "external_1", "external_2")
    only_robot = TrackingScenario(object="mug", n_steps=1, grid=GRID, cameras=("robot",),
                                  cache_dir=tmp_path)
    try:
        only_robot.reset(seed=6)
        assert only_robot.prior.names == ("robot",)
        np.testing.assert_allclose(only_robot.prior.means[0], sc.prior.means[0], atol=1e-9)
    finally:
        only_robot.close()


def test_dae_codebook_is_cached_beside_the_pca_one(tmp_path, episode, cube_pca):
    import shutil

    sc, _ = episode
    for f in sc.cache_dir.glob("renders__cube__*.npz"):            # no second rendering
        shutil.copy(f, tmp_path / f.name)
    cb1, dae1, info1 = object_codebook(sc.spec, "cube", GRID, cache_dir=tmp_path,
                                       encoder="dae", encoder_options=TINY_DAE, n_train=50)
    cb2, dae2, info2 = object_codebook(sc.spec, "cube", GRID, cache_dir=tmp_path,
                                       encoder=EncoderKind.DAE, encoder_options=TINY_DAE,
                                       n_train=50)
    assert isinstance(dae1, DenoisingAutoencoder) and info1["encoder"] == "dae"
    assert not info1["cached"]["encoder"] and info2["cached"]["encoder"]
    assert info2["cached"]["codebook"] and dae1.fingerprint == dae2.fingerprint
    np.testing.assert_array_equal(cb1.embeddings, cb2.embeddings)
    cb3, pca, info3 = object_codebook(sc.spec, "cube", GRID, cache_dir=tmp_path)
    assert cb3.encoder_fingerprint.startswith("pca64-") and cb1.embedding_dim == 8
    names = sorted(p.name for p in tmp_path.glob("cube__*.npz"))
    assert len(names) == 2 and any("__dae8-" in n for n in names)
    assert len(list(tmp_path.glob("encoder__cube__*.npz"))) == 1
    assert info3["codebook_bytes"] == GRID.n_rotations * 64 * 4
    # other settings: another weights file, another codebook
    _, dae4, _ = object_codebook(sc.spec, "cube", GRID, cache_dir=tmp_path, encoder="dae",
                                 encoder_options=TINY_DAE | {"max_iter": 3}, n_train=50)
    assert dae4.fingerprint != dae1.fingerprint
    assert len(list(tmp_path.glob("encoder__cube__*.npz"))) == 2


def test_bad_encoder_choices():
    with pytest.raises(ValueError, match="^encoder: expected one of"):
        make_encoder("sift")
    with pytest.raises(ValueError, match="^encoder_options"):
        make_encoder("dae", {"n_hidden": 3})
    with pytest.raises(ValueError, match="^encoder_options"):
        make_encoder("pca", "64")
    with pytest.raises(ValueError, match="^encoder"):
        TrackingScenario(object="duck", encoder="autoencoder")


@pytest.fixture(scope="module")
def filter_and_frame(episode):
    sc, frames = episode
    codebook, encoder = sc.codebook()
    rbpf = MultiViewRBPF(codebook, encoder, n_particles=10).reset(sc.prior, rng=0)
    return rbpf, frames[1][1]


@pytest.mark.parametrize("field, value, message", [
    ("intrinsics", None, r"views\[1\]\.intrinsics: missing"),
    ("intrinsics", np.eye(3) * [[-300], [300], [1]], r"views\[1\]\.intrinsics"),
    ("intrinsics", np.ones((2, 3)), r"views\[1\]\.intrinsics"),
    ("pose", None, r"views\[1\]\.pose: missing"),
    ("pose", np.diag([2.0, 1.0, 1.0, 1.0]), r"views\[1\]\.pose: expected a rigid"),
    ("pose", np.eye(4)[:3], r"views\[1\]\.pose"),
])
def test_bad_camera_is_a_clear_error_and_changes_nothing(filter_and_frame, field, value,
                                                          message):
    rbpf, obs = filter_and_frame
    views = list(obs.views)
    views[1] = dataclasses.replace(views[1], **{field: value})
    before = rbpf.belief_
    with pytest.raises(ValueError, match=message):
        rbpf.update(views)
    assert rbpf.belief_ is before


def test_codebook_of_another_object_or_grid_is_refused(episode, cube_pca, monkeypatch):
    from probrob.experiments import tracking as entry
    from probrob.tracking import Codebook

    from probrob.experiments import get_scenario

    other, enc, _ = cube_pca
    profile = get_scenario("tracking").resolve_profile("fast")          # as the comparison builds it
    sc = entry._scenario_class()("tracking_table", profile, objects=("mug",), n_steps=4, grid=GRID,
                                 cache_dir=episode[0].cache_dir)
    sc.reset(seed=6)
    monkeypatch.setattr(sc, "codebook", lambda *a, **k: (other, enc))
    with pytest.raises(ValueError, match="^codebook: built for object 'cube', not 'mug'"):
        entry.multi_view(sc)
    grid30 = RotationGrid(30.0)
    coarse = Codebook(np.random.default_rng(0).normal(size=(grid30.n_rotations, 64)), grid30,
                      "mug", enc.fingerprint)
    monkeypatch.setattr(sc, "codebook", lambda *a, **k: (coarse, enc))
    with pytest.raises(ValueError, match="^codebook: built for so3grid-30deg, not "
                                         "so3grid-15deg"):
        entry.single_view_dae(sc)
    sc.close()
