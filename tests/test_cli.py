"""The probrob command, through click's CliRunner and one real subprocess."""

import json
import os
import subprocess
import sys
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package
    import tomli as tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.core.errors import WorldError
from probrob.experiments import ScenarioSpec, register_scenario, unregister_scenario

sys.path.insert(0, str(Path(__file__).parent / "experiments"))
import walk_fakes  # noqa: E402


def _make_walk_or_read_world(world, options, profile):
    if world is not None:
        try:
            tomllib.loads(Path(world).read_text())
        except tomllib.TOMLDecodeError as exc:
            raise WorldError(f"world: {world} is not valid TOML ({exc})\nsecond line") from None
    return walk_fakes.make_walk(world, options, profile)


@pytest.fixture
def walk_registered():
    spec = ScenarioSpec(**{**walk_fakes.WALK.__dict__, "name": "walk-cli",
                           "make_scenario": _make_walk_or_read_world})
    register_scenario(spec, replace=True)
    yield spec
    unregister_scenario("walk-cli")


@pytest.fixture
def runner():
    return CliRunner()


def _one_line_error(result):
    assert result.exit_code == 1, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("probrob: error: "), result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def test_list_shows_scenarios_and_estimators(runner):
    result = runner.invoke(main, ["list"])
    assert result.exit_code == 0
    assert "corridor:" in result.stdout and "grid*" in result.stdout and "kalman*" in result.stdout
    assert "benchmarks: core" in result.stdout


def test_unknown_scenario_and_estimator_are_one_line_errors(runner, walk_registered):
    assert "unknown scenario 'nope'" in _one_line_error(runner.invoke(main, ["compare", "nope"]))
    line = _one_line_error(runner.invoke(main, ["compare", "walk-cli", "-e", "kalman,foo"]))
    assert "unknown estimator 'foo'" in line


def test_missing_and_malformed_world_files_are_one_line_errors(runner, walk_registered, tmp_path):
    line = _one_line_error(runner.invoke(main, ["compare", "walk-cli", "--world", str(tmp_path / "no.toml")]))
    assert "no.toml" in line
    bad = tmp_path / "bad.toml"
    bad.write_text("[world\nname = ")
    line = _one_line_error(runner.invoke(main, ["compare", "walk-cli", "--world", str(bad), "--runs", "1",
                                                "--out", str(tmp_path / "o")]))
    assert "not valid TOML" in line and "second line" in line


def test_compare_writes_report_json_and_prints_table(runner, walk_registered, tmp_path):
    out, js = tmp_path / "rep", tmp_path / "doc.json"
    result = runner.invoke(main, ["compare", "walk-cli", "-e", "kalman", "-e", "grid", "--runs", "2",
                                  "--seed", "4", "--fast", "--out", str(out), "--json", str(js)])
    assert result.exit_code == 0, result.output
    assert "| kalman |" in result.stdout and "| grid |" in result.stdout
    assert "| particle |" not in result.stdout
    doc = json.loads(js.read_text())
    assert list(doc["estimators"]) == ["kalman", "grid"] and doc["runs"] == 2 and doc["seed"] == 4
    assert doc["n_steps"] == 12                                   # --fast
    assert {p.name for p in out.iterdir()} == {"results.json", "table.md", "error_over_time.png",
                                               "belief_snapshots.png", "belief.gif", "report.html", "runs"}
    assert sorted(p.name for p in (out / "runs").iterdir()) == [      # each run, as it finished
        "comparison.json", "run-0000.json", "run-0001.json"]


def test_compare_default_out_dir_and_no_figures(runner, walk_registered, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(main, ["compare", "walk-cli", "--runs", "1", "--fast", "--no-figures"])
    assert result.exit_code == 0, result.output
    assert sorted(os.listdir(tmp_path / "results" / "walk-cli")) == ["results.json", "runs", "table.md"]


def test_bench_quick_json(runner, tmp_path):
    js = tmp_path / "bench.json"
    result = runner.invoke(main, ["bench", "core", "--quick", "--json", str(js)])
    assert result.exit_code == 0, result.output
    doc = json.loads(js.read_text())
    assert "core.bayes_update_vs_loop" in doc["benchmarks"]
    assert "ratio = baseline / probrob" in result.stdout
    assert "unknown benchmark capability" in _one_line_error(runner.invoke(main, ["bench", "nope", "--quick"]))


def test_exercise_commands(runner, tmp_path, monkeypatch):
    import probrob.exercises as exercises

    result = runner.invoke(main, ["exercise", "list"])
    assert result.exit_code == 0
    first = exercises.list_exercises()[0]
    assert f"{first.id}: {first.title}" in result.stdout
    result = runner.invoke(main, ["exercise", "start", first.id, str(tmp_path / "hw")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "hw" / first.student_filename).is_file()
    assert "already exists" in _one_line_error(runner.invoke(main, ["exercise", "start", first.id,
                                                                    str(tmp_path / "hw")]))
    assert "expected one of" in _one_line_error(runner.invoke(main, ["exercise", "start", "nope", str(tmp_path)]))
    calls = []
    monkeypatch.setattr(exercises, "check_exercise", lambda i, d, pytest_args=(), timeout_s=None:
                        calls.append((i, d, tuple(pytest_args), timeout_s)) or 3)
    result = runner.invoke(main, ["exercise", "check", first.id, str(tmp_path / "hw")])
    assert result.exit_code == 3 and calls == [(first.id, str(tmp_path / "hw"), (), 60.0)]
    result = runner.invoke(main, ["exercise", "check", "--timeout", "2.5", first.id, "hw", "-x"])
    assert result.exit_code == 3 and calls[-1] == (first.id, "hw", ("-x",), 2.5)
    assert "--timeout: expected a positive number" in _one_line_error(
        runner.invoke(main, ["exercise", "check", "--timeout", "0", first.id, "hw"]))
    monkeypatch.setattr(exercises, "check_exercise", lambda i, d, pytest_args=(), timeout_s=None: 0)
    assert runner.invoke(main, ["exercise", "check", first.id, str(tmp_path / "hw")]).exit_code == 0


def test_python_dash_m_probrob_list():
    out = subprocess.run([sys.executable, "-m", "probrob", "list"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    listed = [line.split(":")[0] for line in out.stdout.splitlines() if line and not line[0].isspace()]
    assert "corridor" in listed
    bad = subprocess.run([sys.executable, "-m", "probrob", "compare", "nope"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 1
    line = bad.stderr.strip()
    assert "\n" not in line and line.startswith("probrob: error: scenario: unknown scenario 'nope'; known: ")
    assert "corridor" in line.split("known: ")[1].split(", ")


def test_exercise_check_passes_extra_arguments_to_pytest(tmp_path):
    from probrob.cli import main

    runner = CliRunner()
    assert runner.invoke(main, ["exercise", "start", "bayes_update", str(tmp_path)]).exit_code == 0
    stop_first = runner.invoke(main, ["exercise", "check", "bayes_update", str(tmp_path), "--", "-x"])
    every = runner.invoke(main, ["exercise", "check", "bayes_update", str(tmp_path)])
    assert stop_first.exit_code == 1 and every.exit_code == 1
    assert "stopping after 1 failures" in stop_first.output
    assert "stopping after" not in every.output
