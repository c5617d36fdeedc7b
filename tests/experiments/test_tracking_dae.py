"""``probrob compare tracking`` with the de-noising auto-encoder estimators, the per-step
uncertainty and log-likelihood traces, and the "where single view does better" report."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.experiments import get_scenario
from probrob.experiments.episode import EpisodeResult
from probrob.experiments.tracking import (LOGLIK_FLOOR, single_view_better, tracking_metrics,
                                          tracking_table)


@pytest.fixture
def rng():
    return np.random.default_rng(404)


def test_dae_estimators_are_registered_pca_stays_default():
    spec = get_scenario("tracking")
    assert {"multi_view_dae", "single_view_dae"} <= set(spec.estimators)
    assert spec.default_estimators == ("multi_view", "single_view")


def _result(rng, n=5):
    truth = np.c_[rng.normal(scale=0.1, size=(n, 2)), rng.uniform(0.5, 1.5, (n, 1)),
                  rng.normal(scale=0.5, size=(n, 3))]
    # the estimator's state: pose, spreads, the two underflow counts, then the particle mean
    # and the upper triangle of its covariance (xx, xy, xz, yy, yz, zz)
    mean = truth[:, :3] + rng.normal(scale=0.005, size=(n, 3))
    cov = np.tile([1e-4, 0.0, 0.0, 1e-4, 0.0, 1e-4], (n, 1))
    states = np.c_[truth + rng.normal(scale=0.01, size=truth.shape),
                   rng.uniform(0.001, 0.05, n), rng.uniform(1, 90, n), np.zeros((n, 2)), mean, cov]
    log_probs = rng.normal(scale=20, size=n)
    return EpisodeResult("tracking", "multi_view", 0, truth, states, np.ones(n), log_probs,
                         np.full(n - 1, 0.01), (3, 4, 5))


def test_per_step_traces_of_uncertainty_and_loglik(rng):
    res = _result(rng)
    pts = rng.normal(scale=0.03, size=(30, 3))
    m = tracking_metrics(res, {"object_index": 2, "model_points": pts})
    for k in range(5):
        np.testing.assert_allclose(m[f"t_spread_mm_{k:02d}"], 1e3 * res.states[k, 6])
        np.testing.assert_allclose(m[f"r_spread_deg_{k:02d}"], res.states[k, 7])
        np.testing.assert_allclose(m[f"loglik_{k:02d}"], max(res.log_probs[k], LOGLIK_FLOOR))
    np.testing.assert_allclose(m["translation_spread_final_mm"], m["t_spread_mm_04"])
    np.testing.assert_allclose(m["orientation_loglik_mean"],
                               np.mean([m[f"loglik_{k:02d}"] for k in range(5)]))
    assert "t_spread_mm_05" not in m
    # the truth is 5 mm (per axis) from a mean with a 10 mm standard deviation per axis: inside
    # the 95 % ellipsoid in each step that counts
    assert m["coverage_inside"] == m["coverage_steps"]


def _doc(values: dict[str, list[float]], objects=(0, 1, 0)) -> dict:
    ests = {}
    for name, adds in values.items():
        ests[name] = {"metrics": {k: {"runs": list(map(float, v))} for k, v in {
            "object_index": objects, "adds_final_mm": adds, "translation_error_final_mm": adds,
            "orientation_error_final_deg": adds, "add_final_mm": adds,
            "orientation_loglik_final": adds, "translation_spread_final_mm": adds,
            "orientation_spread_final_deg": adds, "converge_steps": adds}.items()}}
    return {"estimators": ests, "scenario_info": {"objects": ["duck", "mug"]}}


def test_single_view_better_lists_the_runs(rng):
    doc = _doc({"multi_view": [5.0, 9.0, 3.0], "single_view": [6.0, 2.0, 1.0],
                "multi_view_dae": [4.0, 4.0, 4.0], "single_view_dae": [5.0, 5.0, 3.5]})
    assert single_view_better(doc) == [(1, "mug", 2.0, 9.0), (2, "duck", 1.0, 3.0)]
    assert single_view_better(doc, "multi_view_dae", "single_view_dae") == \
        [(2, "duck", 3.5, 4.0)]
    table = tracking_table(doc)     # a document without the coverage metrics: n/a
    assert "lower ADD-S in 2 of 3 runs: run 1 (mug" in table
    assert "multi_view n/a" in table
    assert "lower ADD-S in 1 of 3 runs (single_view_dae vs multi_view_dae): run 2 (duck" in table
    with pytest.raises(ValueError, match="no estimator 'single_view_dae'"):
        single_view_better(_doc({"multi_view": [1.0] * 3}), "multi_view", "single_view_dae")


@pytest.mark.sim
def test_cli_runs_the_dae_estimators_fast(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    result = CliRunner().invoke(main, ["compare", "tracking", "--fast", "--runs", "1",
                                       "-e", "multi_view_dae,single_view_dae", "--no-figures",
                                       "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "| all | multi_view_dae |" in result.output
    assert "(single_view_dae vs multi_view_dae)" in result.output
