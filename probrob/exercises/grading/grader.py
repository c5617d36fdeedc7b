"""Grade a class: every (student, exercise) in its own process, results kept as they come.

:func:`grade_class` finds the students (:mod:`~probrob.exercises.grading.submissions`),
runs every exercise's tests once on its reference (they must all pass: the points possible
and the digest come from that run), then grades the (student, exercise) pairs on ``jobs``
local workers (threads, each driving a warm fork server) or on a Dask cluster, appending
every outcome to ``DIR/results.jsonl`` as it arrives. With ``resume`` the pairs already in
that file (graded with the same tests) are kept. Then the reports are written from the file
(:mod:`~probrob.exercises.grading.outputs`, :mod:`~probrob.exercises.grading.report`).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

from probrob.exercises.catalog import Exercise, exercises_with
from probrob.exercises.grading import sandbox
from probrob.exercises.grading.results import Outcome, ResultsFile, tests_digest, versions
from probrob.exercises.grading.submissions import Student, find_submissions
from probrob.exercises.runner import DEFAULT_TIMEOUT_S, check_timeout

__all__ = ["ExerciseInfo", "ClassGrades", "reference_info", "select_exercises", "grade_class",
           "DEFAULT_MEMORY_MB"]

#: The default memory limit of one graded run: megabytes of address space beyond what the
#: process maps when pytest starts (with numpy and scipy about 350 MB; with every built-in
#: exercise's imports, as a fork server has them, about 1 GB).
DEFAULT_MEMORY_MB = 2048.0


@dataclass(frozen=True)
class ExerciseInfo:
    """An exercise as graded: its tests with their points, the points possible, the digest."""

    exercise: Exercise
    tests: tuple[dict, ...]
    digest: str

    @property
    def max_points(self) -> float:
        return float(sum(t["points"] for t in self.tests))

    def as_dict(self) -> dict:
        return {"title": self.exercise.title, "origin": self.exercise.origin,
                "digest": self.digest, "max_points": self.max_points, "tests": list(self.tests)}


@dataclass(frozen=True)
class ClassGrades:
    """What :func:`grade_class` returns: the students, the exercises and every outcome."""

    students: tuple[Student, ...]
    exercises: tuple[ExerciseInfo, ...]
    outcomes: tuple[Outcome, ...]
    out_dir: Path
    settings: dict


def reference_info(exercise: Exercise, *, timeout_s: float | None = DEFAULT_TIMEOUT_S,
                   preload: Sequence[str] = (), warm: bool = True) -> ExerciseInfo:
    """Run ``exercise``'s tests on its reference: its tests and points, and its digest.

    Raises
    ------
    ValueError
        If a test fails on the reference (the tests, not the students, need fixing) or
        none is collected.
    """
    info = ExerciseInfo(exercise, (), tests_digest(exercise))
    task = sandbox.GradeTask("(reference)", exercise, exercise.folder, (), info.digest,
                             timeout_s=timeout_s, memory_mb=None, warm=warm, preload=tuple(preload))
    scratch = Path(tempfile.mkdtemp(prefix=f"reference-{exercise.id}-"))
    try:
        log = scratch / "log.jsonl"
        args = sandbox.pytest_args(exercise, None, log, impl="reference")
        run = sandbox.run_in_child(task, args, scratch)
        events = sandbox.read_log(log)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    outcome = sandbox.outcome_from_log(task, events, exit_code=run.exit_code,
                                       timed_out=run.timed_out, elapsed_s=run.elapsed_s,
                                       output=run.output, output_bytes=run.output_bytes)
    bad = [t.name for t in outcome.tests if t.outcome != "passed"]
    if outcome.status != "passed" or bad or not outcome.tests:
        detail = ", ".join(bad[:5]) or outcome.message or run.output.strip()[-300:]
        raise ValueError(f"exercise {exercise.id}: its tests do not pass on the reference "
                         f"{exercise.reference} ({detail})")
    tests = tuple(next(e for e in events if e["event"] == "collected")["tests"])
    return ExerciseInfo(exercise, tests, info.digest)


def select_exercises(ids: Sequence[str] | None, students: Sequence[Student],
                     exercises_dirs: Sequence[str | os.PathLike] = ()) -> list[Exercise]:
    """The exercises named by ``ids``, else every known exercise some student submitted.

    Raises
    ------
    ValueError
        If an id is unknown, or no exercise is named and no submitted file is one.
    """
    known = {ex.id: ex for ex in exercises_with(exercises_dirs)}
    if ids:
        unknown = [i for i in ids if i not in known]
        if unknown:
            raise ValueError(f"exercises: unknown {', '.join(unknown)}; expected some of "
                             f"{', '.join(known)}")
        return [known[i] for i in ids]
    submitted = {p.name for s in students for p in s.folder.iterdir() if p.is_file()}
    chosen = [ex for ex in known.values() if ex.student_filename in submitted]
    if not chosen:
        raise ValueError("exercises: no submitted file is named after an exercise "
                         "(<exercise id>.py); name them with --exercises")
    return chosen


def _check_jobs(jobs: int) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs == 0 or jobs < -1:
        raise ValueError(f"jobs: expected a positive number of workers or -1 (all cores), got {jobs!r}")
    return os.cpu_count() or 1 if jobs == -1 else jobs


def _run_local(tasks: list[sandbox.GradeTask], jobs: int) -> Iterator[Outcome]:
    from probrob.exercises.grading.forkserver import close_all

    try:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            for future in as_completed([pool.submit(sandbox.grade_one, t) for t in tasks]):
                yield future.result()
    finally:
        close_all()


def _run_dask(tasks: list[sandbox.GradeTask], address: str) -> Iterator[Outcome]:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError as exc:                              # pragma: no cover - extra missing
        raise ImportError("dask_scheduler: needs dask.distributed (pip install 'probrob[dask]')") from exc
    with Client(address) as client:
        futures = [client.submit(sandbox.grade_one, t, pure=False) for t in tasks]
        for future in dask_completed(futures):
            yield future.result()


def grade_class(submissions: str | os.PathLike, out_dir: str | os.PathLike, *,
                exercises: Sequence[str] | None = None,
                exercises_dirs: Sequence[str | os.PathLike] = (), layout: str = "auto",
                jobs: int = 1, dask_scheduler: str | None = None,
                timeout_s: float | None = DEFAULT_TIMEOUT_S,
                memory_mb: float | None = DEFAULT_MEMORY_MB, resume: bool = False,
                warm: bool = True, write_reports: bool = True,
                on_outcome: Callable[[Outcome], None] | None = None) -> ClassGrades:
    """Grade every student of ``submissions`` on the exercises; write ``out_dir``.

    Parameters
    ----------
    submissions : path-like
        A folder or zip in one of :data:`~probrob.exercises.grading.submissions.LAYOUTS`.
    out_dir : path-like
        Where ``results.jsonl`` and the reports go.
    exercises : sequence of str, optional
        Exercise ids (default: every exercise some student submitted a file for).
    exercises_dirs : sequence of path-like
        Folders of an instructor's own exercise folders, beside the installed ones.
    jobs : int
        Local workers (-1: one per core); ignored with ``dask_scheduler``.
    dask_scheduler : str, optional
        Address of a Dask scheduler; its workers must see the same paths (a shared file
        system).
    timeout_s, memory_mb : float or None
        Wall-clock limit (seconds) and address-space limit (MB) of one (student, exercise).
    resume : bool
        Keep the outcomes already in ``out_dir/results.jsonl`` (graded with the same tests).
    warm : bool
        Fork each run from a server that has imported pytest and numpy (fast); else start
        ``python -m pytest`` for each (the way ``check`` does).
    on_outcome : callable, optional
        Called with every outcome as it arrives (a progress bar).

    Raises
    ------
    ValueError
        For a bad argument, an unknown exercise, a folder that holds results without
        ``resume``, or an exercise whose tests fail on its reference.
    """
    check_timeout(timeout_s)
    if memory_mb is not None and not (isinstance(memory_mb, (int, float)) and memory_mb >= 100):
        raise ValueError(f"memory_mb: expected at least 100 MB (beyond what pytest maps) or None, "
                         f"got {memory_mb!r}")
    jobs = _check_jobs(jobs)
    out = Path(out_dir).resolve()               # the children run in their scratch folders
    submissions = Path(submissions).resolve()
    exercises_dirs = [Path(d).resolve() for d in exercises_dirs]
    results = ResultsFile(out)
    if results.path.is_file() and not resume:
        results.start(resume=False)                         # raises: never overwrite grades
    students = find_submissions(submissions, out / ".work", layout)
    chosen = select_exercises(exercises, students, exercises_dirs)
    preload = sandbox.preload_modules(chosen) if warm else ()
    try:
        infos = [reference_info(ex, timeout_s=timeout_s, preload=preload, warm=warm) for ex in chosen]
    finally:
        if warm:
            from probrob.exercises.grading.forkserver import close_all

            close_all()
    settings = _settings(students, infos, timeout_s, memory_mb, layout)
    kept = {o.key: o for o in results.start(resume)}
    digests = {i.exercise.id: i.digest for i in infos}
    done = {k: o for k, o in kept.items() if digests.get(k[1]) == o.digest}
    (out / "grading.json").write_text(json.dumps(settings, indent=2), encoding="utf-8")
    scratch_root = out / ".work" / "scratch"
    scratch_root.mkdir(parents=True, exist_ok=True)
    tasks = [sandbox.GradeTask(s.id, i.exercise, s.folder, i.tests, i.digest, timeout_s=timeout_s,
                               memory_mb=memory_mb, warm=warm, preload=preload,
                               scratch_root=scratch_root)
             for s in students for i in infos if (s.id, i.exercise.id) not in done]
    stream = _run_dask(tasks, dask_scheduler) if dask_scheduler else _run_local(tasks, jobs)
    outcomes = dict(done)
    for outcome in stream:
        results.append([outcome])
        outcomes[outcome.key] = outcome
        if on_outcome is not None:
            on_outcome(outcome)
    order = {(s.id, i.exercise.id): n for n, (s, i) in
             enumerate((s, i) for s in students for i in infos)}
    ordered = tuple(sorted((o for k, o in outcomes.items() if k in order), key=lambda o: order[o.key]))
    grades = ClassGrades(tuple(students), tuple(infos), ordered, out, settings)
    if write_reports:
        from probrob.exercises.grading import outputs, report

        outputs.write_all(grades)
        report.write_report(grades)
    return grades


def _settings(students: Sequence[Student], infos: Sequence[ExerciseInfo], timeout_s: float | None,
              memory_mb: float | None, layout: str) -> dict:
    return {"versions": versions(), "timeout_s": timeout_s, "memory_mb": memory_mb,
            "layout": layout, "students": [{"id": s.id, "name": s.name, **s.meta} for s in students],
            "exercises": {i.exercise.id: i.as_dict() for i in infos}}
