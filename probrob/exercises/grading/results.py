"""What grading records: the outcome of one (student, exercise), and the file they go to.

Every outcome is appended to ``DIR/results.jsonl`` the moment it is known (one JSON object
per line, flushed and synced), so a grader that is stopped, killed or loses its machine
keeps every grade it had; ``--resume`` reads the file back and grades only what is missing
(or what was graded with other tests: the digest of the exercise's tests is part of each
record). Every other output (the CSVs, Gradescope files, feedback, report) is drawn from
this file.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable

__all__ = ["STATUSES", "TestResult", "Outcome", "tests_digest", "versions", "ResultsFile"]

#: Every status of a graded (student, exercise), with what it means.
STATUSES = {
    "passed": "every test passed",
    "partial": "some tests passed",
    "failed": "the tests ran and none passed",
    "timeout": "the tests ran past the time limit and were stopped",
    "crashed": "the tests' process died (a segmentation fault, a signal)",
    "memory": "the solution ran out of its memory limit (MemoryError)",
    "syntax_error": "the student's file does not compile",
    "missing_function": "the student's file defines no function of the exercise's name",
    "missing_file": "the submission has no file for the exercise",
    "import_error": "the student's file raises when it is imported",
    "shortcut": "the solution used the reference kernel, read the tests or wrote outside its folder",
    "error": "pytest itself failed (the exercise's tests, not the solution)",
}


@dataclass(frozen=True)
class TestResult:
    """One test of one graded run: its points earned of ``max_points``, and why not all."""

    id: str
    name: str
    points: float
    max_points: float
    outcome: str          # passed, failed, skipped, error, not_run
    message: str = ""
    hint: str = ""


@dataclass(frozen=True)
class Outcome:
    """The grade of one student for one exercise.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.
    points, max_points : float
        Points earned (partial credit: the sum over the passed tests) and possible.
    message : str
        Why the status, in one line (empty when the tests simply ran).
    tests : tuple of TestResult
    elapsed_s, tests_s : float
        Wall time of the run, and the tests' own time as pytest measured it.
    digest : str
        SHA-256 of the exercise's tests (:func:`tests_digest`).
    output : str
        The end of the run's output (pytest's report), for the instructor.
    """

    student: str
    exercise: str
    status: str
    points: float
    max_points: float
    message: str
    tests: tuple[TestResult, ...]
    elapsed_s: float
    tests_s: float
    digest: str
    output: str = ""
    meta: dict = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Outcome":
        tests = tuple(TestResult(**t) for t in data["tests"])
        return cls(**{**data, "tests": tests})

    @property
    def key(self) -> tuple[str, str]:
        return self.student, self.exercise


def versions() -> dict[str, str]:
    """The versions a grade depends on: probrob, pytest, numpy, scipy and Python."""
    import platform

    installed = {d.metadata["Name"].lower(): d.version for d in map(_distribution, _GRADED_WITH) if d}
    return {**{n: installed.get(n, "not installed") for n in _GRADED_WITH},
            "python": platform.python_version()}


_GRADED_WITH = ("probrob", "pytest", "numpy", "scipy")


def _distribution(name: str) -> Any:
    from importlib import metadata

    try:
        return metadata.distribution(name)
    except metadata.PackageNotFoundError:
        return None


def tests_digest(exercise: Any) -> str:
    """SHA-256 of the exercise's ``exercise.toml`` and test files (names and bytes).

    The same tests give the same digest on the student's machine and the instructor's, so a
    report that records it says which tests a grade came from.
    """
    h = hashlib.sha256()
    for path in (Path(exercise.folder) / "exercise.toml", *exercise.test_paths):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


class ResultsFile:
    """``results.jsonl``: outcomes appended as they come, read back for ``--resume``."""

    NAME = "results.jsonl"

    def __init__(self, out_dir: str | os.PathLike) -> None:
        self.path = Path(out_dir) / self.NAME

    def read(self) -> list[Outcome]:
        """Every complete record (a last line cut short by a kill is dropped); the latest
        record of a (student, exercise) wins."""
        if not self.path.is_file():
            return []
        latest: dict[tuple[str, str], Outcome] = {}
        for line in self.path.read_text(encoding="utf-8").splitlines():
            try:
                outcome = Outcome.from_dict(json.loads(line))
            except (json.JSONDecodeError, TypeError, KeyError):
                continue
            latest[outcome.key] = outcome
        return list(latest.values())

    def start(self, resume: bool) -> list[Outcome]:
        """Open for grading: the kept outcomes (with ``resume``), else refuse to overwrite.

        Raises
        ------
        ValueError
            If the folder already holds results and ``resume`` is false.
        """
        if self.path.is_file() and not resume:
            raise ValueError(f"out: {self.path.parent} already holds grading results; pass "
                             "--resume to continue them, or choose another folder")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        kept = self.read() if resume else []
        # rewrite without a cut last line, so appends start on a line of their own
        with open(self.path, "w", encoding="utf-8") as f:
            for outcome in kept:
                f.write(json.dumps(outcome.as_dict()) + "\n")
        return kept

    def append(self, outcomes: Iterable[Outcome]) -> None:
        with open(self.path, "a", encoding="utf-8") as f:
            for outcome in outcomes:
                f.write(json.dumps(outcome.as_dict()) + "\n")
            f.flush()
            os.fsync(f.fileno())
