"""The CI driver of the exercises: every exercise's tests pass on the reference kernel and
fail, every one with NotImplementedError, on the untouched stub; start/check round trip.

The exercise tests are run with ``pytest.main`` inside this process, collecting each
test's outcome with a small plugin; ``probrob exercise check`` (``check_exercise``) runs
them in a child process with a time limit.
"""

from __future__ import annotations

import ast
import inspect
import io
import os
import textwrap
import time

import pytest

from probrob.exercises import (Exercise, ExerciseTimeout, check_exercise, exercise_errors,
                               get_exercise, list_exercises, run_pytest, start_exercise)
from probrob.exercises.catalog import read_exercise, scan_exercises
from probrob.testing.plugin import load_student_function

EXERCISES = list_exercises()
IDS = [ex.id for ex in EXERCISES]


class _Outcomes:
    """Collects the call-phase report of every test of an inner pytest run."""

    def __init__(self):
        self.reports = {}

    def pytest_runtest_logreport(self, report):
        if report.when == "call" or report.outcome != "passed":
            self.reports.setdefault(report.nodeid, report)


def _run(exercise: Exercise, *args: str) -> tuple[int, dict]:
    outcomes = _Outcomes()
    argv = [*map(str, exercise.test_paths), "-q", "-p", "no:cacheprovider",
            "-W", "ignore::pytest.PytestAssertRewriteWarning", *args]
    if os.environ.get("PYTEST_DISABLE_PLUGIN_AUTOLOAD"):
        argv += ["-p", "probrob.testing.plugin"]
    code = pytest.main(argv, plugins=[outcomes])
    return int(code), outcomes.reports


def _reference_solution(exercise: Exercise) -> str:
    """A student file that is the library's reference, re-exported under the student's name."""
    module, attr = exercise.reference.split(":")
    return f"from {module} import {attr} as {exercise.function}  # noqa: F401\n"


@pytest.mark.parametrize("exercise", EXERCISES, ids=IDS)
def test_reference_passes(exercise):
    code, reports = _run(exercise, "--probrob-impl=reference")
    failed = [k for k, r in reports.items() if r.outcome != "passed"]
    assert code == 0 and not failed, f"the reference fails {exercise.id}'s tests: {failed}"
    assert len(reports) >= 8, f"{exercise.id} has only {len(reports)} tests"


@pytest.mark.parametrize("exercise", EXERCISES, ids=IDS)
def test_untouched_stub_fails_every_test(exercise):
    code, reports = _run(exercise, "--probrob-impl=student")   # no dir: the stub itself
    assert code == pytest.ExitCode.TESTS_FAILED
    assert reports, "no test ran"
    for nodeid, report in reports.items():
        assert report.outcome == "failed", f"{nodeid} passes on the stub: it grades nothing"
        assert "NotImplementedError" in str(report.longrepr), (
            f"{nodeid} fails on the stub for another reason than NotImplementedError")


@pytest.mark.parametrize("exercise", EXERCISES, ids=IDS)
def test_start_then_check_round_trip(exercise, tmp_path):
    student = tmp_path / "homework"
    path = start_exercise(exercise.id, student)
    assert path == student / f"{exercise.id}.py"
    assert path.read_text() == exercise.stub_path.read_text()
    # (that the untouched stub fails every test is test_untouched_stub_fails_every_test's, in
    # this process; through the check's child process it is checked once, below)
    path.write_text(_reference_solution(exercise))
    assert check_exercise(exercise.id, student, pytest_args=["-q"]) == pytest.ExitCode.OK


def test_check_of_a_just_started_exercise_fails(tmp_path):
    start_exercise("bayes_update", tmp_path)
    assert check_exercise("bayes_update", tmp_path, pytest_args=["-q"]) == pytest.ExitCode.TESTS_FAILED


#: A solution that never returns, after starting a process of its own (whose pid it writes
#: down): the limit must end both.
LOOPING = """
import subprocess, sys, pathlib
child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
pathlib.Path(__file__).with_name("child.pid").write_text(str(child.pid))

def discrete_bayes_update(log_prior, log_likelihood):
    while True:
        pass
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:                  # a zombie has ended
        return f.read().split(")")[-1].split()[0] != "Z"


def test_check_stops_a_looping_solution_and_what_it_started(tmp_path):
    path = start_exercise("bayes_update", tmp_path)
    path.write_text(LOOPING)
    start = time.monotonic()
    # the limit counts from the start of the check's process, so it must cover pytest's and
    # probrob's start-up on a loaded machine (over 3 s at a load of 12) before the loop begins
    with pytest.raises(ExerciseTimeout, match=r"bayes_update.*did not finish within 10 s"):
        check_exercise("bayes_update", tmp_path, pytest_args=["-q"], timeout_s=10)
    assert time.monotonic() - start < 10 + 20                 # the limit, plus clean-up
    pid = int((tmp_path / "child.pid").read_text())
    deadline = time.monotonic() + 5
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(pid), "the solution's own process outlived the check"


def test_cli_check_with_a_time_limit_is_one_line_and_nonzero(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    start_exercise("bayes_update", tmp_path).write_text(LOOPING)
    result = CliRunner().invoke(main, ["exercise", "check", "--timeout", "3", "bayes_update",
                                       str(tmp_path), "-q"])
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith("probrob: error: exercise bayes_update: the tests of ")
    assert "did not finish within 3 s" in lines[0]


def test_run_pytest_reports_the_exit_code_and_refuses_bad_limits(tmp_path):
    (tmp_path / "test_one.py").write_text("def test_fails():\n    assert 1 == 2\n")
    echo = io.StringIO()
    run = run_pytest([str(tmp_path / "test_one.py"), "-q", "-p", "no:cacheprovider"],
                     echo=echo, cwd=tmp_path)
    assert run.exit_code == pytest.ExitCode.TESTS_FAILED and not run.timed_out
    assert "1 failed" in run.output and echo.getvalue() == run.output
    for bad in (0, -1.0, float("nan"), "60", True):
        with pytest.raises(ValueError, match="timeout_s: expected a positive number"):
            run_pytest(["--version"], timeout_s=bad)
        with pytest.raises(ValueError, match="timeout_s"):
            check_exercise("bayes_update", tmp_path, timeout_s=bad)


def test_start_refuses_to_overwrite(tmp_path):
    path = start_exercise("bayes_update", tmp_path)
    path.write_text("# my work\n")
    with pytest.raises(ValueError, match="already exists"):
        start_exercise("bayes_update", tmp_path)
    assert path.read_text() == "# my work\n"
    with pytest.raises(ValueError, match="folder"):
        start_exercise("low_variance_resampling", path)     # a file, not a folder


def test_unknown_id_lists_known_ids(tmp_path):
    for call in (lambda: get_exercise("kalman"), lambda: start_exercise("kalman", tmp_path),
                 lambda: check_exercise("kalman", tmp_path)):
        with pytest.raises(ValueError) as info:
            call()
        assert all(ex_id in str(info.value) for ex_id in IDS)
    assert not list(tmp_path.iterdir())


def test_check_without_student_file(tmp_path):
    with pytest.raises(ValueError, match="probrob exercise start bayes_update"):
        check_exercise("bayes_update", tmp_path)


@pytest.mark.parametrize("exercise", EXERCISES, ids=IDS)
def test_registry_entry_is_complete(exercise):
    assert exercise.stub_path.is_file() and exercise.test_paths
    assert exercise.folder.name == exercise.id and exercise.origin == "built in"
    assert "Thrun" in exercise.description and exercise.title
    tree = ast.parse(exercise.stub_path.read_text())
    stub_functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert exercise.function in stub_functions, "the stub does not define the function"
    assert "NotImplementedError" in ast.unparse(stub_functions[exercise.function])
    reference = exercise.reference_function()
    stub = load_student_function(exercise.stub_path, exercise.function, "probrob_stub_check")
    ref_params = list(inspect.signature(reference).parameters)
    stub_params = list(inspect.signature(stub).parameters)
    assert ref_params[:len(stub_params)] == stub_params, (
        f"the stub's signature {stub_params} does not match the reference's {ref_params}")
    for test_file in exercise.test_paths:     # the id is written once: the folder's name
        text = test_file.read_text()
        assert "EXERCISE =" not in text and f'"{exercise.id}"' not in text, (
            f"{test_file.name} names its exercise; the plugin finds it from the folder")


def test_load_student_function_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_student_function(tmp_path / "missing.py", "f", "probrob_missing")
    (tmp_path / "other.py").write_text("def g():\n    return 1\n")
    with pytest.raises(AttributeError, match="f\\(\\)"):
        load_student_function(tmp_path / "other.py", "f", "probrob_other")
    assert load_student_function(tmp_path / "other.py", "g", "probrob_other")() == 1


def test_student_file_errors_fail_the_run_cleanly(tmp_path):
    (tmp_path / "bayes_update.py").write_text(textwrap.dedent("""\
        def discrete_bayes_update(log_prior, log_likelihood)
            return log_prior
    """))                                                     # a syntax error
    code, reports = _run(get_exercise("bayes_update"), "--probrob-impl=student",
                         f"--probrob-student-dir={tmp_path}")
    assert code == pytest.ExitCode.TESTS_FAILED
    assert all("SyntaxError" in str(r.longrepr) for r in reports.values())


def test_builtin_order_comes_from_the_metadata_files():
    assert IDS[:4] == ["bayes_update", "low_variance_resampling", "eigenspace_distance",
                       "pomdp_two_camera_update"]
    orders = [ex.order for ex in EXERCISES]
    assert None not in orders and orders == sorted(orders)
    assert not exercise_errors()


def _exercise_folder(root, name="my_ex", toml=None):
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "stub.py").write_text('"""Task."""\n\ndef f(x):\n    raise NotImplementedError\n')
    (folder / "test_it.py").write_text("def test_f(exercise_impl):\n    assert exercise_impl(1) == 1\n")
    (folder / "exercise.toml").write_text(
        'title = "t"\nfunction = "f"\nreference = "math:fabs"\n' if toml is None else toml)
    return folder


@pytest.mark.parametrize("toml, key", [
    ('title = "t"\nfunction = "f"\n', "reference"),                         # missing
    ('title = "t"\nfunction = 3\nreference = "m:f"\n', "function"),        # wrong type
    ('title = "t"\nfunction = "f"\nreference = "m.f"\n', "reference"),     # not module:attr
    ('title = "t"\nfunction = "f"\nreference = "m:f"\norder = "1"\n', "order"),
    ('title = "t"\nfunction = "f"\nreference = "m:f"\nid = "x"\n', "id"),  # unknown key
])
def test_malformed_metadata_names_file_and_key(tmp_path, toml, key):
    folder = _exercise_folder(tmp_path, toml=toml)
    with pytest.raises(ValueError) as info:
        read_exercise(folder)
    message = str(info.value)
    assert message.startswith(f"{folder / 'exercise.toml'}: key '{key}': ") and "\n" not in message


def test_scan_orders_by_order_then_id_and_keeps_broken_folders_apart(tmp_path):
    _exercise_folder(tmp_path, "zeta", 'title = "z"\nfunction = "f"\nreference = "m:f"\norder = 1\n')
    _exercise_folder(tmp_path, "alpha")
    _exercise_folder(tmp_path, "beta", 'title = "b"\nfunction = "f"\nreference = "m:f"\norder = 2\n')
    _exercise_folder(tmp_path, "broken", "title = [\n")
    (tmp_path / "_private").mkdir()
    (tmp_path / "no_metadata").mkdir()
    (tmp_path / "no_metadata" / "stub.py").write_text("")
    found, errors = scan_exercises(tmp_path, "mine 1.0")
    assert [ex.id for ex in found] == ["zeta", "beta", "alpha"]
    assert {ex.origin for ex in found} == {"mine 1.0"}
    assert sorted(errors) == ["broken", "no_metadata"]
    assert "not valid TOML" in str(errors["broken"]) and "missing" in str(errors["no_metadata"])
