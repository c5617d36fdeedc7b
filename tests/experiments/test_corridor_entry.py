"""The registered corridor entry: its estimator factories and metrics on corridor episodes."""

import numpy as np
import pytest

from probrob.experiments import compare, get_scenario, metrics_equal
from probrob.experiments.registry import ScenarioSpec

corridor = pytest.importorskip("probrob.corridor")
synthetic = pytest.importorskip("probrob.corridor.synthetic")

METRICS = ["final_position_error_m", "rms_position_error_m", "rms_position_error_last_half_m",
           "localized", "mean_log_prob_truth", "steps_to_localize", "mean_spread_m"]


class SyntheticCorridor:
    """Episodes drawn from the filters' own models (no rendering), stepped like a Scenario."""

    name = "corridor"

    def __init__(self, n_steps=40):
        self.n_steps = n_steps
        self.corridor_map = corridor.CorridorMap(12.0, (1.5, 4.0, 4.9, 9.0), 0.9)
        self.odometry_noise = corridor.OdometryNoise(0.03, 0.05)
        self.detector_model = corridor.DetectorModel(0.9, 0.05, 0.04, 1.2)
        self.world_path = None

    def reset(self, seed=None):
        self._ep = synthetic.simulate_episode(self.corridor_map, self.odometry_noise, self.detector_model,
                                              n_steps=self.n_steps, rng=seed)
        self._t = 0
        return self._ep.observations[0], {"truth": self._ep.truths[:1]}

    def step(self):
        self._t += 1
        t = self._t
        return self._ep.controls[t - 1], self._ep.observations[t], {"truth": self._ep.truths[t:t + 1]}

    def close(self):
        pass


@pytest.fixture(scope="module")
def spec():
    return ScenarioSpec(**{**get_scenario("corridor").__dict__,
                           "make_scenario": _synthetic})


def _synthetic(world, options, profile):
    """20 steps in the corridor's fast profile, 40 in its full one (the world's 60)."""
    return SyntheticCorridor(40 if profile.n_steps is None else 20)


def test_corridor_factories_and_metrics_on_synthetic_episodes(spec):
    doc = compare(spec, runs=4, seed=0)
    assert list(doc["estimators"]) == ["grid", "particle", "kalman"]
    for name, entry in doc["estimators"].items():
        assert list(entry["metrics"]) == METRICS
        m = entry["metrics"]
        assert set(m["localized"]["runs"]) <= {0.0, 1.0}
        assert 0 <= m["steps_to_localize"]["mean"] <= 40
        assert m["final_position_error_m"]["mean"] >= 0 and m["mean_spread_m"]["mean"] > 0
    # the grid filter is exact up to its resolution on model-consistent data: it localizes
    assert doc["estimators"]["grid"]["metrics"]["localized"]["mean"] == 1.0
    assert doc["scenario_info"]["door_centers"] == [1.5, 4.0, 4.9, 9.0]
    kinds = {n: doc["traces"]["snapshots"][n][0]["kind"] for n in doc["estimators"]}
    assert kinds == {"grid": "grid", "particle": "particle", "kalman": "gaussian"}
    # localized is 1 exactly when the final error is below 0.5 m
    g = doc["estimators"]["particle"]["metrics"]
    np.testing.assert_array_equal(g["localized"]["runs"],
                                  (np.asarray(g["final_position_error_m"]["runs"]) < 0.5).astype(float))


def test_corridor_estimators_are_reproducible(spec):
    a = compare(spec, ["particle"], runs=2, seed=9, fast=True)
    b = compare(spec, ["particle", "grid"], runs=2, seed=9, fast=True)
    assert a["estimators"]["particle"]["metrics"] == b["estimators"]["particle"]["metrics"]
    assert metrics_equal(a, compare(spec, ["particle"], runs=2, seed=9, fast=True))


def test_corridor_pybullet_scenario_end_to_end():
    sim = pytest.importorskip("probrob.sim.corridor")
    if not hasattr(sim.CorridorScenario, "reset"):
        pytest.skip("probrob.sim.corridor.CorridorScenario is not written yet")
    doc = compare("corridor", ["grid", "kalman"], runs=1, seed=0, fast=True)
    assert doc["n_steps"] == 30 and doc["world"].endswith("corridor.toml")
    assert np.shape(doc["traces"]["error"]["grid"]) == (1, 31)


def test_belief_figure_shades_the_doors(spec):
    from probrob.viz import belief_snapshots

    doc = compare(spec, ["grid"], runs=1, seed=1, fast=True, max_frames=4)
    fig = belief_snapshots(doc, n_panels=2)
    spans = fig.axes[0].patches            # the grid belief is a line: only the door spans are patches
    assert len(spans) == len(doc["scenario_info"]["door_centers"])
    assert fig.axes[0].get_xlim() == (0.0, 12.0)
