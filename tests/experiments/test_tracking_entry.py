"""``probrob compare tracking``: the registration, the metrics, the table and the figures,
and the TrackingRBPF adapter (prior restricted to its cameras, the same code path)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.experiments import compare, get_scenario, list_scenarios
from probrob.experiments.tracking import (TrackingRBPF, add_metrics, pose_errors,
                                          tracking_table)
from probrob.tracking import PCAEncoder, RotationGrid, TranslationPrior, build_codebook
from probrob.tracking import synthetic


@pytest.fixture
def rng():
    return np.random.default_rng(2022)


@pytest.fixture(scope="module")
def doc():
    return compare("tracking", runs=2, seed=0, fast=True)


def test_registered_with_both_estimators():
    spec = get_scenario("tracking")
    assert spec in list_scenarios()
    assert spec.default_estimators == ("multi_view", "single_view")


def test_document_metrics_traces_and_table(doc):
    n = doc["n_steps"]
    for est in ("multi_view", "single_view"):
        m = doc["estimators"][est]["metrics"]
        for key in ("translation_error_final_mm", "orientation_error_final_deg", "add_final_mm",
                    "adds_final_mm", "orientation_loglik_final", "converge_steps",
                    "translation_spread_final_mm", "orientation_spread_final_deg",
                    f"t_err_mm_{n:02d}", f"r_err_deg_{n:02d}"):
            assert len(m[key]["runs"]) == 2, key
        # the final trace entry is the final metric; ADD-S never exceeds ADD
        np.testing.assert_allclose(m[f"t_err_mm_{n:02d}"]["runs"],
                                   m["translation_error_final_mm"]["runs"])
        assert all(s <= a + 1e-9 for s, a in zip(m["adds_final_mm"]["runs"],
                                                 m["add_final_mm"]["runs"]))
        assert all(0 <= c <= n for c in m["converge_steps"]["runs"])
    # the object of a run comes from its seed; both estimators saw the same episode
    assert (doc["estimators"]["multi_view"]["metrics"]["object_index"]["runs"]
            == doc["estimators"]["single_view"]["metrics"]["object_index"]["runs"])
    json.dumps(doc, allow_nan=True)
    table = tracking_table(doc)
    assert table.count("| all | ") == 2 and "Single view ends with the lower ADD-S" in table


def test_figures_are_drawn_from_the_document(doc, tmp_path):
    from probrob.viz.tracking import tracking_figures

    doc = json.loads(json.dumps(doc))
    paths = tracking_figures(doc, tmp_path)
    assert [p.name for p in paths] == ["tracking_table.md", "tracking_errors.png",
                                       "tracking_add.png", "tracking_uncertainty.png"]
    assert all(p.stat().st_size > 1000 for p in paths[1:])
    assert "| duck |" in paths[0].read_text() or "| cube |" in paths[0].read_text()


def test_add_and_adds_against_loops(rng):
    pts = rng.normal(size=(40, 3)) * 0.05
    truth = np.r_[rng.normal(size=3), rng.normal(scale=0.8, size=3)]
    state = truth + np.r_[rng.normal(scale=0.01, size=3), rng.normal(scale=0.1, size=3)]
    Re = Rotation.from_rotvec(state[3:]).as_matrix()
    Rt = Rotation.from_rotvec(truth[3:]).as_matrix()
    add = np.mean([np.linalg.norm(Re @ x + state[:3] - Rt @ x - truth[:3]) for x in pts])
    adds = np.mean([min(np.linalg.norm(Re @ x + state[:3] - Rt @ y - truth[:3]) for y in pts)
                    for x in pts])
    np.testing.assert_allclose(add_metrics(state, truth, pts), (1e3 * add, 1e3 * adds), rtol=1e-9)
    # a cube's vertices turned by a quarter turn: ADD large, ADD-S zero
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.05
    turned = np.r_[0, 0, 0.5, 0, 0, np.pi / 2]
    add, adds = add_metrics(turned, np.r_[0, 0, 0.5, 0, 0, 0], cube)
    assert add > 50 and adds < 1e-9


def test_pose_errors_against_matrices(rng):
    s = np.c_[rng.normal(size=(5, 3)), rng.normal(size=(5, 3))]
    t = np.c_[rng.normal(size=(5, 3)), rng.normal(size=(5, 3))]
    trans, rot = pose_errors(s, t)
    for k in range(5):
        R = (Rotation.from_rotvec(t[k, 3:]).as_matrix().T
             @ Rotation.from_rotvec(s[k, 3:]).as_matrix())
        ang = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        np.testing.assert_allclose(rot[k], ang, atol=1e-6)
        np.testing.assert_allclose(trans[k], 1e3 * np.linalg.norm(s[k, :3] - t[k, :3]))


def test_translation_coverage_against_a_loop(rng):
    from probrob.experiments.tracking import CHI2_3_95, pooled_coverage, translation_mahalanobis2

    n = 6
    states, truth, expected = np.zeros((n, 19)), np.zeros((n, 6)), []
    for k in range(n):
        A = rng.normal(size=(3, 3)) * 0.01
        cov = A @ A.T + 1e-5 * np.eye(3)
        mean, t = rng.normal(size=3), rng.normal(size=3)
        t = mean + (0.3 + k) * np.linalg.cholesky(cov) @ rng.normal(size=3)
        states[k, 10:13], states[k, 13:19], truth[k, :3] = mean, cov[np.triu_indices(3)], t
        expected.append((t - mean) @ np.linalg.inv(cov) @ (t - mean))
    np.testing.assert_allclose(translation_mahalanobis2(states, truth), expected, rtol=1e-6)
    assert CHI2_3_95 == pytest.approx(7.8147, abs=1e-4)
    doc = {"scenario_info": {"objects": ["duck", "cube"]}, "estimators": {"mv": {"metrics": {
        "object_index": {"runs": [0, 1, 1]}, "coverage_inside": {"runs": [9, 1, 0]},
        "coverage_steps": {"runs": [10, 4, 0]}}}}}
    assert pooled_coverage(doc, "mv") == pytest.approx(10 / 14)       # pooled, not averaged
    assert pooled_coverage(doc, "mv", ["cube"]) == pytest.approx(1 / 4)


@pytest.fixture(scope="module")
def synthetic_setup():
    grid = RotationGrid(30.0)
    obj = synthetic.molecule()
    crops = synthetic.codebook_crops(obj, grid, (24, 24))
    enc = PCAEncoder(16).fit(crops, rng=0)
    book = build_codebook(crops, grid, enc, "molecule")
    seq = synthetic.approach_sequence(obj, 4, rng=1)
    t0 = seq.truths[0][:3, 3]
    prior = TranslationPrior.from_detections([t0 + 0.01, t0 - 0.01], [0.03, 0.03],
                                             ("robot", "external_1"))
    return book, enc, seq, prior


def test_single_view_is_the_multi_view_filter_on_the_robot_view(synthetic_setup):
    book, enc, seq, prior = synthetic_setup
    single = TrackingRBPF(book, enc, cameras=("robot",), n_particles=20)
    single.reset(prior, rng=5)
    assert set(single.belief_.origin_names) == {"robot"}          # prior restricted
    robot_prior = TranslationPrior(prior.means[:1], prior.covs[:1], None, ("robot",))
    multi = TrackingRBPF(book, enc, cameras=None, n_particles=20).reset(robot_prior, rng=5)
    single.update(seq.observations[0])
    multi.update(seq.observations[0].views[0])
    for c, o in zip(seq.controls[1:], seq.observations[1:]):
        a = single.step(c, o)
        b = multi.step(c, o.views[:1])
        np.testing.assert_allclose(a.state, b.state)
    assert a.state.shape == (19,) and np.isfinite(a.log_prob(np.r_[seq.truths[-1][:3, 3],
                                                                     0.1, 0.2, 0.3]))


@pytest.mark.sim
def test_cli_prints_the_table(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    result = CliRunner().invoke(main, ["compare", "tracking", "--fast", "--runs", "1",
                                       "--no-figures", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "| all | multi_view |" in result.output and "| all | single_view |" in result.output
    assert (tmp_path / "results.json").is_file()


def test_tempered_sigma_raises_the_fused_likelihood_to_alpha():
    from probrob.experiments.tracking import LIKELIHOOD_SIGMA, tempered_sigma

    s = np.array([0.7, 0.9, 1.0])
    log_l = lambda sigma: -(s - 1.0) ** 2 / (2 * sigma ** 2)
    np.testing.assert_allclose(log_l(tempered_sigma(1 / 3)), log_l(LIKELIHOOD_SIGMA) / 3)
    assert tempered_sigma(1.0) == LIKELIHOOD_SIGMA
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match="alpha"):
            tempered_sigma(bad)
