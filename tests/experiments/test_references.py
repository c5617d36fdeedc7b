"""One-off estimators: ``module:factory``, ``file.py:factory`` and ``NAME=...`` choices, from
Python and from ``probrob compare -e``, in worker processes too."""

from __future__ import annotations

import pickle
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import walk_fakes
from probrob.cli import main
from probrob.core.plugins import load_reference
from probrob.experiments import compare, metrics_equal
from probrob.experiments.references import EstimatorReference, parse_reference
from walk_fakes import WALK, walk_grid, walk_kalman

FAKES = Path(walk_fakes.__file__).resolve()
ONE_OFF = Path(__file__).resolve().parents[1] / "plugins" / "one_off_filter.py"


def test_choices_by_name_reference_file_and_callable_keep_their_order():
    factories = WALK.resolve_estimators(["kalman", f"mine={FAKES}:walk_grid", "walk_fakes:walk_particles",
                                         walk_kalman])
    assert list(factories) == ["kalman", "mine", "walk_particles", "walk_kalman"]
    assert factories["kalman"] is walk_kalman and factories["walk_kalman"] is walk_kalman
    assert factories["mine"] == EstimatorReference(f"{FAKES}:walk_grid")
    assert factories["walk_particles"] == EstimatorReference("walk_fakes:walk_particles")
    assert list(WALK.resolve_estimators("grid, x=walk_fakes:walk_grid")) == ["grid", "x"]


def test_file_reference_runs_in_workers_and_matches_the_registered_factory():
    one = compare(WALK, ["grid", f"mine={FAKES}:walk_grid", "walk_fakes:walk_kalman"], runs=2, seed=5, jobs=1)
    two = compare(WALK, ["grid", f"mine={FAKES}:walk_grid", "walk_fakes:walk_kalman"], runs=2, seed=5, jobs=2)
    assert list(one["estimators"]) == ["grid", "mine", "walk_kalman"]
    assert metrics_equal(one, two)
    # the grid filter is deterministic: under another name it gives the same numbers
    assert one["estimators"]["mine"]["metrics"] == one["estimators"]["grid"]["metrics"]


def test_a_reference_pickles_as_its_text_and_loads_in_a_fresh_module():
    ref = EstimatorReference(f"{FAKES}:walk_grid")
    blob = pickle.dumps(ref)
    assert b"walk_grid" in blob and pickle.loads(blob) == ref
    factory = ref.load()
    assert factory is not walk_grid and factory.__module__.startswith("probrob_file_walk_fakes_")
    assert factory.__module__ in sys.modules                  # loaded once per process
    assert ref.load() is factory


def test_a_file_imports_its_neighbour_without_changing_sys_path():
    before = list(sys.path)
    factory = load_reference(f"{ONE_OFF}:make_coarse_grid", what="estimators")
    assert sys.path == before and callable(factory)      # the file's folder was there only while it ran


def test_default_name_is_the_factorys_and_a_file_path_becomes_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(FAKES.parent)
    name, ref = parse_reference("walk_fakes.py:walk_grid")
    assert name == "walk_grid" and ref.reference == f"{FAKES}:walk_grid"


@pytest.mark.parametrize("choice, message", [
    ("no_such_module_xyz:f", "cannot import 'no_such_module_xyz'"),
    ("/no/such/file.py:f", "no such file /no/such/file.py"),
    ("walk_fakes:MOTION_STD", "is a float, expected a factory"),
    ("walk_fakes:nothing_here", "has no attribute 'nothing_here'"),
    ("kalman=walk_fakes:walk_grid", "'kalman' is already an estimator of scenario 'walk'"),
    ("walk_fakes:", "expected 'module:attribute'"),
    ("walk_fakes:not-an-identifier", "expected 'module:attribute'"),
])
def test_bad_references_raise_one_line_value_errors(choice, message):
    with pytest.raises(ValueError) as info:
        WALK.resolve_estimators([choice])
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith("estimators: ")


def test_two_choices_under_one_name_are_refused():
    with pytest.raises(ValueError, match="two estimators named 'a'"):
        WALK.resolve_estimators(["a=walk_fakes:walk_grid", "a=walk_fakes:walk_kalman"])


@pytest.fixture
def walk_cli():
    from probrob.experiments import register_scenario, unregister_scenario
    from probrob.experiments.registry import ScenarioSpec

    register_scenario(ScenarioSpec(**{**WALK.__dict__, "name": "walk-ref"}), replace=True)
    yield "walk-ref"
    unregister_scenario("walk-ref")


def test_cli_bad_e_value_is_one_line_and_exit_1(walk_cli, tmp_path):
    runner = CliRunner()
    for value in ("no_such_module_xyz:make", f"{tmp_path}/missing.py:make", "walk_fakes:MOTION_STD"):
        result = runner.invoke(main, ["compare", walk_cli, "-e", value, "--out", str(tmp_path / "o")])
        assert result.exit_code == 1, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("probrob: error: estimators: "), result.stderr
    assert not (tmp_path / "o").exists()                     # nothing ran


def test_cli_runs_a_file_factory_beside_a_registered_one(walk_cli, tmp_path):
    result = CliRunner().invoke(main, ["compare", walk_cli, "-e", f"kalman,mine={FAKES}:walk_grid", "--runs", "2",
                                       "--fast", "--no-figures", "--out", str(tmp_path / "o"), "--jobs", "2"])
    assert result.exit_code == 0, result.output
    assert "| kalman |" in result.stdout and "| mine |" in result.stdout


@pytest.mark.sim
def test_a_factory_that_makes_no_estimator_is_a_clear_error(tmp_path):
    """``-e file.py:factory`` whose factory returns something else: one line naming it."""
    from probrob.cli import main

    (tmp_path / "not_a_filter.py").write_text("def make(scenario):\n    return 42\n")
    result = CliRunner().invoke(main, ["compare", "corridor", "--fast", "--runs", "1", "--no-figures",
                                       "--out", str(tmp_path / "out"),
                                       "-e", f"{tmp_path / 'not_a_filter.py'}:make"])
    assert result.exit_code == 1
    line = result.output.strip().splitlines()[-1]
    assert line.startswith("probrob: error: estimators: the factory of 'make' returned a int")
    assert "Traceback" not in result.output
