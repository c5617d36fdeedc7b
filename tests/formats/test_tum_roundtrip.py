"""TUM round trips: probrob's arm-cell and cooperative exports read back to the episode,
the SLAM front end on the exported sequence (ATE / RPE equal to evo's on the written files),
and the CLI."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.formats.tum import read_sequence, read_trajectory
from probrob.formats.tum_export import export_arm_sequence, export_cooperative_sequences
from probrob.formats.tum_run import run_sequence
from tests.formats.test_tum import _evo_errors


@pytest.fixture(scope="module")
def arm_sequence(tmp_path_factory):
    from probrob.sim.arm import ArmCellScenario

    out = export_arm_sequence(tmp_path_factory.mktemp("tum") / "arm", trajectory="move_rnd",
                              n_steps=20, stride=4, seed=3)
    scenario = ArmCellScenario("arm_cell", "move_rnd", 20, stride=4)
    frame, info = scenario.reset(seed=3)
    live = [(frame, info)] + [scenario.step()[1:] for _ in range(20)]
    scenario.close()
    return out, live


def test_arm_export_reads_back_as_the_episode(arm_sequence):
    out, live = arm_sequence
    seq = read_sequence(out)
    assert len(seq) == len(live) == 21
    np.testing.assert_allclose(seq.timestamps, [i["t"] for _, i in live], atol=1e-6)
    np.testing.assert_allclose(seq.groundtruth.poses, [i["T_base_camera"] for _, i in live],
                               atol=1e-12)
    np.testing.assert_array_equal(seq.K, live[0][0].K)
    rgbs, depths = seq.load()
    np.testing.assert_array_equal(rgbs[7], live[7][0].rgb)
    d, z = depths[7], live[7][0].depth
    ok = np.isfinite(d)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(d[ok], z[ok], atol=0.5 / 5000 + 1e-6)     # PNG rounding only


def test_slam_on_exported_sequence_matches_evo(arm_sequence, tmp_path):
    out, live = arm_sequence
    run = run_sequence(out, "slam", estimate_out=tmp_path / "est.txt")
    assert run.anchor == "board" and run.states.count("lost") == 0
    e = run.errors
    assert e.n_poses == 21 and e.ate_rmse_m < 0.005 and e.rpe_rmse_m < 0.005
    ate, rpe, n_ate, n_rpe = _evo_errors(out / "groundtruth.txt", tmp_path / "est.txt")
    assert (n_ate, n_rpe) == (e.n_poses, e.n_pairs)
    np.testing.assert_allclose([e.ate_rmse_m, e.rpe_rmse_m], [ate, rpe], rtol=1e-9)
    # the estimate file holds the poses as tracked
    np.testing.assert_allclose(read_trajectory(tmp_path / "est.txt").poses, run.estimate.poses,
                               atol=1e-15)


def test_first_frame_anchor_without_a_board(arm_sequence, tmp_path):
    """A sequence from elsewhere has no board: the first frame is the origin, ATE aligns."""
    out, _ = arm_sequence
    board = run_sequence(out, "vo")
    free = run_sequence(out, "vo", use_board=False)
    assert free.anchor == "first_frame"
    np.testing.assert_allclose(free.estimate.poses[0], np.eye(4))
    assert free.errors.ate_rmse_m < 0.01
    # relative motions do not depend on the anchor
    np.testing.assert_allclose(free.errors.rpe_rmse_m, board.errors.rpe_rmse_m, rtol=0.2)


def test_cooperative_export_one_sequence_per_robot(tmp_path):
    from probrob.sim.cooperative import CooperativeScenario

    folders = export_cooperative_sequences(tmp_path, worlds=["coop_room"], seed=1,
                                           n_snapshots=2, max_robots=2)
    assert [f.name for f in folders] == ["robot_0", "robot_1"]
    sc = CooperativeScenario(["coop_room"], n_snapshots=2, max_robots=2)
    obs, info = sc.reset(seed=1)
    _, obs1, info1 = sc.step()
    sc.close()
    seq = read_sequence(folders[1])
    assert len(seq) == 2
    np.testing.assert_allclose(seq.groundtruth.poses[1], info1["T_world_camera"][1], atol=1e-12)
    np.testing.assert_array_equal(seq.K, obs.K[1])
    rgbs, depths = seq.load()
    np.testing.assert_array_equal(rgbs[1], obs1.rgb[1])
    run = run_sequence(folders[0], "vo")               # two snapshots: no ATE, said why
    assert run.errors is None and "at least 3 poses" in run.summary()["note"]
    z = np.asarray(obs1.depth[1])
    np.testing.assert_array_equal(np.isnan(depths[1]), ~(z > 0) | (z > 65535 / 5000))
    ok = np.isfinite(depths[1])
    np.testing.assert_allclose(depths[1][ok], z[ok], atol=0.5 / 5000 + 1e-6)


def test_cli_tum_run(arm_sequence, tmp_path):
    from probrob.cli import main

    out, _ = arm_sequence
    res = CliRunner().invoke(main, ["formats", "tum-run", str(out), "--tracker", "vo",
                                    "--json", str(tmp_path / "r.json")])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["tracker"] == "vo" and doc["n_frames"] == 21 and doc["ate_rmse_m"] < 0.01
    bad = CliRunner().invoke(main, ["formats", "tum-run", str(tmp_path / "none")])
    assert bad.exit_code == 1 and "no such sequence folder" in bad.output
    assert len(bad.output.strip().splitlines()) == 1
