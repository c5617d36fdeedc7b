"""The value encoding (every node kind comes back equal, bit for bit) and the two commands."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse as sp
from click.testing import CliRunner

from probrob.cli import main
from probrob.corridor.models import CorridorMap
from probrob.experiments import compare, metrics_equal, read_json
from probrob.localization.states import Action, GridStateSpace
from probrob.recordings.codec import ArrayReader, ArrayWriter, NotRecordable, decode, encode


def _round_trip(value, tmp_path):
    store = ArrayWriter(tmp_path, "part")
    node = json.loads(json.dumps(encode(value, store), allow_nan=False))   # through JSON text
    store.write()
    return decode(node, ArrayReader(tmp_path, "part", required=False), "part.json")


def test_every_node_kind_comes_back_equal(tmp_path):
    depth64 = np.linspace(0.5, 2.0, 12, dtype=np.float32).astype(np.float64).reshape(3, 4)
    value = {"none": None, "flag": True, "n": 3, "x": 0.1 + 0.2, "nan": float("nan"),
             "inf": float("-inf"), "text": "é", "list": [1, (2, 3)], "f32": np.float32(1.1),
             "i64": np.int64(-4), "action": Action.TURN_LEFT,
             "map": CorridorMap(25.0, (2.5, 5.0), 0.9), "depth64": depth64,
             "noisy64": np.array([0.1, 0.2, 1 / 3]), "rgb": np.arange(48 * 3, dtype=np.uint8).reshape(4, 12, 3),
             "big_rgb": np.random.default_rng(0).integers(0, 256, (32, 40, 3), dtype=np.uint8),
             "gray": np.random.default_rng(1).integers(0, 256, (32, 40), dtype=np.uint8),
             "space": GridStateSpace(2, 3, blocked=[[False, True, False], [False, False, False]], cell_size=0.5),
             "T": sp.csr_matrix(np.array([[0.0, 1.0], [0.25, 0.75]]))}
    back = _round_trip(value, tmp_path)
    assert back["x"] == 0.1 + 0.2 and np.isnan(back["nan"]) and back["inf"] == float("-inf")
    assert back["list"] == [1, (2, 3)] and type(back["list"][1]) is tuple
    assert type(back["f32"]) is np.float32 and back["f32"] == np.float32(1.1)
    assert type(back["i64"]) is np.int64 and back["action"] is Action.TURN_LEFT
    assert back["map"] == value["map"] and back["text"] == "é" and back["none"] is None
    for key in ("depth64", "noisy64", "rgb", "big_rgb", "gray"):
        assert back[key].dtype == value[key].dtype
        np.testing.assert_array_equal(back[key], value[key])
    space = back["space"]
    assert (space.rows, space.cols, space.cell_size, space.n_states) == (2, 3, 0.5, 40)
    np.testing.assert_array_equal(space.blocked, value["space"].blocked)
    assert (back["T"] != value["T"]).nnz == 0 and back["T"].dtype == np.float64
    # float64 exactly representable in float32 is stored narrowed; others as they are
    with np.load(tmp_path / "part.npz") as npz:
        dtypes = sorted(str(npz[k].dtype) for k in npz.files)
    assert "float32" in dtypes and "float64" in dtypes
    assert len(list((tmp_path / "images").glob("*.png"))) == 2      # the two large 8-bit images


@dataclass
class Outsider:
    x: int = 1


def test_values_a_recording_cannot_hold_are_named(tmp_path):
    store = ArrayWriter(tmp_path, "part")
    with pytest.raises(NotRecordable, match=r"value\.obj: a .*Outsider \(a recording holds classes of probrob"):
        encode({"obj": Outsider()}, store)
    with pytest.raises(NotRecordable, match=r"value\[1\]: an array of dtype object"):
        encode([1, np.array([object()])], store)
    with pytest.raises(NotRecordable, match="string keys"):
        encode({1: 2}, store)


def test_a_simulator_object_is_refused(tmp_path):
    from probrob.sim.tracking.scenario import TrackingScenario

    fake = object.__new__(TrackingScenario)
    with pytest.raises(NotRecordable, match="need PyBullet"):
        encode(fake, ArrayWriter(tmp_path, "part"))


def _run(*args):
    result = CliRunner().invoke(main, list(args), catch_exceptions=False)
    return result.exit_code, result.output


@pytest.mark.sim
def test_record_then_compare_episodes_equals_the_live_run(tmp_path):
    rec = tmp_path / "rec"
    code, out = _run("record", "corridor", "--runs", "2", "--seed", "4", "--fast", "--out", str(rec))
    assert code == 0 and "recorded 2 episodes of corridor" in out
    code, out = _run("compare", "corridor", "--episodes", str(rec), "--no-figures",
                     "--out", str(tmp_path / "report"), "--json", str(tmp_path / "doc.json"))
    assert code == 0, out
    live = compare("corridor", runs=2, seed=4, fast=True)
    assert metrics_equal(read_json(tmp_path / "doc.json"), live)


@pytest.mark.sim
def test_record_refuses_a_full_folder_and_compare_what_the_recording_fixes(tmp_path):
    rec = tmp_path / "rec"
    assert _run("record", "corridor", "--runs", "1", "--fast", "--out", str(rec))[0] == 0
    code, out = _run("record", "corridor", "--runs", "1", "--fast", "--out", str(rec))
    assert code == 1 and "is not empty" in out
    assert _run("record", "corridor", "--runs", "1", "--fast", "--out", str(rec), "--overwrite")[0] == 0
    code, out = _run("compare", "corridor", "--episodes", str(rec), "--runs", "3", "--seed", "1",
                     "--no-figures", "--out", str(tmp_path / "r"))
    assert code == 1 and "the recording fixes --runs, --seed" in out
    assert not (tmp_path / "r").exists()
    code, out = _run("compare", "localization", "--episodes", str(rec), "--no-figures",
                     "--out", str(tmp_path / "r"))
    assert code == 1 and "the recording is of 'corridor', not 'localization'" in out


@pytest.mark.sim
def test_command_line_errors_are_one_line_and_leave_no_report(tmp_path):
    rec = tmp_path / "rec"
    assert _run("record", "corridor", "--runs", "1", "--fast", "--out", str(rec))[0] == 0
    (rec / "episode_000" / "truth.npz").unlink()
    code, out = _run("compare", "corridor", "--episodes", str(rec), "--no-figures",
                     "--out", str(tmp_path / "r"), "--json", str(tmp_path / "doc.json"))
    lines = out.strip().splitlines()
    assert code == 1 and len(lines) == 1 and lines[0].startswith("probrob: error: ")
    assert "truth.npz: missing file" in lines[0]
    assert not (tmp_path / "r").exists() and not (tmp_path / "doc.json").exists()
    code, out = _run("record", "recovery", "--fast", "--out", str(tmp_path / "x"))
    assert code == 1 and "closed-loop" in out and len(out.strip().splitlines()) == 1
    code, out = _run("compare", "corridor", "--episodes", str(tmp_path / "nowhere"), "--no-figures",
                     "--out", str(tmp_path / "r"))
    assert code == 1 and "no such recording folder" in out


class _Config:
    crop_size_m = 0.3
    camera = object()          # not recordable: a factory that reads it whole is refused


class _Live:
    """A scenario-like object: a dataclass model, a nested config, a method with arguments."""

    corridor_map = CorridorMap(25.0, (2.5, 5.0), 0.9)
    config = _Config()

    def codebook(self, kind, n_train=None):
        return {"kind": kind, "n_train": n_train, "codes": np.arange(6.0).reshape(2, 3)}


def test_the_recorder_keeps_what_a_factory_reads_and_the_replay_serves_only_that(tmp_path):
    from probrob.recordings import ModelRecorder, ReplayScenario
    from probrob.recordings.models import MissingModel, recorded_reads

    def factory(scenario):
        return (scenario.corridor_map.length, scenario.config.crop_size_m,
                scenario.codebook("pca", n_train=3)["codes"].sum())

    recorder = ModelRecorder(_Live())
    live = factory(recorder)
    reads = recorded_reads(recorder)
    assert set(reads["values"]) == {"corridor_map", "config.crop_size_m"}
    assert list(reads["calls"]) == ["codebook"]
    replay = ReplayScenario("toy", reads["values"], reads["calls"])
    assert factory(replay) == live
    assert not hasattr(replay, "odometry_noise")                  # hasattr sees False
    with pytest.raises(MissingModel, match=r"holds no scenario\.config\.camera"):
        replay.config.camera
    with pytest.raises(ValueError, match=r"scenario\.codebook for other arguments only"):
        replay.codebook("dae")
    with pytest.raises(AttributeError, match="not set"):
        recorder.corridor_map = None
    with pytest.raises(NotRecordable, match=r"scenario\.codebook\(\.\.\.\)"):
        ModelRecorder(type("L", (), {"codebook": lambda self: object()})()).codebook()


def test_a_recordings_scenario_offers_the_models_of_its_episode(tmp_path):
    from probrob.recordings import Recording, record

    record("corridor", tmp_path / "rec", runs=1, fast=True)
    scenario = Recording(tmp_path / "rec").scenario(0)
    assert scenario.corridor_map == CorridorMap(25.0, (2.5, 5.0, 10.5, 16.0, 18.5, 22.8), 0.9)
    assert scenario.odometry_noise.std_m == 0.02
