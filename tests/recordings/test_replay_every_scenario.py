"""Every recordable scenario, recorded in fast mode, replays to the committed baseline metrics.

For each fast case of ``tests/test_recorded_metrics.py`` (the results of ``compare`` at
fixed seeds, bit for bit) the scenario is recorded with the same runs and seed, and the
recording is scored in a child process where pybullet and ``probrob.sim`` cannot be
imported. The replayed document must equal the baseline, so the recording holds every
input of every estimator exactly and the replay needs no simulator. ``recovery_nbv`` is
recorded with the view of every candidate move (its strategies decide once per run); the
other closed-loop scenario, ``recovery``, is refused by both commands.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from probrob.experiments import diff_results, metrics_equal
from probrob.experiments.registry import get_scenario, list_scenarios
from probrob.experiments.results import to_jsonable
from probrob.recordings import compare_recorded, record

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("recorded_metrics", HERE.parent / "test_recorded_metrics.py")
recorded_metrics = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(recorded_metrics)

#: recovery_nbv decides once per run among a few candidate moves: recorded with every view
RECORDABLE = sorted(s.name for s in list_scenarios() if (s.run is None or s.name == "recovery_nbv")
                    and s.name in {sc for sc, kw in recorded_metrics.CASES.values() if kw.get("fast")})
CLOSED_LOOP = sorted(s.name for s in list_scenarios() if s.run is not None and s.name not in RECORDABLE)


def _case(scenario: str) -> tuple[str, dict]:
    return next((case, kw) for case, (sc, kw) in recorded_metrics.CASES.items()
                if sc == scenario and kw.get("fast"))


def test_every_built_in_scenario_is_covered():
    built_in = {s.name for s in list_scenarios()}
    assert set(RECORDABLE) | set(CLOSED_LOOP) == built_in
    assert len(RECORDABLE) >= 12 and CLOSED_LOOP == ["recovery"]


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """Record every open-loop scenario, replay all of them in one simulator-free process."""
    root = tmp_path_factory.mktemp("recordings")
    folders = {}
    for scenario in RECORDABLE:
        _, kw = _case(scenario)
        folders[scenario] = root / scenario
        record(scenario, folders[scenario], runs=kw["runs"], seed=kw["seed"], fast=True)
    out = root / "replayed.json"
    subprocess.run([sys.executable, str(HERE / "replay_without_sim.py"), str(out),
                    *(f"{s}={f}" for s, f in folders.items())], check=True, timeout=900)
    return folders, json.loads(out.read_text(encoding="utf-8"))


def test_the_replay_imports_no_simulator(replayed):
    assert replayed[1]["__modules__"] == []


@pytest.mark.parametrize("scenario", RECORDABLE)
def test_replayed_metrics_equal_the_live_baseline(replayed, scenario):
    case, _ = _case(scenario)
    baseline = json.loads((recorded_metrics.BASELINE / f"{case}.json").read_text(encoding="utf-8"))
    now = json.loads(json.dumps(recorded_metrics.stripped(replayed[1][scenario]), allow_nan=False))
    assert metrics_equal(now, baseline), f"{scenario}: differs at {diff_results(now, baseline)[:12]}"


def test_other_estimators_replay_when_they_read_what_was_recorded(replayed):
    """slam_ik_board_offset reads the same models as slam_ik: it runs on the default recording;
    a replay of the same estimators twice gives the same document."""
    folders, _ = replayed
    doc = compare_recorded("arm", folders["arm"], ["slam_ik", "slam_ik_board_offset"])
    again = compare_recorded("arm", folders["arm"], ["slam_ik"])
    assert doc["estimators"]["slam_ik"]["metrics"] == again["estimators"]["slam_ik"]["metrics"]
    assert doc["estimators"]["slam_ik_board_offset"]["metrics"] != doc["estimators"]["slam_ik"]["metrics"]


def test_an_estimator_whose_models_were_not_recorded_is_one_line(replayed):
    folders, _ = replayed
    with pytest.raises(ValueError, match=r"holds scenario\.codebook for other arguments only"):
        compare_recorded("tracking", folders["tracking"], ["multi_view_dae"])


def test_a_next_best_view_strategy_subset_replays(replayed):
    """Two of the five strategies, replayed: the same metrics as in the full replay."""
    folders, docs = replayed
    doc = to_jsonable(compare_recorded("recovery_nbv", folders["recovery_nbv"], ["random", "nbv"]))
    assert list(doc["estimators"]) == ["random", "nbv"]
    for name in ("random", "nbv"):
        assert doc["estimators"][name]["metrics"] == docs["recovery_nbv"]["estimators"][name]["metrics"]
    with pytest.raises(ValueError, match="unknown estimator 'greedy'"):
        compare_recorded("recovery_nbv", folders["recovery_nbv"], ["greedy"])


@pytest.mark.parametrize("scenario", CLOSED_LOOP)
def test_closed_loop_scenarios_are_refused(tmp_path, scenario):
    with pytest.raises(ValueError, match=f"scenario '{scenario}' is closed-loop"):
        record(scenario, tmp_path / "rec", runs=1, fast=True)
    with pytest.raises(ValueError, match="closed-loop"):
        compare_recorded(get_scenario(scenario), tmp_path / "rec")
