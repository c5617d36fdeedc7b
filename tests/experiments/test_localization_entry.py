"""The registered localization entries: announced start, metrics, determinism and figures (--fast)."""

from collections.abc import Mapping

import numpy as np
import pytest

pytest.importorskip("pybullet")

from probrob.experiments import compare, get_scenario, read_json, scenario_seed  # noqa: E402
from probrob.experiments.registry import ScenarioSpec  # noqa: E402
from probrob.localization import GridStateSpace, StaticNeighbourhoodLocalizer, episode_scores  # noqa: E402
from probrob.localization.states import nearest_states  # noqa: E402

ESTIMATORS = ["nearest", "static", "growing", "pseudo_mdp", "pomdp", "pomdp_2cam",
              "pomdp_softmax", "pomdp_2cam_softmax"]
METRICS = ["bad_estimation_rate", "bad_position_rate", "bad_estimations", "recalibrations",
           "efficiency", "teleports", "mean_position_error_m"]


@pytest.fixture
def rng():
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def doc():
    return compare("localization", runs=2, seed=0, fast=True)


# -- nearest_states -----------------------------------------------------------------------
def test_nearest_states_matches_the_per_pose_loop_and_skips_blocked_cells(rng):
    space = GridStateSpace(4, 5, blocked=[(1, 1), (2, 3)])
    poses = np.column_stack([rng.uniform(-0.5, 5.5, 400), rng.uniform(-0.5, 4.5, 400),
                             rng.uniform(-7, 7, 400)])
    got = nearest_states(space, poses)
    free_centres = space.centers[::8, :2]
    for pose, s in zip(poses, got):
        row = int(np.clip(np.floor(pose[1]), 0, 3))
        col = int(np.clip(np.floor(pose[0]), 0, 4))
        h = int(np.round(pose[2] / (np.pi / 4))) % 8
        if space.blocked[row, col]:                    # the free cell with the nearest centre
            cell = int(np.argmin(np.linalg.norm(free_centres - pose[:2], axis=1)))
            assert s == cell * 8 + h
        else:
            assert s == space.nearest_state(pose)
    np.testing.assert_array_equal(nearest_states(space, space.centers), np.arange(space.n_states))
    with pytest.raises(ValueError, match="poses"):
        nearest_states(space, np.zeros((3, 2)))


def test_cell_grid_follows_the_state_numbering():
    from probrob.viz.localization import cell_grid

    space = GridStateSpace(3, 4, blocked=[(0, 2), (2, 0)])
    map_info = {"rows": 3, "cols": 4, "blocked": [[0, 2], [2, 0]]}
    grid = cell_grid(map_info, np.arange(space.n_states // 8, dtype=float).tolist())
    np.testing.assert_array_equal(grid[space.rows_of, space.cols_of], np.arange(space.n_states) // 8)
    assert np.isnan(grid[0, 2]) and np.isnan(grid[2, 0])


# -- the entry ------------------------------------------------------------------------------
def test_fast_entry_runs_every_method_with_the_paper_metrics(doc):
    assert list(doc["estimators"]) == ESTIMATORS
    assert doc["n_steps"] == 20 and doc["runs"] == 2
    for entry in doc["estimators"].values():
        m = entry["metrics"]
        assert list(m) == METRICS
        assert all(0 <= v <= 1 for v in m["bad_estimation_rate"]["runs"])
        assert all(p <= b for p, b in zip(m["bad_position_rate"]["runs"], m["bad_estimation_rate"]["runs"]))
        assert all(r <= b for r, b in zip(m["recalibrations"]["runs"], m["bad_estimations"]["runs"]))
    info = doc["scenario_info"]
    assert info["n_states"] == 144 and info["light"] == "training" and info["kidnap_at"] is None
    assert 0 < info["recognition_rate_changed"] < info["recognition_rate_training"] <= 1
    assert info["map"]["rows"] == 3 and info["map"]["cols"] == 6 and info["map"]["footprints"]
    assert info["growing_threshold"] > 0 and info["softmax_tau"] > 0
    snaps = doc["traces"]["snapshots"]["pomdp"]
    assert len(snaps) == 21
    for s in snaps:                                    # belief summed over headings, 18 cells
        assert len(s["cell_mass"]) == 18
        np.testing.assert_allclose(sum(s["cell_mass"]), 1.0, atol=1e-4)


def test_same_seed_same_metrics_whatever_the_subset_and_jobs(doc):
    again = compare("localization", ["pomdp_2cam", "nearest"], runs=2, seed=0, fast=True, jobs=2)
    for name in ("pomdp_2cam", "nearest"):
        assert again["estimators"][name]["metrics"] == doc["estimators"][name]["metrics"]
    assert again["traces"]["truth"] == doc["traces"]["truth"]


def test_metrics_agree_with_episode_scores_computed_by_hand(doc):
    from probrob.experiments.localization import LOCALIZATION_PROFILES, make_localization, make_pomdp_2cam
    from probrob.experiments.options import NoOptions

    run_seed = np.random.SeedSequence(0).spawn(2)[0]
    scenario = make_localization(None, NoOptions(), LOCALIZATION_PROFILES["fast"])
    try:
        obs, info = scenario.reset(seed=scenario_seed(run_seed))
        assert scenario.announced_start == info["state_index"]
        est = make_pomdp_2cam(scenario).reset(scenario.announced_start)
        est.update(obs)
        truth, estimated = [info["state_index"]], [est.estimate().info["state_index"]]
        xy_err = [np.hypot(*(est.estimate().state[:2] - info["truth"][:2]))]
        for _ in range(scenario.n_steps):
            control, obs, info = scenario.step()
            e = est.step(control, obs)
            truth.append(info["state_index"])
            estimated.append(e.info["state_index"])
            xy_err.append(np.hypot(*(e.state[:2] - info["truth"][:2])))
    finally:
        scenario.close()
    s = episode_scores(scenario.state_space, np.array(estimated), np.array(truth))
    m = {k: v["runs"][0] for k, v in doc["estimators"]["pomdp_2cam"]["metrics"].items()}
    np.testing.assert_allclose([m["bad_estimation_rate"], m["bad_position_rate"], m["recalibrations"],
                                m["teleports"], m["mean_position_error_m"]],
                               [s.bad_estimation_rate, s.bad_position_rate, s.recalibrations,
                                s.teleports, np.mean(xy_err)], rtol=1e-12)
    assert m["bad_estimations"] == np.sum(np.array(estimated) != np.array(truth))


# -- the announced start never comes from info ------------------------------------------------
class TruthOnly(dict):
    """An info dict whose every key but "truth" raises when read (and lies if listed)."""

    def __getitem__(self, key):
        if key != "truth":
            raise AssertionError(f"the runner read info[{key!r}]")
        return dict.__getitem__(self, key)

    def get(self, key, default=None):
        raise AssertionError("the runner read info.get")

    def items(self):
        raise AssertionError("the runner read info.items")

    def values(self):
        raise AssertionError("the runner read info.values")


def _poisoned_scenario(world, options, profile):
    from probrob.sim.localization import LocalizationScenario

    class Poisoned(LocalizationScenario):
        def reset(self, seed=None):
            obs, info = super().reset(seed)
            return obs, TruthOnly(info, state_index=-999)

        def step(self):
            control, obs, info = super().step()
            return control, obs, TruthOnly(info, state_index=-999)

    return Poisoned("pca_room", n_steps=profile.n_steps)


PRIORS_SEEN = []


def _spy_static(scenario):
    from probrob.experiments.localization import localization_models

    class Spy(StaticNeighbourhoodLocalizer):
        def reset(self, prior=None, *, rng=None):
            PRIORS_SEEN.append(prior)
            return super().reset(prior, rng=rng)

    m = localization_models(scenario)
    return Spy(m.state_space, m.space_model)


def test_the_announced_start_reaches_every_estimator_without_info(doc):
    base = get_scenario("localization")
    spec = ScenarioSpec(**{**base.__dict__, "make_scenario": _poisoned_scenario})
    PRIORS_SEEN.clear()
    out = compare(spec, {"static": _spy_static, "pomdp": base.estimators["pomdp"]}, runs=2, seed=0,
                  fast=True)
    truth0 = np.array([run[0] for run in out["traces"]["truth"]])
    assert PRIORS_SEEN == nearest_states(GridStateSpace(3, 6), truth0).tolist()
    for name in ("static", "pomdp"):
        assert out["estimators"][name]["metrics"] == doc["estimators"][name]["metrics"]
    assert isinstance(TruthOnly(truth=1), Mapping)


def test_global_variant_starts_uniform_and_kidnap_variant_reports_the_recovery():
    PRIORS_SEEN.clear()
    glob = get_scenario("localization-global")
    compare(glob, {"static": _spy_static}, runs=1, seed=0, fast=True)
    assert PRIORS_SEEN == [None]
    kid = compare("localization-kidnap", ["pomdp_2cam", "static"], runs=1, seed=0, fast=True)
    assert kid["scenario_info"]["kidnap_at"] == 10
    for entry in kid["estimators"].values():
        steps = entry["metrics"]["steps_to_relocalize"]["runs"][0]
        relocalized = entry["metrics"]["relocalized"]["runs"][0]
        assert relocalized in (0.0, 1.0) and 0 <= steps <= 11
        assert relocalized == 1.0 or steps == 11      # censored at the steps left


# -- the report -----------------------------------------------------------------------------
def test_cli_compare_writes_the_localization_figures(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    out = tmp_path / "loc"
    result = CliRunner().invoke(main, ["compare", "localization", "--fast", "--runs", "1",
                                       "-e", "nearest,pomdp", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("results.json", "table.md", "localization_bad_estimations.png",
                 "localization_recalibrations.png", "localization_belief_map.gif"):
        assert (out / name).stat().st_size > 0, name
    doc = read_json(out / "results.json")
    assert list(doc["estimators"]) == ["nearest", "pomdp"]
    from PIL import Image

    with Image.open(out / "localization_belief_map.gif") as gif:
        assert gif.n_frames == 21
    assert "| method | bad estimation rate |" in result.output        # localization_table


def test_localization_table_is_the_docs_layout():
    from probrob.experiments.localization import localization_table

    runs = lambda *v: {"runs": list(v)}
    doc = {"scenario_info": {"world_name": "pca_hall", "recognition_rate_training": 0.389,
                             "recognition_rate_changed": 0.125},
           "estimators": {"pomdp": {"metrics": {
               "bad_estimation_rate": runs(0.1, 0.3), "bad_position_rate": runs(0.0, 0.0),
               "recalibrations": runs(1.0, 3.0), "bad_estimations": runs(2.0, 6.0),
               "teleports": runs(0.0, 0.0), "mean_position_error_m": runs(0.2, 0.4),
               "relocalized": runs(1.0, 0.0), "steps_to_relocalize": runs(2.0, None)}}}}
    lines = localization_table(doc).splitlines()
    assert lines[0].startswith("| method | bad estimation rate |") and "steps to relocalize" in lines[0]
    assert lines[2] == "| pomdp | 0.200 ± 0.14 | 0 | 2.00 ± 1.4 | 0.50 | 0 | 0.300 ± 0.14 | 1 of 2 | 2.00 ± 0.0 |"
    assert "38.9 %" in lines[-1] and "12.5 %" in lines[-1]
    del doc["estimators"]["pomdp"]["metrics"]["steps_to_relocalize"]
    assert "relocalized" not in localization_table(doc).splitlines()[0]
