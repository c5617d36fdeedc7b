"""``probrob compare recovery``: the document, the paired levels, the table, figures and CLI."""

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments import compare, get_scenario, metrics_equal, read_json
from probrob.experiments.recovery import (LEVELS, RecoveryOptions, fault_set_name, recovery_table, resolve_world,
                                          run_recovery_comparison)
from probrob.recovery.episodes import DEFAULT_FAULT_SETS, run_episode
from probrob.recovery.models import wedge
from probrob.core import Policy
from probrob.recovery import (RecoveryAction, RecoveryBelief, RecoveryEstimator, RecoveryOperator, Stop,
                              StopReason, SyntheticPerception, make_scene)
from probrob.recovery.planner import ErrorHandling
from probrob.recovery.recognition import build_view_model
from probrob.testing import CheckBeliefs, check_policy

SMALL = [(), ("reflection",), ("low light",)]


@pytest.fixture(scope="module")
def fast_doc(tmp_path_factory):
    """The fast comparison end to end through the CLI (every fault set, one episode each)."""
    out = tmp_path_factory.mktemp("recovery")
    res = CliRunner().invoke(main, ["compare", "recovery", "--fast", "--world", "synthetic", "--runs", "1", "--seed", "0", "--jobs", "2",
                                    "--out", str(out / "report"), "--json", str(out / "doc.json")])
    assert res.exit_code == 0, res.output
    return json.loads((out / "doc.json").read_text()), res.output, out / "report"


def test_fast_document_structure(fast_doc):
    doc, output, report = fast_doc
    assert doc["scenario"] == "recovery" and doc["world"] == "synthetic" and doc["fast"] is True
    assert doc["seed"] == 0 and doc["runs"] == 1 and doc["scene_seeds"] == [0]
    assert set(doc["versions"]) >= {"probrob", "numpy"}
    assert list(doc["estimators"]) == list(LEVELS)
    assert doc["fault_sets"] == [fault_set_name(fs) for fs in DEFAULT_FAULT_SETS]
    assert len(doc["episodes"]) == len(DEFAULT_FAULT_SETS)
    for name, entry in doc["estimators"].items():
        assert {"detection_rate", "false_alarm_rate", "success_rate", "recovery_rate", "n_recovery_actions",
                "n_camera_moves"} <= set(entry["metrics"])
        assert set(entry["per_fault"]) == set(doc["fault_sets"])
        assert entry["timing"]["step_ms_median"] > 0
        for m in entry["metrics"].values():
            assert set(m) == {"mean", "std", "median", "runs"}
            np.testing.assert_allclose(m["mean"], np.mean(m["runs"]))
    assert set(doc["targets"]) == {"detection_rate", "recovery_rate", "false_alarm_rate"}
    assert set(doc["calibration"]["hand_eye"]) == {"tsai", "park", "horaud", "andreff", "daniilidis"}
    assert doc["calibration"]["intrinsics"]["focal_error_px"]["mean"] < 2.0
    assert "recovery: 1 runs, seed 0, world synthetic" in output and "| reflection |" in output
    assert {p.name for p in report.iterdir()} >= {"results.json", "table.md", "recovery_success.png",
                                                    "recovery_actions.png", "recovery_pose_errors.png"}


def test_metrics_agree_with_the_episodes(fast_doc):
    """Independent computation: the summaries against the per-episode records."""
    doc = fast_doc[0]
    eps = doc["episodes"]
    for name in LEVELS:
        m = doc["estimators"][name]["metrics"]
        success = [e["levels"][name]["success"] for e in eps]
        np.testing.assert_allclose(m["success_rate"]["mean"], np.mean(success))
        faulty = [e["levels"][name]["detected"] for e in eps if e["faults"]]
        np.testing.assert_allclose(m["detection_rate"]["mean"], np.mean(faulty))
        np.testing.assert_allclose(m["n_camera_moves"]["mean"],
                                   np.mean([e["levels"][name]["n_camera_moves"] for e in eps]))
    none = doc["estimators"]["none"]["metrics"]
    assert none["detection_rate"]["mean"] == 0.0 and none["n_recovery_actions"]["mean"] == 0.0


def test_full_succeeds_at_least_as_often_as_none_on_the_same_episodes(fast_doc):
    doc = fast_doc[0]
    full = [e["levels"]["full"]["success"] for e in doc["episodes"]]
    none = [e["levels"]["none"]["success"] for e in doc["episodes"]]
    assert sum(full) >= sum(none)
    wrong = {n: doc["estimators"][n]["metrics"]["wrong_pose_rate"]["mean"] for n in ("none", "full")}
    assert wrong["full"] <= wrong["none"]           # error handling does not add silent wrong poses


def test_episode_matches_a_direct_run_of_the_pure_layer(fast_doc):
    """The document's episode = run_episode on the same scene seed (paired, reproducible)."""
    doc = fast_doc[0]
    ep = next(e for e in doc["episodes"] if e["fault_set"] == "reflection")
    rec = run_episode(build_view_model(wedge()), ep["faults"], ErrorHandling.FULL, seed=ep["scene_seed"])
    got = ep["levels"]["full"]
    assert got["success"] == rec.success and got["n_actions"] == rec.n_actions and got["stop"] == rec.stop
    np.testing.assert_allclose(got["adds_mm"], rec.adds_mm, rtol=1e-9)


def test_same_seed_same_document_any_jobs():
    spec = get_scenario("recovery")
    kw = dict(runs=2, seed=5, world="synthetic", options=spec.resolve_options(),
              profile=spec.resolve_profile("full"), fault_sets=SMALL, calibration=False,
              estimators={"none": LEVELS["none"], "full": LEVELS["full"]})
    a = run_recovery_comparison(spec, jobs=1, **kw)
    b = run_recovery_comparison(spec, jobs=2, **kw)
    assert metrics_equal(a, b) and list(a["estimators"]) == ["none", "full"]
    assert a["scene_seeds"] == [5, 6] and len(a["episodes"]) == 2 * len(SMALL)
    table = recovery_table(a)
    assert "| low light |" in table and "success full" in table and "targets (full)" in table


def test_level_selection_and_world_errors():
    with pytest.raises(ValueError, match="unknown estimator 'half'"):
        compare("recovery", ["half"], runs=1)
    with pytest.raises(ValueError, match="unknown workpiece 'teapot'"):
        compare("recovery", options={"workpiece": "teapot"})
    with pytest.raises(ValueError, match="--world synthetic --option workpiece=box"):
        compare("recovery", world="synthetic:box")
    with pytest.raises(FileNotFoundError, match="no such world file"):
        resolve_world("worlds/nowhere.toml")
    with pytest.raises(ValueError, match="option workpiece: applies to the 'synthetic' world only"):
        resolve_world("recovery_cell", RecoveryOptions("box"))
    assert resolve_world("synthetic", RecoveryOptions("box")) == {"kind": "synthetic", "workpiece": "box",
                                                                  "name": "synthetic"}


def test_cli_list_and_one_line_errors():
    runner = CliRunner()
    res = runner.invoke(main, ["list"])
    assert res.exit_code == 0 and "recovery:" in res.output and "none*, indicators*, full*" in res.output
    for args, text in ((["-e", "half"], "unknown estimator"), (["-o", "workpiece=teapot"], "unknown workpiece"),
                       (["--world", "synthetic:teapot"], "--world synthetic --option workpiece=teapot"),
                       (["--world", "worlds/nowhere.toml"], "no such world file"), (["--runs", "0"], "runs")):
        res = runner.invoke(main, ["compare", "recovery", *args])
        assert res.exit_code != 0 and text in res.output, res.output
        assert "Traceback" not in res.output


class MoveOnce(Policy):
    """A user's policy on the recovery estimator's belief: hand a reliable pose over, else
    move the camera to the next viewpoint once, else report."""

    action_type = (RecoveryAction, Stop)

    def __init__(self):
        pass

    def _propose(self, belief):
        if not isinstance(belief, RecoveryBelief) or belief.decision is None:
            raise ValueError("belief: expected a RecoveryBelief after an image")
        if belief.reliable:
            return Stop(StopReason.RELIABLE, "reliable")
        if belief.actions:
            return Stop(StopReason.REPORTED, "still not reliable after one move")
        fault = belief.faults[0]
        return RecoveryAction(RecoveryOperator.MOVE_CAMERA, fault, "viewpoint 1",
                              replace(belief.request, viewpoint=1), ("move",))


def test_a_policy_of_ones_own_runs_beside_the_levels():
    check_policy(MoveOnce(), CheckBeliefs([_first_belief()], bad_beliefs=[None]))
    spec = get_scenario("recovery")
    doc = run_recovery_comparison(spec, runs=1, seed=5, jobs=1, world="synthetic",
                                  options=spec.resolve_options(), profile=spec.resolve_profile(),
                                  fault_sets=[(), ("reflection",)], calibration=False,
                                  estimators={"full": LEVELS["full"], "move once": MoveOnce()})
    assert list(doc["estimators"]) == ["full", "move once"]
    eps = {e["fault_set"]: e["levels"]["move once"] for e in doc["episodes"]}
    assert eps["none"]["n_camera_moves"] == 0 and eps["none"]["stop"] == "reliable"
    assert eps["reflection"]["n_camera_moves"] == 1 and eps["reflection"]["n_images"] == 2
    assert eps["reflection"]["success"]                      # the move leaves the highlight behind
    with pytest.raises(ValueError, match="Policy"):
        run_recovery_comparison(spec, runs=1, seed=5, jobs=1, world="synthetic",
                                options=spec.resolve_options(), profile=spec.resolve_profile("fast"),
                                calibration=False, estimators={"full": ErrorHandling.FULL})


def _first_belief():
    vm = build_view_model(wedge())
    scene = make_scene(vm, ("reflection",), rng=5)
    est = RecoveryEstimator(vm).reset(rng=0)
    return est.update(SyntheticPerception(scene).capture(scene.initial_request())).belief_


POLICY_FILE = """
from dataclasses import replace

from probrob.core.policy import Policy
from probrob.recovery.planner import RecoveryAction, RecoveryOperator, StopReason
from probrob.recovery.policies import Stop


class MoveOnce(Policy):
    action_type = (RecoveryAction, Stop)

    def _propose(self, belief):
        if belief.reliable:
            return Stop(StopReason.RELIABLE, "reliable")
        if belief.actions:
            return Stop(StopReason.REPORTED, "still not reliable after one move")
        return RecoveryAction(RecoveryOperator.MOVE_CAMERA, belief.faults[0], "viewpoint 1",
                              replace(belief.request, viewpoint=1), ("move",))
"""


def test_a_policy_from_ones_own_file_on_the_command_line_and_from_compare(tmp_path):
    """``probrob compare recovery -e full,mine=FILE.py:MoveOnce``: the user's policy class runs
    beside a built-in level in one table, and ``compare()`` takes an instance the same way."""
    import subprocess
    import sys

    (tmp_path / "my_policy.py").write_text(POLICY_FILE, encoding="utf-8")
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, "-m", "probrob.cli", "compare", "recovery", "--fast",
                           "--runs", "1", "--no-figures", "--out", str(out), "--json",
                           str(tmp_path / "r.json"),
                           "-e", f"full,mine={tmp_path / 'my_policy.py'}:MoveOnce"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = read_json(tmp_path / "r.json")
    assert list(doc["estimators"]) == ["full", "mine"]
    assert "| mine |" in (out / "table.md").read_text()
    bad = subprocess.run([sys.executable, "-m", "probrob.cli", "compare", "recovery", "--fast",
                          "--runs", "1", "-e", f"x={tmp_path / 'my_policy.py'}:POLICY_NOT_THERE"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and len(bad.stderr.strip().splitlines()) == 1
    assert "Traceback" not in bad.stderr
    with pytest.raises(ValueError, match="Policy"):
        compare("recovery", {"x": 3}, runs=1, fast=True)
