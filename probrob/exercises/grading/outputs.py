"""The grade files of a class: grades.csv, Canvas's and Moodle's imports, Gradescope, feedback.

Formats followed:

* **Canvas** gradebook import (Canvas Instructor Guide, "How do I import grades in the
  Gradebook?"): the columns ``Student, ID, SIS User ID, SIS Login ID, Section``, then one
  column per assignment, and a second row ``Points Possible`` with each assignment's
  points. Canvas matches a student by ``ID`` (the Canvas user id, known from a Canvas
  download), else by ``SIS User ID`` or ``SIS Login ID`` (a folder layout's folder name goes
  in ``SIS Login ID``). A column whose name is not an assignment's creates one.
* **Moodle** gradebook import (MoodleDocs, "Grade import", CSV file): one identifier column
  (``ID number``, mapped to the user field of the same name, or to the username) and one
  column per grade item; plus, for a Moodle download, the assignment's offline grading
  worksheet (``mod/assign/feedback/offline``, ``importgradeslib.php``: the columns
  ``Identifier`` = ``Participant {id}``, ``Grade`` and ``Last modified (grade)`` are required).
* **Gradescope** autograder results (Gradescope Autograder Documentation,
  "Autograder Specifications", https://gradescope-autograders.readthedocs.io/en/latest/specs/):
  ``score``, ``execution_time`` (s), ``output``, ``visibility``, ``stdout_visibility`` and
  ``tests``, each with ``name``, ``score``, ``max_score``, ``status``, ``output``, ``tags``,
  ``visibility``.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path
from typing import Any

from probrob.exercises.grading.results import Outcome

__all__ = ["CANVAS_COLUMNS", "MOODLE_WORKSHEET_COLUMNS", "GRADESCOPE_TOP", "GRADESCOPE_TEST",
           "gradescope_results", "feedback_markdown", "write_all"]

GRADES_COLUMNS = ("student", "name", "exercise", "points", "max", "status", "message")
CANVAS_COLUMNS = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")
MOODLE_WORKSHEET_COLUMNS = ("Identifier", "Full name", "Email address", "Status", "Grade",
                            "Maximum Grade", "Grade can be changed", "Last modified (submission)",
                            "Last modified (grade)", "Feedback comments")
#: The fields of a Gradescope results.json written here, top level and per test.
GRADESCOPE_TOP = ("score", "execution_time", "output", "visibility", "stdout_visibility", "tests")
GRADESCOPE_TEST = ("name", "score", "max_score", "status", "output", "tags", "visibility")


def _num(x: float) -> str:
    return f"{x:g}"


def _write_csv(path: Path, header: tuple[str, ...] | list[str], rows: list[list[Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def _by_student(grades: Any) -> dict[str, dict[str, Outcome]]:
    table: dict[str, dict[str, Outcome]] = {s.id: {} for s in grades.students}
    for o in grades.outcomes:
        table.setdefault(o.student, {})[o.exercise] = o
    return table


def _test_output(test: Any) -> str:
    parts = []
    if test.outcome != "passed":
        parts.append(f"{test.outcome}" + (f": {test.hint}" if test.hint else ""))
        if test.message:
            parts.append(test.message)
    return "\n".join(parts)


def gradescope_results(outcomes: list[Outcome], execution_time: float | None = None) -> dict:
    """One submission's Gradescope ``results.json`` from its outcomes (one per exercise)."""
    tests = []
    lines = []
    for o in outcomes:
        lines.append(f"{o.exercise}: {_num(o.points)}/{_num(o.max_points)} ({o.status})"
                     + (f" - {o.message}" if o.message else ""))
        for t in o.tests:
            tests.append({"name": f"{o.exercise}: {t.name}", "score": t.points,
                          "max_score": t.max_points,
                          "status": "passed" if t.outcome == "passed" and t.points == t.max_points
                          else "failed",
                          "output": _test_output(t) or (o.message if o.status == "shortcut" else ""),
                          "tags": [o.exercise], "visibility": "visible"})
    seconds = sum(o.elapsed_s for o in outcomes) if execution_time is None else execution_time
    return {"score": float(sum(o.points for o in outcomes)), "execution_time": int(round(seconds)),
            "output": "\n".join(lines), "visibility": "visible", "stdout_visibility": "hidden",
            "tests": tests}


def feedback_markdown(name: str, outcomes: list[Outcome], infos: dict[str, Any]) -> str:
    """A student's feedback: the points per exercise, then what failed with its hint."""
    total = sum(o.points for o in outcomes)
    possible = sum(o.max_points for o in outcomes)
    lines = [f"# Feedback for {name}", "", f"Total: {_num(total)} / {_num(possible)} points.", "",
             "| exercise | points | status |", "| --- | ---: | --- |"]
    lines += [f"| {o.exercise} | {_num(o.points)} / {_num(o.max_points)} | {o.status} |"
              for o in outcomes]
    for o in outcomes:
        lines += ["", f"## {o.exercise}: {_num(o.points)} / {_num(o.max_points)}", ""]
        info = infos.get(o.exercise)
        if info is not None:
            lines.append(f"Tests digest `{info.digest[:16]}` (run `probrob exercise check "
                         f"{o.exercise} DIR` for the same tests and seeds).")
            lines.append("")
        if o.message:
            lines += [f"**{o.status}**: {o.message}", ""]
        failed = [t for t in o.tests if t.outcome not in ("passed", "not_run")]
        not_run = sum(1 for t in o.tests if t.outcome == "not_run")
        if not_run:
            lines += [f"{not_run} of {len(o.tests)} tests did not run.", ""]
        if not failed:
            lines.append("Every test passed." if o.status == "passed" else "")
            continue
        for t in failed:
            hint = f": {t.hint}" if t.hint else ""
            lines.append(f"- `{t.name}` ({_num(t.max_points)} points) {t.outcome}{hint}")
            if t.message:
                lines += ["", "  ```", *("  " + m for m in t.message.strip().splitlines()[-12:]),
                          "  ```"]
    return "\n".join(lines).rstrip() + "\n"


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "student"


def write_all(grades: Any) -> dict[str, Path]:
    """Write every grade file of ``grades`` (a :class:`ClassGrades`) into its ``out_dir``."""
    out = Path(grades.out_dir)
    infos = {i.exercise.id: i for i in grades.exercises}
    ids = list(infos)
    table = _by_student(grades)
    written: dict[str, Path] = {}
    _write_csv(out / "grades.csv", GRADES_COLUMNS,
               [[o.student, next((s.name for s in grades.students if s.id == o.student), o.student),
                 o.exercise, _num(o.points), _num(o.max_points), o.status, o.message]
                for o in grades.outcomes])
    written["grades"] = out / "grades.csv"

    rows = [["Points Possible", "", "", "", "", *(_num(infos[i].max_points) for i in ids)]]
    for s in grades.students:
        canvas_id = s.meta.get("canvas_user_id", "")
        rows.append([s.name, canvas_id, "", "" if canvas_id else s.id, "",
                     *(_num(table[s.id][i].points) if i in table[s.id] else "" for i in ids)])
    _write_csv(out / "canvas_gradebook.csv", [*CANVAS_COLUMNS, *ids], rows)
    written["canvas"] = out / "canvas_gradebook.csv"

    _write_csv(out / "moodle_gradebook.csv", ["ID number", "Full name", *ids],
               [[s.id, s.name, *(_num(table[s.id][i].points) if i in table[s.id] else "" for i in ids)]
                for s in grades.students])
    written["moodle"] = out / "moodle_gradebook.csv"
    now = time.strftime("%A, %d %B %Y, %I:%M %p")
    for i in ids:
        if not any("moodle_participant" in s.meta for s in grades.students):
            break
        _write_csv(out / "moodle" / f"{i}_grading_worksheet.csv", MOODLE_WORKSHEET_COLUMNS,
                   [[f"Participant {s.id}", s.name, "", table[s.id][i].status,
                     _num(table[s.id][i].points), _num(infos[i].max_points), "Yes", "", now,
                     table[s.id][i].message] for s in grades.students if i in table[s.id]])

    for s in grades.students:
        outcomes = [table[s.id][i] for i in ids if i in table[s.id]]
        folder = out / "gradescope" / _safe(s.id)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "results.json").write_text(json.dumps(gradescope_results(outcomes), indent=2),
                                             encoding="utf-8")
        feedback = out / "feedback" / f"{_safe(s.id)}.md"
        feedback.parent.mkdir(parents=True, exist_ok=True)
        feedback.write_text(feedback_markdown(s.name, outcomes, infos), encoding="utf-8")
    return written
