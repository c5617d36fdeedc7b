"""The instructor's commands: ``probrob exercise grade``, ``new`` and ``gradescope-bundle``.

:func:`add_commands` registers them on the ``probrob exercise`` group (``probrob.cli``
passes its one-line-error decorator, so errors read the same as every other command's).
"""

from __future__ import annotations

import sys
from typing import Any, Callable

import click

__all__ = ["add_commands"]

_EXERCISES_DIR = click.option(
    "--exercises-dir", "exercises_dirs", multiple=True, type=click.Path(file_okay=False, exists=True),
    help="A folder of your own exercise folders (repeatable), beside the installed ones.")


def _names(values: tuple[str, ...]) -> list[str]:
    return [n.strip() for v in values for n in v.split(",") if n.strip()]


def _echo_outcome(outcome: Any) -> None:
    """One line per graded (student, exercise), on stderr, as it arrives."""
    click.echo(f"{outcome.student} {outcome.exercise}: {outcome.points:g}/{outcome.max_points:g} "
               f"{outcome.status}", err=True)


def add_commands(group: click.Group, one_line_errors: Callable) -> None:
    """Register ``grade``, ``new`` and ``gradescope-bundle`` on ``group``."""

    @group.command("grade", short_help="Grade a class's submissions (LMS and Gradescope files).")
    @click.argument("submissions", type=click.Path(exists=True))
    @click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
                  help="Folder for results.jsonl, grades.csv, the LMS files, feedback and report.")
    @click.option("--exercises", "-x", multiple=True,
                  help="Exercise ids, comma-separated or repeated (default: those submitted).")
    @_EXERCISES_DIR
    @click.option("--layout", type=click.Choice(["auto", "folders", "canvas", "moodle"]),
                  default="auto", show_default=True, help="How SUBMISSIONS is laid out.")
    @click.option("--jobs", "-j", type=int, default=1, show_default=True,
                  help="Parallel graders (-1: one per core).")
    @click.option("--dask-scheduler", metavar="ADDRESS", default=None,
                  help="Grade on this Dask cluster (its workers must see the same paths).")
    @click.option("--timeout", "timeout_s", type=float, default=60.0, show_default=True,
                  help="Wall-clock limit of one (student, exercise), seconds.")
    @click.option("--memory", "memory_mb", type=float, default=2048.0, show_default=True,
                  help="Address-space limit of one (student, exercise), MB.")
    @click.option("--resume", is_flag=True, help="Continue the grading already in --out.")
    @click.option("--cold", is_flag=True,
                  help="Start a fresh Python for every run instead of forking a warm one.")
    @click.option("--quiet", "-q", is_flag=True, help="No line per graded (student, exercise).")
    @one_line_errors
    def grade_cmd(submissions: str, out_dir: str, exercises: tuple[str, ...],
                  exercises_dirs: tuple[str, ...], layout: str, jobs: int,
                  dask_scheduler: str | None, timeout_s: float, memory_mb: float, resume: bool,
                  cold: bool, quiet: bool) -> None:
        """Grade every student in SUBMISSIONS (a folder per student, or a Canvas or Moodle
        download, folder or zip) on the exercises; write the grades to --out."""
        from probrob.exercises.grading.grader import grade_class
        from probrob.exercises.runner import check_timeout

        check_timeout(timeout_s, "--timeout")
        grades = grade_class(submissions, out_dir, exercises=_names(exercises) or None,
                             exercises_dirs=exercises_dirs, layout=layout, jobs=jobs,
                             dask_scheduler=dask_scheduler, timeout_s=timeout_s,
                             memory_mb=memory_mb, resume=resume, warm=not cold,
                             on_outcome=None if quiet else _echo_outcome)
        total = sum(i.max_points for i in grades.exercises)
        mean = sum(o.points for o in grades.outcomes) / max(1, len(grades.students))
        click.echo(f"graded {len(grades.students)} students x {len(grades.exercises)} exercises: "
                   f"mean {mean:.1f}/{total:g} points; report in {out_dir}/report.md")

    @group.command("new", short_help="Scaffold a new exercise folder.")
    @click.argument("exercise_id", metavar="ID")
    @click.option("--exercises-dir", "exercises_dir", default=".", show_default=True,
                  type=click.Path(file_okay=False), help="Where to put the folder ID/.")
    @click.option("--function", default=None, help="The function students write (default: ID).")
    @click.option("--title", default=None, help="One line for `probrob exercise list`.")
    @one_line_errors
    def new_cmd(exercise_id: str, exercises_dir: str, function: str | None, title: str | None) -> None:
        """Write the folder of a new exercise ID: exercise.toml, stub.py, reference.py, tests."""
        from probrob.exercises.grading.scaffold import new_exercise

        folder = new_exercise(exercise_id, exercises_dir, function=function, title=title)
        click.echo(f"wrote {folder}/ (exercise.toml, stub.py, reference.py, test_{exercise_id}.py); "
                   f"grade with --exercises-dir {exercises_dir}")

    @group.command("gradescope-bundle", short_help="Build a Gradescope autograder zip.")
    @click.option("--exercises", "-x", multiple=True, required=True,
                  help="Exercise ids, comma-separated or repeated.")
    @_EXERCISES_DIR
    @click.option("--out", "out_zip", required=True, type=click.Path(dir_okay=False),
                  help="The zip to write (autograder.zip).")
    @click.option("--requirement", default=None,
                  help="What setup.sh pip-installs (default: probrob==this version).")
    @click.option("--wheel", default=None, type=click.Path(dir_okay=False, exists=True),
                  help="A probrob wheel to ship in the zip and install.")
    @click.option("--timeout", "timeout_s", type=float, default=60.0, show_default=True)
    @click.option("--memory", "memory_mb", type=float, default=2048.0, show_default=True)
    @one_line_errors
    def bundle_cmd(exercises: tuple[str, ...], exercises_dirs: tuple[str, ...], out_zip: str,
                   requirement: str | None, wheel: str | None, timeout_s: float,
                   memory_mb: float) -> None:
        """Write a Gradescope autograder zip (setup.sh, run_autograder) for the exercises."""
        from probrob.exercises.grading.gradescope import build_bundle

        path = build_bundle(_names(exercises), out_zip, exercises_dirs=exercises_dirs,
                            requirement=requirement, wheel=wheel, timeout_s=timeout_s,
                            memory_mb=memory_mb)
        click.echo(f"wrote {path}; upload it as the assignment's autograder on Gradescope",
                   file=sys.stdout)
