"""Grade one student's file for one exercise: its own process, limits, a scratch folder.

:func:`grade_one` copies the student's folder (its files, not its sub-folders) into a
scratch folder, runs the exercise's tests there in a child process (a warm fork of a
:class:`~probrob.exercises.grading.forkserver.ForkServer`, or a cold
:func:`~probrob.exercises.runner.run_pytest`) with the probe plugin
(:mod:`probrob.exercises.grading.probe`), and turns the probe's log, the exit status and
the output into an :class:`~probrob.exercises.grading.results.Outcome`. Nothing the student's
code does can stop the caller: a hang ends at the time limit, a crash (a segmentation fault
included) is an exit status, a memory bomb meets the address-space limit, output beyond
``OUTPUT_LIMIT`` bytes is counted and dropped.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from probrob.exercises.catalog import Exercise
from probrob.exercises.grading.results import Outcome, TestResult
from probrob.exercises.runner import PytestRun, run_pytest

__all__ = ["GradeTask", "pytest_args", "run_in_child", "grade_one", "read_log", "outcome_from_log",
           "preload_modules"]

PROBE = "probrob.exercises.grading.probe"
#: pytest's own plugins a graded run does not use (each costs start-up time).
_UNUSED_PLUGINS = tuple(arg for name in ("doctest", "junitxml", "pastebin", "nose", "stepwise",
                                         "legacypath", "unraisableexception", "threadexception",
                                         "setuponly", "setupplan", "debugging", "logging")
                        for arg in ("-p", f"no:{name}"))


def pytest_args(exercise: Exercise, student_dir: Path | None, log: Path,
                memory_mb: float | None = None, impl: str = "student") -> list[str]:
    """pytest's arguments for a graded run of ``exercise`` (``check`` uses the same)."""
    args = [*map(str, exercise.test_paths), f"--probrob-impl={impl}", "-p", PROBE,
            f"--probrob-grade-log={log}", "-p", "no:cacheprovider", f"--rootdir={exercise.folder}",
            "-q", "--tb=short", "--show-capture=no", *_UNUSED_PLUGINS,
            "-W", "ignore:Module already imported:pytest.PytestAssertRewriteWarning"]
    if student_dir is not None:
        args.append(f"--probrob-student-dir={student_dir}")
    if memory_mb is not None:
        args.append(f"--probrob-memory-mb={memory_mb:g}")
    return ["-p", "probrob.testing.plugin", *args]     # RUN_ENV turns plugin autoloading off


#: The environment of every graded run: one hash seed (``check`` uses it too), one BLAS
#: thread, and no pytest plugins but probrob's (an installed plugin changes nothing in a
#: grade, and some cost seconds to load: hypothesis's imports its whole package).
RUN_ENV = {"PYTHONHASHSEED": "0", "PYTHONDONTWRITEBYTECODE": "1", "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}


@dataclass(frozen=True)
class GradeTask:
    """One (student, exercise) to grade.

    ``tests`` is the exercise's collected tests (from the reference run): the rows of a
    submission that runs none. ``warm`` uses this thread's fork server, else a cold
    ``python -m pytest``.
    """

    student: str
    exercise: Exercise
    submission: Path
    tests: tuple[dict, ...]
    digest: str
    timeout_s: float | None = 60.0
    memory_mb: float | None = 2048.0
    warm: bool = True
    preload: tuple[str, ...] = ()
    scratch_root: Path | None = None


def read_log(path: Path) -> list[dict]:
    """The probe's events; a line cut short by a crash is dropped."""
    events = []
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        return events
    for line in text.splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return events


def _signal_name(code: int) -> str:
    try:
        name = signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"
    meaning = {"SIGSEGV": "segmentation fault", "SIGKILL": "killed", "SIGABRT": "aborted",
               "SIGBUS": "bus error", "SIGFPE": "arithmetic error"}.get(name)
    return f"{name} ({meaning})" if meaning else name


def outcome_from_log(task: GradeTask, events: list[dict], *, exit_code: int, timed_out: bool,
                     elapsed_s: float, output: str, output_bytes: int,
                     scratch: Path | None = None, cpu_s: float = math.nan) -> Outcome:
    """Classify a finished (or stopped) run from its probe events and exit status.

    ``scratch``, the folder the run's copy of the student's files was in, is cut from the
    messages (they name the student's file, not the grader's copy).
    """
    if scratch is not None:
        prefix = str(scratch) + os.sep
        events = json.loads(json.dumps(events).replace(json.dumps(prefix)[1:-1], ""))
    collected = next((e["tests"] for e in events if e["event"] == "collected"), list(task.tests))
    outcomes = {e["id"]: e for e in events if e["event"] == "outcome"}
    started = [e["id"] for e in events if e["event"] == "start"]
    load = next((e for e in events if e["event"] == "load"), None)
    shortcuts = [e["message"] for e in events if e["event"] == "shortcut"]
    memory = {e["id"] for e in events if e["event"] == "memory"}
    finished = next((e for e in events if e["event"] == "finished"), None)
    tests = []
    for t in collected:
        got = outcomes.get(t["id"])
        outcome = got["outcome"] if got else "not_run"
        earned = t["points"] if outcome == "passed" and not shortcuts else 0.0
        tests.append(TestResult(t["id"], t["name"], earned, t["points"], outcome,
                                got["message"] if got else "", t.get("hint", "")))
    points = sum(t.points for t in tests)
    max_points = sum(t.max_points for t in tests)
    running = next((i for i in reversed(started) if i not in outcomes), None)
    during = f" during {running}" if running else ""
    if shortcuts:
        status, message = "shortcut", "; ".join(shortcuts)
    elif load is not None and load["status"] != "ok":
        status, message = load["status"], load["message"]
    elif timed_out:
        status = "timeout"
        message = f"the tests did not finish within {task.timeout_s or 0:g} s{during} and were stopped"
    elif exit_code < 0:
        status, message = "crashed", f"the tests' process ended by {_signal_name(exit_code)}{during}"
    elif memory:
        status = "memory"
        limit = f" (limit {task.memory_mb:g} MB)" if task.memory_mb is not None else ""
        message = f"MemoryError{limit} in {', '.join(sorted(memory))}"
    elif finished is None or exit_code not in (0, 1):
        status = "error"
        message = f"pytest ended with exit status {exit_code}: " + output.strip()[-500:]
    else:
        status = "passed" if points == max_points else "partial" if points > 0 else "failed"
        message = ""
    if output_bytes > len(output.encode("utf-8", "replace")):
        message = (message + "; " if message else "") + \
            f"output cut to its first {len(output)} characters of {output_bytes} bytes"
    tests_s = float(finished["tests_s"]) if finished else sum(
        float(e.get("duration", 0.0)) for e in outcomes.values())
    return Outcome(student=task.student, exercise=task.exercise.id, status=status, points=points,
                   max_points=max_points, message=message, tests=tuple(tests),
                   elapsed_s=elapsed_s, tests_s=tests_s, digest=task.digest,
                   output=output[-4000:],
                   meta={} if math.isnan(cpu_s) or finished is None else
                   {"cpu_s": cpu_s, "tests_cpu_s": float(finished.get("tests_cpu_s", math.nan))})


def _copy_submission(source: Path, target: Path) -> None:
    target.mkdir(parents=True)
    for path in sorted(source.iterdir()) if source.is_dir() else ():
        if path.is_file() and not path.is_symlink():
            shutil.copyfile(path, target / path.name)


def run_in_child(task: GradeTask, args: Sequence[str], cwd: Path) -> PytestRun:
    """pytest ``args`` in ``cwd``, warm (this thread's fork server) or cold, with the limits."""
    from probrob.exercises.grading.forkserver import OUTPUT_LIMIT, server_for_thread

    (cwd / "tmp").mkdir(exist_ok=True)
    env = {**RUN_ENV, "TMPDIR": str(cwd / "tmp"), "HOME": str(cwd)}
    if task.warm:
        return server_for_thread(task.preload).run(args, cwd=cwd, env=env, timeout_s=task.timeout_s,
                                                   output_limit=OUTPUT_LIMIT)
    return run_pytest(args, timeout_s=task.timeout_s, cwd=cwd, env={**os.environ, **env},
                      output_limit=OUTPUT_LIMIT)


def grade_one(task: GradeTask) -> Outcome:
    """Grade ``task`` (see the module docstring); never raises for what the student did."""
    exercise = task.exercise
    if not (task.submission / exercise.student_filename).is_file():
        tests = tuple(TestResult(t["id"], t["name"], 0.0, t["points"], "not_run", "", t.get("hint", ""))
                      for t in task.tests)
        return Outcome(student=task.student, exercise=exercise.id, status="missing_file",
                       points=0.0, max_points=sum(t.max_points for t in tests),
                       message=f"no {exercise.student_filename} in the submission", tests=tests,
                       elapsed_s=0.0, tests_s=0.0, digest=task.digest, output="")
    scratch = Path(tempfile.mkdtemp(prefix=f"grade-{exercise.id}-", dir=task.scratch_root)).resolve()
    try:
        work, log = scratch / "work", scratch / "log.jsonl"
        _copy_submission(task.submission, work)
        args = pytest_args(exercise, work, log, task.memory_mb)
        run = run_in_child(task, args, work)
        return outcome_from_log(task, read_log(log), exit_code=run.exit_code,
                                timed_out=run.timed_out, elapsed_s=run.elapsed_s,
                                output=run.output, output_bytes=run.output_bytes, scratch=work,
                                cpu_s=run.cpu_s)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def preload_modules(exercises: Sequence[Exercise]) -> tuple[str, ...]:
    """What the fork server imports: pytest, the probe, and every module the exercises'
    tests, stubs and references import at their top level."""
    import ast

    names = ["pytest", "numpy", PROBE, "probrob.exercises.grading.guards", "probrob.testing.plugin"]
    for ex in exercises:
        module = ex.reference.partition(":")[0]
        if not module.endswith(".py"):
            names.append(module)
        for path in (*ex.test_paths, ex.stub_path):
            try:
                tree = ast.parse(path.read_text(encoding="utf-8"))
            except (OSError, SyntaxError):
                continue
            for node in tree.body:
                if isinstance(node, ast.Import):
                    names += [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    names.append(node.module)
    return tuple(dict.fromkeys(names))


def points_line(exercise: Exercise, student_dir: Path, log: Path, run: PytestRun) -> str:
    """``check``'s last line: the points the class grader gives, the digest and the version."""
    from probrob.exercises.grading.results import tests_digest, versions

    digest = tests_digest(exercise)
    task = GradeTask("you", exercise, student_dir, (), digest, timeout_s=None, memory_mb=None)
    outcome = outcome_from_log(task, read_log(log), exit_code=run.exit_code, timed_out=run.timed_out,
                               elapsed_s=run.elapsed_s, output=run.output,
                               output_bytes=len(run.output.encode("utf-8", "replace")))
    detail = f": {outcome.message}" if outcome.message else ""
    return (f"probrob: {outcome.points:g}/{outcome.max_points:g} points ({outcome.status}{detail}), "
            f"as `probrob exercise grade` gives them; tests {exercise.id} digest {digest[:16]}, "
            f"probrob {versions()['probrob']}")

