"""CorridorScenario: the API the estimators and the runner use, seeding and truth hygiene."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from probrob.core import ClosedError, NotResetError, WorldError
from probrob.core.scenario import Scenario
from probrob.corridor.models import CorridorMap, DetectorModel, DoorObservation, OdometryNoise
from probrob.sim.corridor import CorridorScenario


def run(scenario, seed, n=None):
    obs, info = scenario.reset(seed)
    out = [(None, obs, info)]
    for _ in range(scenario.n_steps if n is None else n):
        out.append(scenario.step())
    return out


def test_attributes_from_the_world_file(corridor):
    assert isinstance(corridor, Scenario)
    assert corridor.name == "corridor" and corridor.n_steps == 60
    assert isinstance(corridor.corridor_map, CorridorMap)
    assert isinstance(corridor.odometry_noise, OdometryNoise)
    assert isinstance(corridor.detector_model, DetectorModel)
    assert corridor.corridor_map.length == 25.0 and 4 <= len(corridor.corridor_map.door_centers) <= 6
    gaps = np.diff(corridor.corridor_map.doors)
    assert len(set(np.round(gaps, 3))) > 2                         # not periodic
    hfov_half = math.atan(corridor.camera.width / 2 / corridor.camera.K[0, 0])
    np.testing.assert_allclose(corridor.detector_model.view_half_width_m,
                               corridor.wall_distance_m * math.tan(hfov_half), rtol=1e-12)
    assert corridor.world_path.endswith("corridor.toml") and corridor.world_path.startswith("/")


def test_episode_shapes_and_truth_only_in_info(corridor):
    steps = run(corridor, 5, n=8)
    for t, (control, obs, info) in enumerate(steps):
        assert isinstance(obs, DoorObservation)
        assert set(info) == {"truth", "t"} and info["t"] == t
        assert info["truth"].shape == (1,) and info["truth"].dtype == np.float64
        if control is not None:
            assert control.shape == (1,) and control.dtype == np.float64
        # the observation carries only detector output
        assert {f.name for f in dataclasses.fields(obs)} == {"door_visible", "offset"}
    truths = np.array([s[2]["truth"][0] for s in steps])
    controls = np.array([s[0][0] for s in steps[1:]])
    assert not np.array_equal(np.diff(truths), controls)          # odometry is noisy
    np.testing.assert_allclose(np.diff(truths), controls, atol=0.15)


def test_observations_agree_with_the_map(corridor):
    # at every step, "door visible" iff the optical axis is on a door, except within a few cm
    # of a door edge; offsets match the truth
    doors, half = corridor.corridor_map.doors, corridor.corridor_map.door_width / 2
    for _, obs, info in run(corridor, 11, n=40):
        x = info["truth"][0]
        distance = np.abs(doors - x)
        if np.all(np.abs(distance - half) > 0.03):
            assert obs.door_visible == bool(np.any(distance < half))
        if obs.offset is not None:
            assert obs.offset == pytest.approx((doors - x)[np.argmin(distance)], abs=0.02)


def test_same_seed_same_episode_in_two_scenarios():
    episodes = []
    for _ in range(2):
        with CorridorScenario("corridor", n_steps=6, keep_images=True) as scenario:
            episodes.append(run(scenario, np.random.SeedSequence(42)))
    for (c1, o1, i1), (c2, o2, i2) in zip(*episodes):
        assert o1 == o2
        np.testing.assert_array_equal(i1["truth"], i2["truth"])
        np.testing.assert_array_equal(i1["image"], i2["image"])
        assert i1["image"].shape == (96, 128, 3) and i1["image"].dtype == np.uint8
        if c1 is not None:
            np.testing.assert_array_equal(c1, c2)


def test_seeds_differ_and_repeat(corridor):
    def truths(seed):
        return [s[2]["truth"][0] for s in run(corridor, seed, n=3)]

    assert truths(1) != truths(2)
    ss = np.random.SeedSequence(9)
    assert truths(ss) == truths(ss) == truths(9)


def test_turns_back_at_the_ends(corridor):
    lo, hi = corridor.drivable
    corridor.reset(0)
    corridor._x = hi - 0.1                                        # as if the episode got here
    control, _, info = corridor.step()
    assert control[0] < 0 and info["truth"][0] < hi
    corridor._x = lo + 0.1
    control, _, info = corridor.step()
    assert control[0] > 0


def test_start_is_uniform_in_the_drivable_range(corridor):
    lo, hi = corridor.drivable
    starts = np.array([corridor.reset(seed)[1]["truth"][0] for seed in range(40)])
    assert np.all((starts >= lo) & (starts <= hi))
    assert starts.min() < lo + 0.3 * (hi - lo) and starts.max() > hi - 0.3 * (hi - lo)


def test_step_before_reset_and_after_close():
    scenario = CorridorScenario("corridor", n_steps=3)
    with pytest.raises(NotResetError):
        scenario.step()
    scenario.reset(0)
    scenario.close()
    scenario.close()
    with pytest.raises(ClosedError):
        scenario.step()
    with pytest.raises(ClosedError):
        scenario.reset(0)


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_steps"):
        CorridorScenario("corridor", n_steps=-1)
    with pytest.raises(WorldError, match="nope.toml"):
        CorridorScenario("nope")


def test_doors_must_match_the_map(write_world, corridor_text):
    text = corridor_text.replace("door_centers_m = [2.5, 5, 10.5", "door_centers_m = [2.6, 5, 10.5")
    assert text != corridor_text
    path = write_world(text)
    with pytest.raises(WorldError, match="corridor.door_centers_m") as err:
        CorridorScenario(path)
    assert str(path) in str(err.value)


def test_corridor_table_is_checked(write_world, corridor_text):
    path = write_world(corridor_text.replace("step_m = 0.25", "step_m = 0.25\nstep_size = 1"))
    with pytest.raises(WorldError, match=r"corridor\.step_size"):
        CorridorScenario(path)
    path = write_world(corridor_text.replace("p_hit = 0.98", "p_hit = 1.5"))
    with pytest.raises(WorldError, match="p_hit"):
        CorridorScenario(path)


def test_measured_detector_statistics_match_the_world_file(corridor):
    from probrob.sim.corridor.stats import measure_detector

    stats = measure_detector(corridor, n_poses=80, seed=3)
    model = corridor.detector_model
    assert stats.n_on_door > 10 and stats.n_off_door > 40
    assert stats.p_hit >= model.p_hit - 0.1
    assert stats.p_false_alarm <= model.p_false_alarm + 0.05
    assert abs(stats.offset_bias_m) < model.offset_std_m
    assert stats.offset_std_m < 3 * model.offset_std_m
    with pytest.raises(ValueError, match="x"):
        corridor.observe_at(-1.0)
