"""The PCA localization worlds and scenario: config, database, executed moves, T, episodes."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from probrob.core import WorldError
from probrob.core.scenario import Scenario
from probrob.localization import (ACTIONS, Action, CameraImages, EigenspaceModel, GridStateSpace,
                                  estimate_transitions)
from probrob.sim import World, load_world, read_world_file
from probrob.sim.localization import (ActuatorNoise, LocalizationScenario, PoseModel, PyBulletExecutor,
                                      build_space_model, nearest_states, read_localization_config,
                                      recognition_rate, render_database, render_test_base,
                                      sample_transitions, space_model_fingerprint, test_base_offsets)
from probrob.sim.paths import worlds_dir

ROBOT = (worlds_dir() / "assets" / "mobile_base.urdf").as_posix()

# A bare 2 x 3 room (walls only, 0.5 m outside the grid, grid origin at world (10, 20)), for
# moves whose result is known exactly.
BARE_ROOM = f"""
[world]
name = "bare_room"
scenario = "localization"
[robot]
urdf = "{ROBOT}"
position = [10.5, 20.5, 0.0]
[[cameras]]
name = "forward"
width = 16
height = 12
hfov_deg = 60
mount = "base"
position = [0.0, 0.0, 0.95]
look_at = [1.0, 0.0, 0.95]
[[bodies]]
name = "wall_east"
shape = "box"
size = [0.1, 4, 2.5]
position = [13.55, 21.0, 1.25]
[[bodies]]
name = "wall_west"
shape = "box"
size = [0.1, 4, 2.5]
position = [9.45, 21.0, 1.25]
[[bodies]]
name = "wall_north"
shape = "box"
size = [5, 0.1, 2.5]
position = [11.5, 22.55, 1.25]
[localization]
grid_origin_m = [10.0, 20.0]
rows = 2
cols = 3
clearance_m = 0.27
[localization.lights.training]
ambient = 0.6
[localization.lights.changed]
ambient = 0.3
direction = [-1.0, 0.0, 0.5]
"""


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


@pytest.fixture(scope="module")
def room():
    with load_world("pca_room") as world:
        yield world


@pytest.fixture(scope="module")
def database(room):
    return render_database(room, rng=0)


@pytest.fixture
def bare(tmp_path):
    path = tmp_path / "bare_room.toml"
    path.write_text(textwrap.dedent(BARE_ROOM))
    with load_world(path) as world:
        yield world


def quiet(world):
    """An executor of ``world`` without actuator noise."""
    config = read_localization_config(world.spec)
    zero = ActuatorNoise(**{f.name: 0.0 for f in dataclasses.fields(ActuatorNoise)})
    return PyBulletExecutor(world, dataclasses.replace(config, actuator_noise=zero))


# -- worlds -------------------------------------------------------------------------------
def test_room_is_the_papers_test_area():
    config = read_localization_config(read_world_file(worlds_dir() / "pca_room.toml"))
    space = config.state_space()
    assert space.n_states == 144 and space.rows * space.cols * space.cell_size ** 2 == 18.0
    assert config.cameras == ("forward", "side") and config.side_heading_offset == 2
    assert set(config.actions) == set(Action) and config.turn_deg == 45.0
    assert config.lights["training"] != config.lights["changed"]
    assert set(config.lights["changed"]) >= {"direction", "color", "ambient", "diffuse"}


def test_hall_is_the_rooms_grid_with_repeated_and_symmetric_walls():
    spec = read_world_file(worlds_dir() / "pca_hall.toml")
    room = read_localization_config(read_world_file(worlds_dir() / "pca_room.toml"))
    config = read_localization_config(spec)
    assert config.state_space().same_as(room.state_space()) and config.cameras == room.cameras
    assert config.lights["training"] == room.lights["training"] and config.lights["changed"]["shadow"]
    bodies = {b.name: b for b in spec.bodies}
    for i in range(3):                  # the same window on both long walls, mirrored
        n, s = bodies[f"window_n{i}"], bodies[f"window_s{2 - i}"]
        assert n.size == s.size and n.position[0] + s.position[0] == pytest.approx(6.0)
        assert n.position[1] + s.position[1] == pytest.approx(3.0)
    w, e = bodies["door_w"], bodies["door_e"]
    assert w.size == e.size and w.position[0] + e.position[0] == pytest.approx(6.0)
    assert len({tuple(b.color) for b in spec.bodies if b.group == "wall"}) == 1


@pytest.mark.slow
def test_hall_is_as_hard_as_the_papers_test_area():
    """PCA alone on the test base: the paper's "near 36 %" and 10 %, within 5 points."""
    from probrob.experiments.localization import recognition_rates
    from probrob.sim.localization import LocalizationScenario

    with LocalizationScenario("pca_hall") as scenario:
        rates = recognition_rates(scenario)
    assert abs(rates["training"] - 0.36) <= 0.05 and abs(rates["changed"] - 0.10) <= 0.05, rates


def test_office_blocked_cells_are_its_desks_and_pillars():
    spec = read_world_file(worlds_dir() / "pca_office.toml")
    space = read_localization_config(spec).state_space()
    assert 200 <= space.n_states // 8 <= 400                     # several hundred cells
    covered = np.zeros((space.rows, space.cols), dtype=bool)
    for body in spec.bodies:
        if body.group in ("desk", "pillar"):
            lo = np.floor(np.array(body.position[:2]) - np.array(body.size[:2]) / 2).astype(int)
            hi = np.ceil(np.array(body.position[:2]) + np.array(body.size[:2]) / 2).astype(int)
            covered[lo[1]:hi[1], lo[0]:hi[0]] = True               # rows are y, cols are x
    np.testing.assert_array_equal(covered, space.blocked)


def test_config_errors_name_the_key(tmp_path):
    path = tmp_path / "w.toml"
    for old, new, key in [("rows = 2", "rows = 2\nspeed = 3", "localization.speed"),
                          ("[localization.lights.changed]", "[localization.lights.dark]",
                           "localization.lights.changed"),
                          ("rows = 2", "rows = 2\nside_camera = \"left\"", "localization.side_camera"),
                          ("rows = 2", "rows = 2\nblocked = [[5, 0]]", "localization.blocked")]:
        path.write_text(textwrap.dedent(BARE_ROOM).replace(old, new))
        with pytest.raises(WorldError, match=key):
            read_localization_config(read_world_file(path))


# -- database -------------------------------------------------------------------------------
def test_database_shape_determinism_and_restored_world(room, database):
    robot = room.robot()
    robot.set_planar_pose(1.2, 2.3, 0.4)
    pose, light = robot.base_pose, room.light
    again = render_database(room, rng=0)
    for name in ("forward", "side"):
        assert database[name].shape == (144, 48, 64) and database[name].dtype == np.float32
        np.testing.assert_array_equal(again[name], database[name])     # bit for bit
    np.testing.assert_array_equal(robot.base_pose, pose)
    assert room.light == light
    other = render_database(room, rng=1, cameras=["forward"])["forward"]
    assert not np.array_equal(other, database["forward"])              # other camera noise
    np.testing.assert_allclose(other.mean(), database["forward"].mean(), atol=0.1)


def test_side_camera_sees_the_forward_view_two_headings_on(room, database):
    # both cameras share a centre, so side at (cell, h) == forward at (cell, h + 2) up to
    # the pixel noise (std 2 each, so the difference has std 2.8)
    space = read_localization_config(room.spec).state_space()
    diff = database["side"] - database["forward"][space.rotated(2)]
    assert np.abs(diff).mean() < 3.0
    assert np.abs(database["side"] - database["forward"]).mean() > 10.0


def test_recognition_in_eigenspace(room, database):
    space = read_localization_config(room.spec).state_space()
    model = EigenspaceModel.fit(database["forward"], np.arange(144), 144, 20)
    # another noise draw at the cell centres: each image is nearest to its own state
    noisy = render_database(room, rng=7, cameras=["forward"])["forward"]
    assert np.mean([np.argmin(model.distances(im)) == s for s, im in enumerate(noisy)]) > 0.95
    # the test base (shifted positions) under both lights; the paper saw ~36 % and ~10 %
    offsets = test_base_offsets(room)
    assert np.all(np.abs(offsets[:, :2]) <= 0.25) and np.abs(offsets[:, :2]).max() > 0.2
    rates = {}
    for light in ("training", "changed"):
        base = render_test_base(room, light, cameras=["forward"])["forward"]
        rates[light] = recognition_rate(model, base)
        loop = np.mean([np.argmin(model.distances(im)) == s for s, im in enumerate(base)])
        assert rates[light] == loop
    print(f"PCA-alone recognition on the test base: {rates}")
    assert rates["training"] > 20 / space.n_states                    # far above chance
    assert rates["changed"] < rates["training"]                        # the light matters
    with pytest.raises(ValueError, match="images"):
        recognition_rate(model, base[:10])


def test_space_model_cache_and_fingerprint(room, tmp_path):
    first = build_space_model(room, "forward", 8, cache_dir=tmp_path)
    files = list((tmp_path / "localization").glob("pca_room-forward-training-k8-*.npz"))
    assert len(files) == 1
    again = build_space_model(room, "forward", 8, cache_dir=tmp_path)          # from the file
    np.testing.assert_array_equal(again.weights, first.weights)
    assert again.info.fingerprint == space_model_fingerprint(room, "forward") == first.info.fingerprint
    again.check_compatible("pca_room", "forward", space_model_fingerprint(room, "forward"))
    assert space_model_fingerprint(room, "side") != first.info.fingerprint
    with pytest.raises(ValueError, match="fingerprint"):
        again.check_compatible("pca_room", "forward", space_model_fingerprint(room, "side"))


def test_database_bad_input(room):
    with pytest.raises(ValueError, match="offsets"):
        render_database(room, offsets=np.zeros((10, 3)))
    with pytest.raises(ValueError, match="light"):
        render_database(room, light="dusk")


# -- moves and T ---------------------------------------------------------------------------
def test_noise_free_moves_are_nominal_and_stop_before_walls(bare):
    ex = quiet(bare)
    starts = np.array([[0.5, 0.5, 0.0],                 # free: 1 m along +x
                       [0.5, 0.5, np.pi / 4],           # diagonal: sqrt(2) m
                       [2.5, 0.5, 0.0],                 # east wall at x = 3.5: stop 0.27 before
                       [1.5, 1.5, np.pi / 2],           # north wall at y = 2.5
                       [1.5, 0.5, 0.0], [1.5, 0.5, 0.0]])
    actions = [Action.FORWARD] * 4 + [Action.TURN_LEFT, Action.TURN_RIGHT]
    out = ex.execute(starts, actions, 0)
    expected = np.array([[1.5, 0.5, 0.0], [1.5, 1.5, np.pi / 4], [3.5 - 0.27, 0.5, 0.0],
                         [1.5, 2.5 - 0.27, np.pi / 2], [1.5, 0.5, np.pi / 4],
                         [1.5, 0.5, 2 * np.pi - np.pi / 4]])
    np.testing.assert_allclose(out, expected, atol=1e-3)
    # the robot was parked for the rays and put back
    np.testing.assert_allclose(bare.robot().base_pose[:2, 3], [10.5, 20.5], atol=1e-9)
    # to the south there is no wall: the robot leaves the grid, nearest_states clips
    space = read_localization_config(bare.spec).state_space()
    leave = ex.execute([0.5, 0.5, 3 * np.pi / 2], "forward", 0)
    np.testing.assert_allclose(leave[:2], [0.5, -0.5], atol=1e-9)
    assert nearest_states(space, leave[None])[0] == space.index(0, 0, 6)


def test_nearest_states_agrees_with_the_state_space(rng):
    space = GridStateSpace(3, 4, blocked=[(1, 1)])
    poses = np.c_[rng.uniform(0, 4, 300), rng.uniform(0, 3, 300), rng.uniform(-7, 7, 300)]
    fast = nearest_states(space, poses)
    free = [(r, c) for r in range(3) for c in range(4) if not space.blocked[r, c]]
    n_blocked = 0
    for pose, s in zip(poses, fast):
        row, col, h = space.unravel(int(s))
        if space.blocked[int(pose[1]), int(pose[0])]:             # loop: nearest free centre
            n_blocked += 1
            d = [np.hypot(c + 0.5 - pose[0], r + 0.5 - pose[1]) for r, c in free]
            assert (row, col) == free[int(np.argmin(d))]
            assert h == space.unravel(space.nearest_state([1.5, 0.5, pose[2]]))[2]
        else:
            assert s == space.nearest_state(pose)
    assert n_blocked > 5
def test_sampled_transitions_give_mostly_nominal_moves(room):
    samples = sample_transitions(room, 12, 3)
    again = sample_transitions(room, 12, 3)
    for x, y in zip(samples, again):
        np.testing.assert_array_equal(x, y)
    s, a, s_next = samples
    assert s.size == 144 * 3 * 12 and not np.array_equal(s_next, s)
    space = read_localization_config(room.spec).state_space()
    T = estimate_transitions(space, samples, alpha=1.0)
    for action in ACTIONS:
        best = np.asarray(T.matrix(action).argmax(axis=1)).ravel()
        agree = np.mean(best == space.successors(action))
        assert agree > (0.75 if action is Action.FORWARD else 0.95), (action, agree)
        # noisy moves: some probability leaves the nominal successor
        nominal_p = T.matrix(action)[np.arange(144), space.successors(action)]
        assert 0.6 < np.mean(nominal_p) < 0.99


# -- scenario -------------------------------------------------------------------------------
def episode(scenario, seed, n):
    obs, info = scenario.reset(seed)
    out = [(None, obs, info)]
    for _ in range(n):
        out.append(scenario.step())
    return out


def test_scenario_is_deterministic_and_keeps_truth_in_info(room):
    scenario = LocalizationScenario(room, n_steps=6)
    assert isinstance(scenario, Scenario) and scenario.name == "localization"
    a, b = episode(scenario, 5, 6), episode(scenario, 5, 6)
    space = scenario.state_space
    for (ca, oa, ia), (cb, ob, ib) in zip(a, b):
        assert ca == cb
        np.testing.assert_array_equal(oa.forward, ob.forward)
        np.testing.assert_array_equal(oa.side, ob.side)
        np.testing.assert_array_equal(ia["truth"], ib["truth"])
    for t, (control, obs, info) in enumerate(a):
        assert control is None or isinstance(control, Action)
        assert isinstance(obs, CameraImages)
        assert {f.name for f in dataclasses.fields(obs)} == {"forward", "side"}
        assert obs.forward.shape == (48, 64) and obs.forward.dtype == np.float32
        assert set(info) == {"truth", "state_index", "t", "kidnapped"} and info["t"] == t
        assert info["truth"].shape == (3,) and info["state_index"] == space.nearest_state(info["truth"])
        # grid pose model: within a test-base offset of the state's centre
        centre = space.centers[info["state_index"]]
        assert np.all(np.abs(info["truth"][:2] - centre[:2]) <= 0.25 + 1e-9)
    c = episode(scenario, 6, 6)
    assert not np.array_equal(c[0][1].forward, a[0][1].forward)


def test_episode_unchanged_by_rendering_in_between(room):
    scenario = LocalizationScenario(room, n_steps=4, light="changed")
    plain = episode(scenario, 9, 4)
    scenario.reset(9)
    mixed = [None]
    for _ in range(4):
        render_database(room, GridStateSpace(1, 1), rng=2)      # other renders and noise draws
        mixed.append(scenario.step())
    for (_, o1, i1), (_, o2, i2) in zip(plain[1:], mixed[1:]):
        np.testing.assert_array_equal(o1.forward, o2.forward)
        np.testing.assert_array_equal(i1["truth"], i2["truth"])


def test_kidnapping_and_continuous_poses(room):
    plain = episode(LocalizationScenario(room, n_steps=5), 2, 5)
    steps = episode(LocalizationScenario(room, n_steps=5, kidnap_at=3), 2, 5)
    assert [info["kidnapped"] for _, _, info in steps] == [False, False, False, True, False, False]
    for (_, o1, i1), (_, o2, i2) in zip(plain[:3], steps[:3]):      # the same until the kidnap
        np.testing.assert_array_equal(o1.forward, o2.forward)
        assert i1["state_index"] == i2["state_index"]
    assert steps[3][2]["state_index"] != plain[3][2]["state_index"]  # teleported elsewhere
    cont = LocalizationScenario(room, n_steps=8, pose_model="continuous")
    assert cont.pose_model is PoseModel.CONTINUOUS
    out = episode(cont, 2, 8)
    for (_, _, before), (control, _, after) in zip(out[:-1], out[1:]):
        moved = np.hypot(*(after["truth"][:2] - before["truth"][:2]))
        if control is Action.FORWARD:
            assert moved < 1.8
        else:
            assert moved == 0.0                                     # turns on the spot


def test_scenario_bad_input(room):
    with pytest.raises(ValueError, match="kidnap_at"):
        LocalizationScenario(room, kidnap_at=0)
    with pytest.raises(ValueError, match="n_steps"):
        LocalizationScenario(room, n_steps=-1)
    with pytest.raises(ValueError, match="light"):
        LocalizationScenario(room, light="dusk")
    with pytest.raises(ValueError, match="poses"):
        PyBulletExecutor.from_world(room).execute(np.zeros((2, 2)), "forward")
    with pytest.raises(ValueError, match="actions"):
        PyBulletExecutor.from_world(room).execute(np.zeros((2, 3)), ["forward", "jump"])
    assert isinstance(room, World) and not room.closed       # the scenario does not own it


def test_office_moves_towards_desks_stop_at_them():
    with load_world("pca_office") as office:
        space = read_localization_config(office.spec).state_space()
        h = space.headings_of
        r = space.rows_of + np.round(np.sin(h * np.pi / 4)).astype(int)
        c = space.cols_of + np.round(np.cos(h * np.pi / 4)).astype(int)
        inside = (r >= 0) & (r < space.rows) & (c >= 0) & (c < space.cols)
        facing = np.flatnonzero(inside)[space.blocked[r[inside], c[inside]]]   # a desk ahead
        assert facing.size > 100
        start = np.repeat(space.centers[facing], 3, axis=0)
        end = PyBulletExecutor.from_world(office).execute(start, "forward", 1)
        cells = np.floor(end[:, [1, 0]]).astype(int)
        assert not np.any(space.blocked[cells[:, 0], cells[:, 1]])
        # they bumped: most stay in their own cell (a diagonal move may slide past a corner)
        assert np.mean(nearest_states(space, end) // 8 == np.repeat(facing, 3) // 8) > 0.8


def test_office_robot_never_drives_into_a_desk():
    # continuous poses, many forward moves: the rays must stop the robot at the desks,
    # pillars and walls (a pose inside a blocked cell would mean it drove through one)
    with LocalizationScenario("pca_office", n_steps=60, pose_model="continuous") as scenario:
        space = scenario.state_space
        steps = episode(scenario, 4, 60)
        assert sum(c is Action.FORWARD for c, _, _ in steps) > 20
        for _, obs, info in steps:
            x, y = info["truth"][:2]
            assert -0.5 < x < space.cols + 0.5 and -0.5 < y < space.rows + 0.5
            r, c = int(np.floor(y)), int(np.floor(x))
            if 0 <= r < space.rows and 0 <= c < space.cols:
                assert not space.blocked[r, c], (info["t"], x, y)
            assert obs.forward.shape == obs.side.shape == (48, 64)


def test_map_description_is_json_and_in_the_map_frame(bare):
    import json

    scenario = LocalizationScenario(bare)
    d = json.loads(json.dumps(scenario.map_description()))
    assert (d["rows"], d["cols"], d["blocked"]) == (2, 3, [])
    walls = {f["name"]: f for f in d["footprints"]}
    assert set(walls) == {"wall_east", "wall_west", "wall_north"}
    np.testing.assert_allclose(walls["wall_east"]["center"], [3.55, 1.0])   # world - origin (10, 20)


def test_unwritable_cache_still_gives_the_model(room, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    model = build_space_model(room, "forward", 4, cache_dir=blocker)      # mkdir fails
    assert model.n_components == 4 and model.n_states == 144


def test_calibration_distances_cached_and_equal_to_the_per_image_ones(room, tmp_path):
    scenario = LocalizationScenario(room, cache_dir=tmp_path)
    model = build_space_model(room, "forward", cache_dir=tmp_path)
    D = scenario.calibration_distances(seed=5)
    assert D.shape == (144, 144) and len(list((tmp_path / "localization").glob("*testbase*"))) == 1
    np.testing.assert_array_equal(scenario.calibration_distances(seed=5), D)       # from the cache
    base = render_test_base(room, "training", 5, cameras=["forward"])["forward"]
    for s in (0, 77, 143):
        np.testing.assert_allclose(D[s], model.distances(base[s]), rtol=1e-6)
    assert np.mean(D.argmin(axis=1) == np.arange(144)) == recognition_rate(model, base)
