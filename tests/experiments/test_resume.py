"""Nothing lost: runs saved as they finish, ``--resume`` after a kill, and files never half-written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments import compare, diff_results, metrics_equal, read_json
from probrob.experiments.checkpoint import RunStore, decode, encode, roundtrip
from probrob.experiments.outputs import atomic_path, write_text_atomic

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["corridor", "--fast", "--runs", "12", "--seed", "5", "--no-figures"]


@pytest.fixture(scope="module")
def uninterrupted():
    return compare("corridor", runs=12, seed=5, fast=True)


def _one_line(result) -> str:
    assert result.exit_code == 1, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("probrob: error: "), result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def _killed_mid_way(out: Path, jobs: int, at_least: int = 3) -> dict[str, int]:
    """Run the CLI comparison, SIGKILL its whole process group once ``at_least`` runs are
    saved (nothing gets to clean up); the saved runs' file names and inode/mtime."""
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    popen = subprocess.Popen([sys.executable, "-m", "probrob", "compare", *ARGS, "--out", str(out),
                              "--jobs", str(jobs)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             env=env, start_new_session=True)
    deadline = time.monotonic() + 120
    try:
        while len(list((out / "runs").glob("run-*.json"))) < at_least:
            assert popen.poll() is None, popen.stderr.read()
            assert time.monotonic() < deadline, "no runs saved in 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(popen.pid, signal.SIGKILL)
        popen.wait()
        popen.stderr.close()
    return {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("run-*.json")}


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_killed_comparison_resumes_to_the_uninterrupted_results(tmp_path, uninterrupted, jobs):
    out = tmp_path / "report"
    saved = _killed_mid_way(out, jobs)
    assert 3 <= len(saved) < 12 and not (out / "results.json").exists()
    result = CliRunner().invoke(main, ["compare", *ARGS, "--out", str(out), "--resume"])
    assert result.exit_code == 0, result.output
    doc = read_json(out / "results.json")
    doc.pop("scene", None)                  # the command adds the world's scene for report.html
    assert metrics_equal(doc, uninterrupted), diff_results(doc, uninterrupted)[:5]
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("run-*.json")}
    assert len(after) == 12
    assert all(after[name] == mtime for name, mtime in saved.items())   # finished runs were not re-run
    assert not list((out / "runs").glob(".*"))                          # a cut-short write is cleared


def test_resume_refuses_another_comparison_naming_what_differs(tmp_path):
    out = tmp_path / "report"
    assert CliRunner().invoke(main, ["compare", "corridor", "--fast", "-n", "2", "--no-figures",
                                     "--out", str(out)]).exit_code == 0
    line = _one_line(CliRunner().invoke(main, ["compare", "corridor", "--fast", "-n", "2", "--seed", "1",
                                               "--no-figures", "--out", str(out), "--resume"]))
    assert "another comparison" in line and "seed 0 there, 1 here" in line
    line = _one_line(CliRunner().invoke(main, ["compare", "corridor", "-n", "3", "-e", "grid", "--no-figures",
                                               "--out", str(out), "--resume"]))
    assert all(k in line for k in ("runs 2 there, 3 here", "estimators", "profile"))
    line = _one_line(CliRunner().invoke(main, ["compare", "corridor", "--fast", "-n", "2", "--resume"]))
    assert "--resume" in line and "--out" in line


def test_a_damaged_run_file_is_an_error_naming_it(tmp_path, uninterrupted):
    """The writer renames only complete files, so a damaged one was changed afterwards: an
    error naming it (delete it to run it again), never a silently different document."""
    runs = tmp_path / "runs"
    compare("corridor", runs=12, seed=5, fast=True, runs_dir=runs)
    target = runs / "run-0003.json"
    text = target.read_text()
    target.write_text(text[: len(text) // 2])                        # truncated
    with pytest.raises(ValueError, match=r"run-0003\.json is not a complete run record.*delete it"):
        compare("corridor", runs=12, seed=5, fast=True, runs_dir=runs, resume=True)
    os.replace(runs / "run-0004.json", target)                      # another run under its name
    with pytest.raises(ValueError, match=r"run-0003\.json holds .*run_episode #4, expected .*#3"):
        compare("corridor", runs=12, seed=5, fast=True, runs_dir=runs, resume=True)
    target.unlink()                                                  # deleted: it runs again
    (runs / ".run-0004.json.x1.tmp.json").write_text("{")           # a write cut short by a kill
    doc = compare("corridor", runs=12, seed=5, fast=True, runs_dir=runs, resume=True)
    assert metrics_equal(doc, uninterrupted), diff_results(doc, uninterrupted)[:5]
    assert not list(runs.glob(".*"))


def test_resume_without_a_runs_folder_is_refused_before_any_run():
    with pytest.raises(ValueError, match="resume: expected True with a runs_dir"):
        compare("corridor", runs=200, fast=True, resume=True)


def test_a_fresh_comparison_clears_the_runs_of_the_last_one(tmp_path):
    runs = tmp_path / "runs"
    compare("corridor", runs=3, seed=0, fast=True, runs_dir=runs)
    doc = compare("corridor", runs=2, seed=1, fast=True, runs_dir=runs)      # no resume
    assert sorted(p.name for p in runs.iterdir()) == ["comparison.json", "run-0000.json", "run-0001.json"]
    assert json.loads((runs / "comparison.json").read_text())["seed"] == 1
    assert metrics_equal(doc, compare("corridor", runs=2, seed=1, fast=True))


def _recorded_cases():
    """tests/test_recorded_metrics.py, loaded by path (the tests folder is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("recorded_metrics", ROOT / "tests" / "test_recorded_metrics.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


RECORDED = _recorded_cases()
#: Cases run by default: the per-step runner and both custom ``run`` hooks (recovery's scenes
#: and calibrations, recovery_nbv's episodes), which send their own tasks to the executor.
QUICK_CASES = ("corridor_fast", "recovery_fast", "recovery_nbv_fast")


@pytest.mark.parametrize("case", [c if c in QUICK_CASES else pytest.param(c, marks=pytest.mark.slow)
                                  for c in sorted(RECORDED.CASES)])
def test_saved_and_resumed_runs_give_the_recorded_metrics(tmp_path, case):
    """Runs saved to disk and read back, and a comparison resumed from half of them, give
    the recorded results of tests/test_recorded_metrics.py bit for bit."""
    if (why := RECORDED.library_change()) is not None:
        pytest.skip(why)
    recorded = json.loads((RECORDED.BASELINE / f"{case}.json").read_text(encoding="utf-8"))
    scenario, kwargs = RECORDED.CASES[case]
    runs = tmp_path / "runs"
    saved = RECORDED.stripped(compare(scenario, **kwargs, runs_dir=runs))
    assert metrics_equal(saved, recorded), diff_results(saved, recorded)[:5]
    files = sorted(runs.glob("run-*.json"))
    for p in files[::2]:
        p.unlink()                                                   # as if killed before these
    resumed = RECORDED.stripped(compare(scenario, **kwargs, runs_dir=runs, resume=True))
    assert metrics_equal(resumed, recorded), diff_results(resumed, recorded)[:5]
    assert len(list(runs.glob("run-*.json"))) == len(files)


# -- the codec ---------------------------------------------------------------------------
def test_the_run_codec_keeps_types_dtypes_and_non_finite_values():
    record = {"a": np.array([[1.5, np.nan], [np.inf, -np.inf]]), "f32": np.float32([0.1, 1e-30]),
              "i": np.arange(3, dtype=np.int16), "b": np.array([True, False]), "s": np.array(["ab", "c"]),
              "empty": np.zeros((0, 3)), "zero_d": np.array(2.5), "scalar": np.float64(np.nan),
              "int_scalar": np.int64(7), "t": (1, 2.0, "x"), "l": [None, True, 3, float("inf")],
              "odd_keys": {1: "one", "__probrob__": "tag-like"}, "nested": [{"x": (np.float32(1.5),)}]}
    back = roundtrip(record)
    assert back.keys() == record.keys()
    for key, value in record.items():
        got = back[key]
        assert type(got) is type(value), key
        if isinstance(value, (np.ndarray, np.generic)):
            assert got.dtype == value.dtype and np.shape(got) == np.shape(value), key
            np.testing.assert_array_equal(got, value)
    assert back["t"] == (1, 2.0, "x") and back["odd_keys"] == {1: "one", "__probrob__": "tag-like"}
    assert back["l"][:3] == [None, True, 3] and back["l"][3] == float("inf")
    assert type(back["nested"][0]["x"][0]) is np.float32
    assert json.dumps(encode(record), allow_nan=False)              # strict JSON (no NaN literal)
    x = 0.1 + 0.2
    assert decode(json.loads(json.dumps(encode(x)))) == x             # floats exact


@pytest.mark.parametrize("bad", [np.array([object()]), {"x": object()}, np.array([1j])])
def test_the_run_codec_refuses_what_it_cannot_save_exactly(bad):
    with pytest.raises(ValueError, match="run record: cannot save"):
        encode(bad)


def test_a_store_refuses_a_changed_comparison_key_by_key(tmp_path):
    RunStore(tmp_path, {"scenario": "a", "seed": 1, "runs": 4})
    with pytest.raises(ValueError, match=r"\(seed 1 there, 2 here; runs 4 there, 5 here\)"):
        RunStore(tmp_path, {"scenario": "a", "seed": 2, "runs": 5}, resume=True)
    RunStore(tmp_path, {"scenario": "a", "seed": 1, "runs": 4}, resume=True)   # the same: fine


# -- atomic files ------------------------------------------------------------------------
def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "results.json"
    write_text_atomic(target, "old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            assert tmp.parent == target.parent and tmp.suffix == ".json" and tmp != target
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]


def test_report_files_are_written_through_temporary_files(tmp_path, monkeypatch):
    """Every file of a report is renamed into place complete (os.replace), none written in place."""
    import probrob.experiments.outputs as outputs
    from probrob.viz import write_report

    replaced = []
    real = os.replace

    def recording_replace(src, dst):
        replaced.append((Path(src).name, Path(dst).name))
        real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", recording_replace)
    doc = compare("corridor", runs=1, seed=0, fast=True)
    written = write_report(doc, tmp_path / "rep")
    names = {Path(p).name for p in written.values()}
    assert names >= {"results.json", "table.md", "error_over_time.png", "belief_snapshots.png", "belief.gif"}
    assert {dst for _, dst in replaced} == names
    assert all(src.startswith(f".{dst}.") for src, dst in replaced)
    assert (tmp_path / "rep" / "belief.gif").read_bytes()[:6] == b"GIF89a"
    assert (tmp_path / "rep" / "error_over_time.png").read_bytes()[:4] == b"\x89PNG"
