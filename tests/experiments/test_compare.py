"""The comparison runner on a fake 1-D random walk (no pybullet)."""

import numpy as np
import pytest

from probrob.experiments import (EpisodeResult, compare, diff_results, estimator_seed, metrics_equal,
                                 scenario_seed)
from probrob.experiments.scenarios import position_metrics, steps_to_threshold
import walk_fakes
from walk_fakes import WALK, RandomWalkScenario, WalkKalman


@pytest.fixture(scope="module")
def doc():
    return compare(WALK, runs=3, seed=11)


def test_document_shape(doc):
    assert doc["scenario"] == "walk" and doc["runs"] == 3 and doc["seed"] == 11 and doc["n_steps"] == 25
    assert set(doc["versions"]) == {"probrob", "numpy", "scipy", "pybullet", "filterpy", "python"}
    assert list(doc["estimators"]) == ["kalman", "particle", "grid"]
    for entry in doc["estimators"].values():
        assert set(entry["timing"]) == {"step_ms_median", "step_ms_p90"}
        assert entry["timing"]["step_ms_p90"] >= entry["timing"]["step_ms_median"] > 0
        for m in entry["metrics"].values():
            assert len(m["runs"]) == 3
            np.testing.assert_allclose(m["mean"], np.mean(m["runs"]))
            np.testing.assert_allclose(m["median"], np.median(m["runs"]))
            np.testing.assert_allclose(m["std"], np.std(m["runs"], ddof=1))
    tr = doc["traces"]
    assert tr["steps"] == list(range(26))
    assert np.shape(tr["truth"]) == (3, 26, 1)
    assert np.shape(tr["error"]["grid"]) == (3, 26) and np.shape(tr["spread"]["particle"]) == (3, 26)
    assert np.shape(tr["estimate_run0"]["kalman"]) == (26, 1)
    assert tr["snapshot_steps"] == list(range(26))
    assert [s["kind"] for s in tr["snapshots"]["grid"][:1] + tr["snapshots"]["particle"][:1]
            + tr["snapshots"]["kalman"][:1]] == ["grid", "particle", "gaussian"]
    assert doc["scenario_info"] == {"x_range": [-4.0, 4.0]}


def test_runner_matches_a_hand_run_of_the_same_seeds(doc):
    """Independent computation: replay run 1 by hand from the documented seeds."""
    run_seed = np.random.SeedSequence(11).spawn(3)[1]
    assert doc["run_seeds"][1] == scenario_seed(run_seed)
    scen = RandomWalkScenario(25)
    z, info = scen.reset(seed=doc["run_seeds"][1])
    truth = [info["truth"][0]]
    est = WalkKalman().reset(rng=estimator_seed(run_seed, "kalman")).update(z)
    states = [est.estimate().state[0]]
    for _ in range(25):
        u, z, info = scen.step()
        truth.append(info["truth"][0])
        states.append(est.step(u, z).state[0])
    err = np.abs(np.array(states) - np.array(truth))
    m = doc["estimators"]["kalman"]["metrics"]
    np.testing.assert_allclose(m["final_position_error_m"]["runs"][1], err[-1], rtol=1e-12)
    np.testing.assert_allclose(m["rms_position_error_m"]["runs"][1], np.sqrt(np.mean(err ** 2)), rtol=1e-12)
    np.testing.assert_allclose(doc["traces"]["error"]["kalman"][1], err, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(np.ravel(doc["traces"]["truth"][1]), truth, rtol=1e-5)


def test_grid_and_kalman_agree_on_the_same_recorded_episode(doc):
    """A fine grid filter and the Kalman filter see the same episode, so they agree."""
    np.testing.assert_allclose(doc["traces"]["estimate_run0"]["grid"],
                               doc["traces"]["estimate_run0"]["kalman"], atol=2e-3)
    np.testing.assert_allclose(doc["estimators"]["grid"]["metrics"]["rms_position_error_m"]["runs"],
                               doc["estimators"]["kalman"]["metrics"]["rms_position_error_m"]["runs"],
                               atol=2e-3)


def test_same_seed_same_results_other_seed_other_results(doc):
    again = compare(WALK, runs=3, seed=11)
    assert metrics_equal(doc, again)
    assert not metrics_equal(doc, compare(WALK, runs=3, seed=12))


def test_estimator_results_do_not_depend_on_the_selection(doc):
    alone = compare(WALK, ["particle"], runs=3, seed=11)
    assert alone["estimators"]["particle"]["metrics"] == doc["estimators"]["particle"]["metrics"]
    swapped = compare(WALK, ["grid", "particle"], runs=3, seed=11)
    assert swapped["estimators"]["particle"]["metrics"] == doc["estimators"]["particle"]["metrics"]
    assert swapped["traces"]["truth"] == doc["traces"]["truth"]


def test_jobs_do_not_change_results(doc):
    parallel = compare(WALK, runs=3, seed=11, jobs=2)
    assert metrics_equal(doc, parallel), diff_results(doc, parallel)[:5]


def test_dask_cluster_gives_the_serial_results(doc):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        before = cluster.scheduler.transition_counter
        on_dask = compare(WALK, runs=3, seed=11, dask_scheduler=cluster.scheduler_address)
        assert cluster.scheduler.transition_counter > before   # the runs went through the scheduler
    assert metrics_equal(doc, on_dask), diff_results(doc, on_dask)[:5]


class _Spy:
    """Wraps an estimator and records what it is given."""

    log = []
    angular_dims = ()        # the Estimator contract's angle components (none)

    def __init__(self, inner):
        self.inner = inner

    def reset(self, prior=None, *, rng=None):
        self.inner.reset(prior, rng=rng)
        return self

    def update(self, z):
        _Spy.log.append(("update", z))
        self.inner.update(z)
        return self

    def estimate(self):
        return self.inner.estimate()

    def step(self, u, z):
        _Spy.log.append(("step", u, z))
        return self.inner.step(u, z)


def test_estimators_get_the_recorded_controls_and_observations_only():
    _Spy.log = []
    closed = []

    class Closing(RandomWalkScenario):
        def close(self):
            closed.append(True)

    spec = walk_fakes.ScenarioSpec(**{**WALK.__dict__, "make_scenario": lambda world, options, profile: Closing(5)})
    compare(spec, {"spy": lambda s: _Spy(WalkKalman())}, runs=1, seed=3)
    scen = RandomWalkScenario(5)
    z0, _ = scen.reset(seed=scenario_seed(np.random.SeedSequence(3).spawn(1)[0]))
    expected = [("update", z0)] + [("step", *scen.step()[:2]) for _ in range(5)]
    assert _Spy.log == expected
    assert closed == [True]


def test_bad_arguments_raise_value_error():
    for kwargs in ({"runs": 0}, {"seed": -1}, {"jobs": 0}, {"estimators": ["nope"]}, {"max_frames": 0}):
        with pytest.raises(ValueError):
            compare(WALK, **kwargs)
    with pytest.raises(ValueError, match="unknown scenario"):
        compare("no-such-scenario")


def test_steps_to_threshold():
    assert steps_to_threshold(np.array([1.0, 0.2, 0.1]), 0.5) == 1
    assert steps_to_threshold(np.array([0.1, 0.9, 0.1, 0.1]), 0.5) == 2
    assert steps_to_threshold(np.array([0.1, 0.1]), 0.5) == 0
    assert steps_to_threshold(np.array([0.1, 0.9]), 0.5) == 1      # never: n_steps
    assert steps_to_threshold(np.array([0.1, np.nan, 0.1]), 0.5) == 2


def test_position_metrics_by_hand():
    truth = np.zeros((5, 1))
    states = np.array([[2.0], [1.0], [0.4], [0.6], [0.3]])
    ep = EpisodeResult("s", "e", 0, truth, states, spreads=np.full(5, 0.5),
                       log_probs=np.array([-1.0, -2.0, -3.0, -4.0, -5.0]), step_seconds=np.zeros(4))
    m = position_metrics(ep)
    assert m["final_position_error_m"] == pytest.approx(0.3)
    assert m["rms_position_error_m"] == pytest.approx(np.sqrt(np.mean([4, 1, 0.16, 0.36, 0.09])))
    assert m["rms_position_error_last_half_m"] == pytest.approx(np.sqrt(np.mean([0.16, 0.36, 0.09])))
    assert m["localized"] == 1.0 and m["steps_to_localize"] == 4.0
    assert m["mean_log_prob_truth"] == -3.0 and m["mean_spread_m"] == 0.5


def test_worker_errors_keep_their_type():
    from probrob.core.errors import WorldError

    def broken(world, options, profile):
        raise WorldError("world: broken.toml is malformed")

    spec = walk_fakes.ScenarioSpec(**{**WALK.__dict__, "make_scenario": broken})
    for jobs in (1, 2):
        with pytest.raises(WorldError, match="broken.toml"):
            compare(spec, runs=2, jobs=jobs)


def test_a_scenario_without_the_declared_attributes_is_a_clear_error():
    class NoWorldPath(RandomWalkScenario):
        def __getattribute__(self, name):
            if name == "world_path":
                raise AttributeError(name)
            return super().__getattribute__(name)

    spec = walk_fakes.ScenarioSpec(**{**WALK.__dict__,
                                      "make_scenario": lambda world, options, profile: NoWorldPath(3)})
    with pytest.raises(ValueError, match="returned a NoWorldPath without world_path"):
        compare(spec, runs=1)


def test_begin_run_gets_each_run_index_before_its_episode():
    seen = []

    class Numbered(RandomWalkScenario):
        def reset(self, seed=None):
            seen.append(("reset", getattr(self, "run", None)))
            return super().reset(seed)

    def begin(scenario, run):
        scenario.run = run
        seen.append(("begin", run))

    spec = walk_fakes.ScenarioSpec(**{**WALK.__dict__, "begin_run": begin,
                                      "make_scenario": lambda world, options, profile: Numbered(3)})
    doc = compare(spec, {"kf": lambda s: WalkKalman()}, runs=3, seed=5)
    assert seen == [("begin", 0), ("reset", 0), ("begin", 1), ("reset", 1), ("begin", 2), ("reset", 2)]
    plain = compare(walk_fakes.ScenarioSpec(**{**spec.__dict__, "begin_run": None}),
                    {"kf": lambda s: WalkKalman()}, runs=3, seed=5)
    for key, m in plain["estimators"]["kf"]["metrics"].items():          # the seeds are unchanged
        np.testing.assert_array_equal(doc["estimators"]["kf"]["metrics"][key]["runs"], m["runs"])
