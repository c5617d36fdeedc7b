"""``probrob compare cooperative``: the registration, the metrics and the figures (the
conformance of CooperativeLocalizer: test_cooperative_conformance.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from probrob.cooperative.estimator import team_state_layout
from probrob.core.se3 import invert, pose_to_vector, vector_to_pose
from probrob.experiments import compare, get_scenario, list_scenarios
from probrob.experiments.cooperative import paper_table, team_errors


@pytest.fixture
def rng():
    return np.random.default_rng(20151)


@pytest.fixture(scope="module")
def doc():
    """One fast run on two data sets (room: r2 has no overlap; lab: all connected)."""
    return compare("cooperative", runs=1, seed=3, fast=True,
                   options={"datasets": ("coop_room", "coop_lab")})


def test_registered_with_the_four_methods():
    spec = get_scenario("cooperative")
    assert spec in list_scenarios()
    assert set(spec.default_estimators) == {"bidirectional_icp", "forward_icp",
                                            "point_to_point_icp", "ransac_only"}


def test_table_columns_per_data_set(doc):
    m = doc["estimators"]["bidirectional_icp"]["metrics"]
    for d in ("room", "lab"):
        for col in ("range_max_m", "range_mean_m", "location_error_mm",
                    "orientation_error_deg", "relative_error_pct", "robots_localized",
                    "robots_total"):
            assert f"{d}_{col}" in m
    assert m["room_robots_total"]["mean"] == 3 and m["room_robots_localized"]["mean"] == 2
    assert m["lab_robots_localized"]["mean"] == 3
    # the sensing range comes from the observations: the same for every method
    r = doc["estimators"]["ransac_only"]["metrics"]
    assert r["lab_range_mean_m"]["mean"] == m["lab_range_mean_m"]["mean"]
    assert 2.0 < m["lab_range_mean_m"]["mean"] < 4.0


def test_bidirectional_beats_ransac_only(doc):
    bi = doc["estimators"]["bidirectional_icp"]["metrics"]
    ra = doc["estimators"]["ransac_only"]["metrics"]
    for d in ("room", "lab"):
        assert bi[f"{d}_location_error_mm"]["mean"] < 0.5 * ra[f"{d}_location_error_mm"]["mean"]
        assert bi[f"{d}_orientation_error_deg"]["mean"] < ra[f"{d}_orientation_error_deg"]["mean"]
        assert bi[f"{d}_location_error_mm"]["mean"] < 10.0


def test_document_is_json_and_paper_table_has_every_row(doc, tmp_path):
    json.dumps(doc, allow_nan=True)
    table = paper_table(doc)
    assert table.count("| room | ") == 4 and table.count("| lab | ") == 4
    assert "| 2 / 3 |" in table and "64.7" in table


def test_figures_are_drawn_from_the_document(doc, tmp_path):
    from probrob.viz.cooperative import cooperative_figures

    doc = json.loads(json.dumps(doc))                     # as read back from results.json
    paths = cooperative_figures(doc, tmp_path)
    assert [p.name for p in paths] == ["paper_table.md", "cooperative_errors.png",
                                       "cooperative_poses.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


@pytest.mark.sim
def test_cli_prints_the_table_of_one_data_set(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    result = CliRunner().invoke(main, ["compare", "cooperative", "--fast", "--runs", "1",
                                       "--world", "coop_room", "--no-figures",
                                       "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("| room |")]
    assert sorted(r.split("|")[2].strip() for r in rows) == sorted(
        ["bidirectional_icp", "forward_icp", "point_to_point_icp", "ransac_only"])
    assert not any(line.startswith("| lab |") for line in result.output.splitlines())
    assert (tmp_path / "results.json").is_file()
    bad = CliRunner().invoke(main, ["compare", "cooperative", "--world", "corridor", "--fast"])
    assert bad.exit_code == 1 and "cooperative" in bad.output
    listed = CliRunner().invoke(main, ["compare", "cooperative", "--world", "coop_room,coop_lab"])
    assert listed.exit_code == 1 and len(listed.output.strip().splitlines()) == 1
    assert "--option datasets=coop_room,coop_lab" in listed.output
    both = CliRunner().invoke(main, ["compare", "cooperative", "--world", "coop_room", "--fast",
                                     "-o", "datasets=coop_lab", "--no-figures", "--out", str(tmp_path)])
    assert both.exit_code == 1 and "datasets" in both.output and "Traceback" not in both.output


def test_the_option_names_the_five_data_sets_of_the_simulation():
    from probrob.experiments.cooperative import DATASETS, CooperativeOptions
    from probrob.sim.cooperative import DEFAULT_DATASETS

    assert CooperativeOptions().datasets == DATASETS == DEFAULT_DATASETS
    with pytest.raises(ValueError, match="datasets: expected at least one"):
        get_scenario("cooperative").resolve_options({"datasets": ""})


def test_team_errors_against_matrix_computation(rng):
    n = 4
    layout = team_state_layout(n)
    truth, state = np.zeros(7 * (n - 1)), np.zeros(7 * (n - 1))
    T_true, T_est = [], []
    for i in range(n - 1):
        v = np.r_[rng.normal(size=3), rng.normal(scale=0.5, size=3)]
        T = vector_to_pose(v)
        E = vector_to_pose(np.r_[rng.normal(scale=0.01, size=3), rng.normal(scale=0.02, size=3)])
        T_true.append(T)
        T_est.append(T @ E)
        truth[6 * i:6 * i + 6] = v
        state[6 * i:6 * i + 6] = pose_to_vector(T @ E)
    state[layout["localized"]] = [1.0, 0.0, 1.0]
    e = team_errors(state, truth, n)
    np.testing.assert_array_equal(e["robots"], [1, 3])
    for k, i in enumerate((0, 2)):
        loc = np.linalg.norm(T_est[i][:3, 3] - T_true[i][:3, 3])
        R = T_true[i][:3, :3].T @ T_est[i][:3, :3]
        ang = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        np.testing.assert_allclose(e["location_mm"][k], 1e3 * loc, rtol=1e-9)
        np.testing.assert_allclose(e["orientation_deg"][k], ang, atol=1e-6)
        np.testing.assert_allclose(e["relative_pct"][k],
                                   100 * loc / np.linalg.norm(T_true[i][:3, 3]), rtol=1e-9)
    assert team_errors(state, truth, 2)["robots"].tolist() == [1]   # robots 2, 3 absent
