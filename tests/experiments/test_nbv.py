"""``probrob compare recovery_nbv``: the document, the strategies' relations (the planner's
choice has the largest expected reduction, shared "before"), the CLI reproducing run 0
from the same seed, the table and the figures."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments import compare
from probrob.experiments.nbv import RECOVERY_NBV, STRATEGIES, nbv_table
from probrob.experiments.runner import CUSTOM_DOC_KEYS
from probrob.experiments.tables import results_table

pytest.importorskip("pybullet", reason="recovery_nbv renders its views: needs probrob[sim]")
from probrob.sim.tracking.nbv import CLOSER_MOVE, FIXED_MOVE  # noqa: E402


@pytest.fixture(scope="module")
def doc():
    # one object twice: its PCA encoder is fitted once per process (the expensive part)
    return compare("recovery_nbv", runs=2, seed=0, fast=True, options={"objects": ("duck", "duck")})


def _runs(doc, est, key):
    return np.asarray(doc["estimators"][est]["metrics"][key]["runs"])


def test_document_has_the_comparison_keys_and_every_strategy(doc):
    assert all(k in doc for k in CUSTOM_DOC_KEYS)
    assert doc["scenario"] == "recovery_nbv" and doc["runs"] == 2 and doc["fast"] is True
    assert doc["profile"] == "fast" and doc["options"] == {"objects": ["duck", "duck"]}
    assert list(doc["estimators"]) == list(STRATEGIES)
    assert doc["scenario_info"]["run_objects"] == ["duck", "duck"]
    for est in STRATEGIES:
        m = doc["estimators"][est]["metrics"]
        for key in ("entropy_before_nats", "entropy_after_nats", "expected_reduction_nats",
                    "realised_reduction_nats", "translation_error_after_mm",
                    "orientation_error_after_deg", "true_bin_in_top_l"):
            assert set(m[key]) >= {"mean", "std", "median", "runs"} and len(m[key]["runs"]) == 2
        assert "step_ms_median" in doc["estimators"][est]["timing"]
    json.dumps(doc)


def test_strategies_share_the_belief_before_and_nbv_expects_the_most(doc):
    for key in ("entropy_before_nats", "translation_error_before_mm", "object_index"):
        for est in STRATEGIES[1:]:
            np.testing.assert_array_equal(_runs(doc, est, key), _runs(doc, "nbv", key))
    for est in STRATEGIES:
        np.testing.assert_allclose(_runs(doc, est, "realised_reduction_nats"),
                                   _runs(doc, est, "entropy_before_nats")
                                   - _runs(doc, est, "entropy_after_nats"), atol=1e-9)
        np.testing.assert_allclose(_runs(doc, est, "entropy_after_nats"),
                                   _runs(doc, est, "orientation_entropy_after_nats")
                                   + _runs(doc, est, "translation_entropy_after_nats"), atol=1e-9)
    best = _runs(doc, "nbv", "expected_reduction_nats")
    for est in STRATEGIES[1:]:
        assert np.all(best >= _runs(doc, est, "expected_reduction_nats") - 1e-12)
        np.testing.assert_allclose(_runs(doc, est, "entropy_before_nats")
                                   - _runs(doc, est, "expected_orientation_entropy_after_nats")
                                   - _runs(doc, est, "expected_translation_entropy_after_nats"),
                                   _runs(doc, est, "expected_reduction_nats"), atol=1e-9)
    np.testing.assert_array_equal(_runs(doc, "none", "move_index"), 0)
    assert np.all(_runs(doc, "random", "move_index") >= 1)
    for est, move in (("fixed", FIXED_MOVE), ("closer", CLOSER_MOVE)):
        for key, value in move.items():
            np.testing.assert_array_equal(_runs(doc, est, f"move_{key}"), value)
    assert set(_runs(doc, "nbv", "true_bin_in_top_l")) <= {0.0, 1.0}


def test_table_and_figures_come_from_the_document(doc, tmp_path):
    from probrob.viz.nbv import entropy_figure, nbv_figures

    table = results_table(doc)
    assert table == nbv_table(doc)
    assert "| all | nbv | 2 |" in table and "| duck | fixed | 2 |" in table
    written = nbv_figures(doc, tmp_path)
    assert [p.name for p in written] == ["nbv_table.md", "nbv_entropy.png", "nbv_pose_error.png"]
    assert all(p.stat().st_size > 1000 for p in written[1:])
    with pytest.raises(ValueError, match="recovery_nbv"):
        entropy_figure({"estimators": {"kf": {"metrics": {"x": {}}}}})


def test_cli_reproduces_run_zero_and_rejects_unknown_strategies(doc, tmp_path):
    runner = CliRunner()
    out = tmp_path / "one.json"
    res = runner.invoke(main, ["compare", "recovery_nbv", "--fast", "-n", "1", "-e", "nbv,none",
                               "--no-figures", "--out", str(tmp_path / "r"), "--json", str(out)])
    assert res.exit_code == 0, res.output
    one = json.loads(out.read_text())
    assert list(one["estimators"]) == ["nbv", "none"]
    for est in ("nbv", "none"):
        for key, s in one["estimators"][est]["metrics"].items():
            np.testing.assert_allclose(s["runs"][0], _runs(doc, est, key)[0], rtol=1e-12,
                                       err_msg=f"{est} {key}")
    bad = runner.invoke(main, ["compare", "recovery_nbv", "--fast", "-e", "random_walk"])
    assert bad.exit_code != 0 and "random_walk" in bad.output


def test_a_worker_process_gives_the_same_run(doc):
    """joblib's workers have fewer BLAS threads; the episode pins BLAS to one thread, so the
    PCA fit and everything after it do not depend on ``jobs``."""
    other = compare("recovery_nbv", runs=1, seed=0, fast=True, jobs=2,
                    options={"objects": "duck,duck"})
    for est in STRATEGIES:
        for key, s in other["estimators"][est]["metrics"].items():
            assert s["runs"][0] == _runs(doc, est, key)[0], (est, key)


def test_spec_runs_only_through_its_hook():
    with pytest.raises(ValueError, match="run hook"):
        RECOVERY_NBV.make_scenario(None, RECOVERY_NBV.resolve_options(),
                                   RECOVERY_NBV.resolve_profile("fast"))
