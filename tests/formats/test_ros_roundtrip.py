"""ROS round trips: the corridor filters on a replayed bag (ROS 1 and ROS 2) equal the live
run bit for bit; the tracking bag gives the live views, controls, prior and the RBPF's run."""

import numpy as np
import pytest

from probrob.formats.ros_episodes import (CorridorBag, TrackingBag, export_corridor_bag,
                                          export_tracking_bag)


def _run(scenario, estimator, seed):
    """The runner's protocol, written out (not probrob.formats.ros_run's)."""
    obs, info = scenario.reset(seed=seed)
    estimator.reset(getattr(scenario, "prior", None), rng=0)
    rows = [(estimator.update(obs).estimate().state, info["truth"])]
    while len(rows) <= scenario.n_steps:
        c, o, i = scenario.step()
        rows.append((estimator.step(c, o).state, i["truth"]))
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


@pytest.mark.parametrize("ros", [1, 2])
def test_corridor_filters_on_a_bag_equal_the_live_run(tmp_path, ros):
    from probrob.experiments.scenarios import corridor_grid, corridor_kalman
    from probrob.sim.corridor import CorridorScenario

    bag = export_corridor_bag(tmp_path / ("c.bag" if ros == 1 else "c"), seed=5, n_steps=15,
                              ros=ros)
    replay = CorridorBag(bag)
    assert replay.n_steps == 15
    live = CorridorScenario("corridor", n_steps=15)
    try:
        for make in (corridor_grid, corridor_kalman):
            a, ta = _run(live, make(live), 5)
            b, tb = _run(replay, make(replay), 5)
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(ta, tb)
    finally:
        live.close()


def test_tracking_bag_replays_the_episode(tmp_path):
    from probrob.experiments.tracking import TrackingRBPF
    from probrob.sim.tracking import TrackingScenario
    from probrob.tracking import RotationGrid

    bag = export_tracking_bag(tmp_path / "t", seed=2, n_steps=2, object_name="duck", ros=2)
    replay = TrackingBag(bag)
    live = TrackingScenario("tracking_table", "duck", n_steps=2, grid=RotationGrid(30.0))
    try:
        obs, info = live.reset(seed=2)
        r_obs, r_info = replay.reset()
        assert replay.cameras == live.cameras
        np.testing.assert_allclose(replay.prior.means, live.prior.means, atol=1e-12)
        for a, b in zip(r_obs.views, obs.views):
            np.testing.assert_array_equal(a.image, b.image)
            np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
        np.testing.assert_allclose(r_info["truth"], info["truth"], atol=1e-12)
        codebook = live.codebook("pca")
        f = TrackingRBPF(*codebook, n_particles=10, crop_size_m=0.3)
        a, ta = _run(live, f, 2)
        b, tb = _run(replay, TrackingRBPF(*codebook, n_particles=10, crop_size_m=0.3), 2)
        np.testing.assert_allclose(b, a, atol=1e-12)       # poses through quaternions only
        np.testing.assert_allclose(tb, ta, atol=1e-12)
    finally:
        live.close()


def test_cli_ros(tmp_path):
    import json

    from click.testing import CliRunner

    from probrob.cli import main

    r = CliRunner().invoke(main, ["formats", "ros-export", "corridor", str(tmp_path / "c.bag"),
                                  "--ros", "1", "--n-steps", "10", "--seed", "1"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["formats", "ros-run", "corridor", str(tmp_path / "c.bag"),
                                  "--json", str(tmp_path / "r.json")])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["n_steps"] == 10 and len(doc["kalman"]["position_error_m"]) == 11
    bad = CliRunner().invoke(main, ["formats", "ros-run", "tracking", str(tmp_path / "c.bag")])
    assert bad.exit_code == 1 and "c.bag: /robot/image_raw: no such topic" in bad.output
