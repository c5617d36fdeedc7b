"""The pytest plugin of a graded run: points per test, a log written as the run goes, limits.

``probrob exercise grade`` and ``probrob exercise check`` load it (``-p
probrob.exercises.grading.probe``) in the child process that runs an exercise's tests. With
``--probrob-grade-log=FILE`` it

* sets the child's memory limit (``--probrob-memory-mb`` beyond what the process maps when
  pytest starts, :func:`resource.setrlimit` on ``RLIMIT_AS``: an allocation past it raises
  ``MemoryError`` in the test);
* writes one JSON object per line to FILE, flushed at once, so that what a run did before it
  hung or crashed is on disk: the collected tests and their points, the loading of the
  student's file, the start and the outcome of every test, every shortcut;
* loads the student's file once before the first test, classifying what goes wrong
  (syntax error, missing function, an error at import) so that every test does not fail
  with the same message;
* guards against shortcuts (:mod:`probrob.exercises.grading.guards`).

A test's points come from the marker ``@pytest.mark.points(n)`` (default 1): on the test
function, or on one case of a parametrized test (``pytest.param(..., marks=pytest.mark.points(2))``).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import pytest

POINTS_MARKER = "points"
#: Characters kept of one test's failure message.
MESSAGE_LIMIT = 2000


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("probrob-grade", "probrob graded runs")
    group.addoption("--probrob-grade-log", default=None, metavar="FILE",
                    help="write the run's tests, points and outcomes to FILE (JSON lines)")
    group.addoption("--probrob-memory-mb", type=float, default=None, metavar="MB",
                    help="address space this process may add (RLIMIT_AS), megabytes")
    group.addoption("--probrob-shortcuts", choices=("refuse", "report"), default="refuse",
                    help="refuse a shortcut (grade) or only report it (check)")


def test_points(item: pytest.Item) -> float:
    """The points of one collected test: its ``points`` marker's value, else 1.

    Raises
    ------
    pytest.UsageError
        If the marker's value is not a positive number.
    """
    marker = item.get_closest_marker(POINTS_MARKER)
    if marker is None:
        return 1.0
    value = marker.args[0] if marker.args else marker.kwargs.get("n")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise pytest.UsageError(f"{item.nodeid}: @pytest.mark.points: expected a positive number "
                                f"of points, got {value!r}")
    return float(value)


def _hint(item: pytest.Item) -> str:
    """The first paragraph of the test function's docstring (what it checks), or ''."""
    doc = getattr(getattr(item, "function", None), "__doc__", None) or ""
    return " ".join(doc.strip().split("\n\n")[0].split())


def _mapped_bytes() -> int:
    """This process's address space now (Linux ``/proc/self/statm``; 0 where unknown)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _set_memory_limit(megabytes: float | None) -> None:
    """Limit the address space to what is mapped now plus ``megabytes``: the solution gets
    the same room whatever pytest and the exercise's imports took (a fork server's child
    inherits all of them)."""
    if megabytes is None:
        return
    import resource

    limit = _mapped_bytes() + int(megabytes * 1024 * 1024)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def short_message(report: pytest.TestReport) -> str:
    """The failure's text, its last MESSAGE_LIMIT characters (where the assertion is)."""
    text = report.longreprtext or ""
    return text if len(text) <= MESSAGE_LIMIT else "...\n" + text[-MESSAGE_LIMIT:]


class GradeLog:
    """Writes the events of one graded run, one JSON object per line."""

    def __init__(self, config: pytest.Config, path: str) -> None:
        self.config = config
        self._file = open(path, "a", encoding="utf-8")
        self._exercise: Any = None
        self._seconds = 0.0
        self._cpu = 0.0

    def write(self, **event: Any) -> None:
        self._file.write(json.dumps(event) + "\n")
        self._file.flush()

    @pytest.hookimpl(trylast=True)
    def pytest_collection_finish(self, session: pytest.Session) -> None:
        from probrob.exercises.catalog import exercise_at

        tests = [{"id": item.nodeid, "name": item.name, "points": test_points(item),
                  "hint": _hint(item)} for item in session.items]
        exercise = exercise_at(Path(str(session.items[0].path))) if session.items else None
        self._exercise = exercise
        self.write(event="collected", exercise=getattr(exercise, "id", None), tests=tests)
        if exercise is not None and self.config.getoption("--probrob-impl") == "student":
            status, message = self._load_student(exercise)
            if status not in ("ok", "not_loaded"):
                session.shouldstop = f"{status}: {message}"   # no test could pass: run none

    def _load_student(self, exercise: Any) -> tuple[str, str]:
        from probrob.exercises.grading import guards
        from probrob.testing.plugin import MissingFunctionError, resolve_impl

        folder = self.config.getoption("--probrob-student-dir")
        if folder is None:
            return "not_loaded", ""
        student_dir = Path(folder).resolve()
        refuse = self.config.getoption("--probrob-shortcuts") == "refuse"
        guard = guards.install(exercise, student_dir,
                               lambda what: self.write(event="shortcut", message=what), refuse)
        path = student_dir / exercise.student_filename
        status, message = "ok", ""
        try:
            guard.check_source(path)
            resolve_impl(self.config, exercise)
            guard.check_module(exercise)
        except SyntaxError as err:
            status, message = "syntax_error", f"{type(err).__name__}: {err}"
        except MissingFunctionError as err:
            status, message = "missing_function", str(err)
        except FileNotFoundError as err:
            status, message = "missing_file", str(err)
        except guards.ShortcutError as err:
            status, message = "shortcut", str(err)
        except MemoryError:
            status, message = "memory", "MemoryError while importing the student's file"
        except Exception as err:  # the student's module-level code can raise anything
            status, message = "import_error", f"{type(err).__name__}: {err}"
        self.write(event="load", status=status, message=message)
        return status, message

    def pytest_runtest_logstart(self, nodeid: str, location: Any) -> None:
        self.write(event="start", id=nodeid)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: pytest.Item) -> Any:
        start = time.process_time()
        yield
        self._cpu += time.process_time() - start

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(self, item: pytest.Item, call: pytest.CallInfo) -> Any:
        yield
        if call.excinfo is not None and call.excinfo.errisinstance(MemoryError):
            self.write(event="memory", id=item.nodeid)

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        self._seconds += report.duration
        if report.when == "call" or (report.outcome != "passed" and report.when == "setup"):
            self.write(event="outcome", id=report.nodeid, outcome=report.outcome,
                       duration=report.duration, message=short_message(report)
                       if report.outcome != "passed" else "")
        elif report.when == "teardown" and report.outcome == "failed":
            self.write(event="outcome", id=report.nodeid, outcome="failed",
                       duration=report.duration, message=short_message(report))

    def pytest_sessionfinish(self, session: pytest.Session, exitstatus: int) -> None:
        self.write(event="finished", exit_code=int(exitstatus), tests_s=self._seconds,
                   tests_cpu_s=self._cpu)
        self._file.close()


def pytest_configure(config: pytest.Config) -> None:
    path = config.getoption("--probrob-grade-log", default=None)
    if path is None:
        return
    _set_memory_limit(config.getoption("--probrob-memory-mb"))
    config.pluginmanager.register(GradeLog(config, path), "probrob-grade-log")
