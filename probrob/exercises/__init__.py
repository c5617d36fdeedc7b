"""Student exercises: a kernel to write, graded by pytest against the library's own.

Each exercise is a folder ``probrob/exercises/<id>/`` (the folder's name is the id) holding

* ``exercise.toml`` -- title, the function to write, the library's reference kernel and
  an optional place in the list (:mod:`probrob.exercises.catalog`);
* ``stub.py`` -- the file a student copies and edits: the task and its equations in the
  module docstring, the function with its signature, ``raise NotImplementedError``;
* ``test_<id>.py`` -- the tests that grade it. They ask probrob's pytest plugin for the
  function (fixture ``exercise_impl``; ``exercise_reference`` is the library's kernel), so
  the same tests run on the reference kernel and on the student's file. They grade
  properties and agreement with the library kernel and with an independent computation,
  never one random stream.

The folders ship inside the package, so ``probrob exercise check`` works from a pip install.
Instructors grade a whole class with :mod:`probrob.exercises.grading` (``probrob exercise
grade``), which runs the same tests with the same plugin as ``check``.
Installed plug-ins add exercises the same way (entry-point group ``probrob.exercises``, a
package whose sub-folders are exercises); they come after the built-ins.

Examples
--------
>>> [ex.id for ex in list_exercises()][:4]
['bayes_update', 'low_variance_resampling', 'eigenspace_distance', 'pomdp_two_camera_update']
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Sequence

from probrob.exercises.catalog import Exercise, catalog, exercise_at, exercise_errors
from probrob.exercises.runner import DEFAULT_TIMEOUT_S, check_timeout, run_pytest

__all__ = ["Exercise", "ExerciseTimeout", "list_exercises", "get_exercise", "start_exercise",
           "check_exercise", "exercise_errors", "exercise_at", "run_pytest", "DEFAULT_TIMEOUT_S"]


def list_exercises() -> tuple[Exercise, ...]:
    """Every exercise, in course order: the built-ins, then the plug-ins'."""
    return catalog().exercises


def get_exercise(exercise_id: str) -> Exercise:
    """The exercise called ``exercise_id``.

    Raises
    ------
    ValueError
        If no exercise has that id (the message lists the known ids), or the error of the
        exercise of that id if it is malformed (a :class:`~probrob.core.errors.PluginError`
        for a plug-in's).
    """
    found = catalog()
    for exercise in found.exercises:
        if exercise.id == exercise_id:
            return exercise
    if exercise_id in found.broken:
        raise found.broken[exercise_id]
    known = ", ".join(ex.id for ex in found.exercises)
    raise ValueError(f"exercise: expected one of {known}, got {exercise_id!r}")


def start_exercise(exercise_id: str, dest_dir: str | os.PathLike) -> Path:
    """Copy the exercise's stub to ``dest_dir/<id>.py`` for the student to edit.

    ``dest_dir`` is created if it does not exist; it may itself be a symbolic link to a
    folder (the student's choice), but the file written inside it may not be a link,
    dangling or not, nor resolve outside it: the copy never lands anywhere but in the
    folder that was asked for.

    Returns
    -------
    Path
        The student's new file.

    Raises
    ------
    ValueError
        If the id is unknown, if ``dest_dir`` is an existing file or a dangling link, if
        ``dest_dir/<id>.py`` already exists (a student's work is never overwritten), is a
        symbolic link or resolves outside ``dest_dir``.
    """
    exercise = get_exercise(exercise_id)
    dest_dir = Path(dest_dir)
    if dest_dir.is_symlink() and not dest_dir.exists():
        raise ValueError(f"dest_dir: {dest_dir} is a dangling symbolic link "
                         f"(to {os.readlink(dest_dir)}); give a folder")
    if dest_dir.exists() and not dest_dir.is_dir():
        raise ValueError(f"dest_dir: expected a folder, got the file {dest_dir}")
    target = dest_dir / exercise.student_filename
    if target.is_symlink():
        raise ValueError(f"dest_dir: {target} is a symbolic link (to {os.readlink(target)}); "
                         "not writing through it (remove it or choose another folder)")
    if target.exists():
        raise ValueError(f"dest_dir: {target} already exists; not overwriting a student's work "
                         "(move it away or choose another folder)")
    dest_dir.mkdir(parents=True, exist_ok=True)
    if target.resolve().parent != dest_dir.resolve():
        raise ValueError(f"dest_dir: {target} resolves to {target.resolve()}, outside {dest_dir}")
    with open(target, "xb") as out:  # O_EXCL: fails on a link or file made since the checks
        out.write(exercise.stub_path.read_bytes())
    return target


class ExerciseTimeout(TimeoutError):
    """An exercise's tests did not finish within the time limit (and were stopped)."""


def check_exercise(exercise_id: str, student_dir: str | os.PathLike, *,
                   pytest_args: Sequence[str] = (),
                   timeout_s: float | None = DEFAULT_TIMEOUT_S) -> int:
    """Grade the student's ``student_dir/<id>.py`` with the exercise's tests.

    Runs pytest in a child process (:func:`~probrob.exercises.runner.run_pytest`) on the
    exercise's test file with ``--probrob-impl=student --probrob-student-dir=student_dir``
    and, as the class grader does, no pytest plugin but probrob's
    and returns its exit code (0 when every test passes, 1 when some fail; see
    ``pytest.ExitCode``); its report is copied to ``sys.stdout`` as it comes, followed by a
    line with the points ``probrob exercise grade`` gives this file (the same tests, the
    same seeds, the same probe plugin), the digest of the tests and probrob's version.

    Parameters
    ----------
    exercise_id : str
    student_dir : path-like
        The folder ``start_exercise`` copied the stub into.
    pytest_args : sequence of str, optional
        Extra pytest arguments, e.g. ``("-q",)`` or ``("-x",)``.
    timeout_s : float or None, default 60
        Wall-clock limit of the whole check in seconds (None: none). At the limit the tests
        are stopped (the child and everything it started are killed).

    Raises
    ------
    ValueError
        If the id is unknown, ``student_dir/<id>.py`` does not exist, or ``timeout_s`` is
        not a positive number.
    ExerciseTimeout
        If the tests ran past ``timeout_s`` (a solution that loops forever).
    """
    exercise = get_exercise(exercise_id)
    check_timeout(timeout_s)
    student_dir = Path(student_dir).resolve()
    student_file = student_dir / exercise.student_filename
    if not student_file.is_file():
        raise ValueError(f"student_dir: expected the file {student_file}; start the exercise "
                         f"with `probrob exercise start {exercise_id} {student_dir}`")
    args = [*map(str, exercise.test_paths), "--probrob-impl=student",
            f"--probrob-student-dir={student_dir}", "-p", "no:cacheprovider",
            f"--rootdir={exercise.folder}",
            # with an editable install probrob may be imported before pytest starts, so the
            # entry-point plugin's package cannot be assertion-rewritten (the test file is)
            "-W", "ignore:Module already imported:pytest.PytestAssertRewriteWarning",
            *pytest_args]
    from probrob.exercises.grading import sandbox

    # as a graded run: no pytest plugins but probrob's (autoloading off, so the plugin is
    # named with -p; some installed plugins take seconds to load), the same hash seed
    args[:0] = ["-p", "probrob.testing.plugin"]
    env = {**os.environ, "PYTHONHASHSEED": sandbox.RUN_ENV["PYTHONHASHSEED"],
           "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}
    with tempfile.TemporaryDirectory(prefix="probrob-check-") as tmp:
        log = Path(tmp) / "log.jsonl"
        args += ["-p", sandbox.PROBE, f"--probrob-grade-log={log}", "--probrob-shortcuts=report"]
        run = run_pytest(args, timeout_s=timeout_s, echo=sys.stdout, env=env)
        if run.timed_out:
            raise ExerciseTimeout(f"exercise {exercise_id}: the tests of {student_file} did not "
                                  f"finish within {timeout_s:g} s and were stopped (does the "
                                  "solution loop forever?)")
        sys.stdout.write(sandbox.points_line(exercise, student_dir, log, run) + "\n")
    return run.exit_code
