"""The synthetic class, graded once for the module's tests (about a minute on 2 cores)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import classroom  # noqa: E402
from classroom import EXERCISES, MEMORY_MB, TIMEOUT_S  # noqa: E402


@pytest.fixture(scope="session")
def course(tmp_path_factory):
    """The instructor's exercise folder (``probrob exercise new weighted_mean``) and the class."""
    from click.testing import CliRunner

    from probrob.cli import main

    root = tmp_path_factory.mktemp("course")
    result = CliRunner().invoke(main, ["exercise", "new", "weighted_mean",
                                       "--exercises-dir", str(root / "exercises")])
    assert result.exit_code == 0, result.output
    escape = root / "outside" / "escaped.txt"
    escape.parent.mkdir()
    students = classroom.write_class(root / "class", str(escape))
    return {"root": root, "exercises_dir": root / "exercises", "class": root / "class",
            "escape": escape, "students": students}


@pytest.fixture(scope="session")
def graded(course):
    from probrob.exercises.grading.grader import grade_class

    out = course["root"] / "out"
    grades = grade_class(course["class"], out, exercises=EXERCISES,
                         exercises_dirs=[course["exercises_dir"]], jobs=2, timeout_s=TIMEOUT_S,
                         memory_mb=MEMORY_MB)
    return grades
