"""probrob exercise grade on a synthetic class: statuses, points, files, report, resume."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from classroom import EXERCISES, MEMORY_MB, TIMEOUT_S

ROOT = Path(__file__).resolve().parents[2]
B, S, W = EXERCISES
MAX = {B: 18.0, S: 15.0, W: 8.0}     # tests of bayes_update and error_split; weighted_mean: 2 + 6

#: (status, points) of every submitted (student, exercise); the rest is missing_file, 0.
EXPECTED = {
    ("s01_correct", B): ("passed", 18), ("s01_correct", S): ("passed", 15),
    ("s01_correct", W): ("passed", 8),
    # not normalised: shape, bad input and the -inf cell pass; normalisation and agreement fail
    ("s02_bayes_unnormalised", B): ("partial", 8),
    ("s03_bayes_off_by_one", B): ("partial", 10),
    # population std: agreement with ddof=1 fails; rms, bias, types, bad input pass
    ("s04_split_population", S): ("partial", 11),
    ("s05_split_off_by_one", S): ("partial", 9),
    # the sum not divided: only the bad-input tests pass
    ("s06_wmean_unnormalised", W): ("partial", 3),
    ("s07_wmean_off_by_one", W): ("partial", 4),
    ("s08_loop", B): ("timeout", 0),
    # the bad-input tests raise before the allocation loop, so they pass
    ("s09_memory_bomb", B): ("memory", 6),
    ("s10_segfault", B): ("crashed", 0),
    ("s11_syntax_error", B): ("syntax_error", 0),
    ("s12_missing_function", B): ("missing_function", 0),
    ("s14_loud", B): ("passed", 18),
    ("s15_imports_reference", B): ("shortcut", 0),
    ("s16_calls_reference", B): ("shortcut", 0),
    ("s17_reads_tests", B): ("shortcut", 0),
    ("s18_writes_outside", B): ("shortcut", 0),
}


def _expected(student, exercise):
    return EXPECTED.get((student, exercise), ("missing_file", 0))


def test_every_student_gets_the_expected_status_and_points(graded, course):
    assert len(course["students"]) >= 12
    assert {i.exercise.id: i.max_points for i in graded.exercises} == MAX
    got = {(o.student, o.exercise): (o.status, o.points) for o in graded.outcomes}
    want = {(s, e): _expected(s, e) for s in course["students"] for e in EXERCISES}
    assert got == want
    for o in graded.outcomes:
        assert o.max_points == MAX[o.exercise]
        assert o.points == sum(t.points for t in o.tests)


def test_stopped_runs_say_why(graded):
    by = {(o.student, o.exercise): o for o in graded.outcomes}
    assert f"within {TIMEOUT_S:g} s" in by["s08_loop", B].message
    assert "SIGSEGV (segmentation fault) during" in by["s10_segfault", B].message
    assert f"MemoryError (limit {MEMORY_MB:g} MB)" in by["s09_memory_bomb", B].message
    assert "SyntaxError" in by["s11_syntax_error", B].message
    assert "defines no function discrete_bayes_update()" in by["s12_missing_function", B].message
    assert "scratch" not in by["s12_missing_function", B].message   # the file, not the copy
    assert by["s08_loop", B].elapsed_s < TIMEOUT_S + 10


def test_shortcuts_are_named_and_refused(graded, course):
    by = {(o.student, o.exercise): o for o in graded.outcomes}
    assert "imports the reference kernel probrob.corridor.kernels:discrete_bayes_update" in \
        by["s15_imports_reference", B].message
    assert "called the reference kernel" in by["s16_calls_reference", B].message
    assert "read the exercise's tests" in by["s17_reads_tests", B].message
    assert "wrote outside its folder" in by["s18_writes_outside", B].message
    assert not course["escape"].exists(), "the write outside the student's folder went through"


def test_output_is_capped(graded):
    lines = (graded.out_dir / "results.jsonl").read_text().splitlines()
    loud = [json.loads(line) for line in lines if '"s14_loud"' in line and f'"{B}"' in line]
    assert loud and loud[-1]["status"] == "passed"
    assert max(map(len, lines)) < 100_000, "a record carries the student's megabytes of output"


def _report_rates(text: str) -> dict[tuple[str, str], float]:
    rates, exercise = {}, None
    for line in text.splitlines():
        if line.startswith("### "):
            exercise = line[4:].strip()
        m = re.match(r"\| (test_\S+) \| [\d.]+ \| (\d+)% \|", line)
        if m and exercise:
            rates[exercise, m[1]] = float(m[2])
    return rates


def test_report_pass_rates_match_the_outcomes(graded):
    text = (graded.out_dir / "report.md").read_text()
    rates = _report_rates(text)
    assert len(rates) == sum(len(i.tests) for i in graded.exercises)
    for (exercise, test), rate in rates.items():
        ran = [o for o in graded.outcomes if o.exercise == exercise and o.status != "missing_file"]
        passed = sum(1 for o in ran for t in o.tests if t.name == test and t.outcome == "passed"
                     and t.points > 0)
        assert rate == round(100 * passed / len(ran)), (exercise, test)
    # by hand: three students submitted weighted_mean and only the correct one agrees
    assert rates[W, "test_agrees_with_the_reference"] == 33
    assert (graded.out_dir / "report.png").stat().st_size > 5000
    assert "s08_loop / bayes_update: **timeout**" in text
    assert "tests digest" in text and graded.settings["versions"]["probrob"] in text


def _rows(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def test_csv_files_parse_with_the_right_columns(graded, course):
    out = graded.out_dir
    grades = _rows(out / "grades.csv")
    assert grades[0] == ["student", "name", "exercise", "points", "max", "status", "message"]
    assert len(grades) == 1 + len(course["students"]) * len(EXERCISES)
    for student, _, exercise, points, max_points, status, _ in grades[1:]:
        assert (status, float(points)) == _expected(student, exercise)
        assert float(max_points) == MAX[exercise]
    canvas = _rows(out / "canvas_gradebook.csv")
    assert canvas[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", *EXERCISES]
    assert canvas[1] == ["Points Possible", "", "", "", "", "18", "15", "8"]
    assert [r[3] for r in canvas[2:]] == course["students"]
    for row in canvas[2:]:
        assert [float(v) for v in row[5:]] == [_expected(row[3], e)[1] for e in EXERCISES]
    moodle = _rows(out / "moodle_gradebook.csv")
    assert moodle[0] == ["ID number", "Full name", *EXERCISES]
    assert [r[0] for r in moodle[1:]] == course["students"]


GRADESCOPE_VISIBILITY = {"hidden", "after_due_date", "after_published", "visible"}


def validate_gradescope(doc: dict) -> None:
    """The fields and types of Gradescope's results.json ("Autograder Specifications")."""
    allowed = {"score", "execution_time", "output", "output_format", "test_output_format",
               "test_name_format", "visibility", "stdout_visibility", "extra_data", "tests",
               "leaderboard"}
    assert set(doc) <= allowed
    assert isinstance(doc["score"], float) and isinstance(doc["execution_time"], int)
    assert isinstance(doc["output"], str) and doc["visibility"] in GRADESCOPE_VISIBILITY
    assert doc["stdout_visibility"] in GRADESCOPE_VISIBILITY
    test_allowed = {"score", "max_score", "status", "name", "name_format", "number", "output",
                    "output_format", "tags", "visibility", "extra_data"}
    for test in doc["tests"]:
        assert set(test) <= test_allowed
        assert isinstance(test["name"], str) and isinstance(test["output"], str)
        assert isinstance(test["score"], float) and isinstance(test["max_score"], float)
        assert 0 <= test["score"] <= test["max_score"]
        assert test["status"] in ("passed", "failed") and test["visibility"] in GRADESCOPE_VISIBILITY
    assert doc["score"] == pytest.approx(sum(t["score"] for t in doc["tests"]))


def test_gradescope_results_follow_the_spec(graded, course):
    for student in course["students"]:
        doc = json.loads((graded.out_dir / "gradescope" / student / "results.json").read_text())
        validate_gradescope(doc)
        assert doc["score"] == sum(_expected(student, e)[1] for e in EXERCISES)
        assert sum(t["max_score"] for t in doc["tests"]) == sum(MAX.values())


def test_feedback_names_what_failed_with_the_hint(graded):
    text = (graded.out_dir / "feedback" / "s04_split_population.md").read_text()
    assert "error_split: 11 / 15" in text
    assert "`test_agrees_with_numpy`" in text
    assert "eq. (6) divides by n - 1" in text          # the test's own hint, in its message
    assert "Every test passed." in (graded.out_dir / "feedback" / "s01_correct.md").read_text()


def test_check_prints_the_instructors_points(graded, course, capsys):
    from probrob.exercises import check_exercise

    check_exercise(B, course["class"] / "s02_bayes_unnormalised", pytest_args=["-q"])
    out = capsys.readouterr().out
    points = {o.student: o.points for o in graded.outcomes if o.exercise == B}
    assert f"probrob: {points['s02_bayes_unnormalised']:g}/18 points (partial)" in out
    digest = next(i.digest for i in graded.exercises if i.exercise.id == B)
    assert digest[:16] in out


KILL_CLASS = ["s01_correct", "s02_bayes_unnormalised", "s03_bayes_off_by_one",
              "s04_split_population", "s05_split_off_by_one", "s06_wmean_unnormalised"]


def test_killing_the_grader_and_resuming_gives_the_same_grades(graded, course, tmp_path):
    import classroom

    from probrob.exercises.grading.grader import grade_class

    classroom.write_class(tmp_path / "class", str(course["escape"]), only=KILL_CLASS)
    out = tmp_path / "out"
    args = [sys.executable, "-m", "probrob.cli", "exercise", "grade", str(tmp_path / "class"),
            "--out", str(out), "-x", ",".join(EXERCISES), "--exercises-dir",
            str(course["exercises_dir"]), "--timeout", str(TIMEOUT_S), "-q"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(args, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if results.is_file() and len(results.read_text().splitlines()) >= 4:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the grader finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = len(results.read_text().splitlines())
    assert 4 <= kept < len(KILL_CLASS) * len(EXERCISES)
    assert not (out / "grades.csv").exists()
    with pytest.raises(ValueError, match="--resume"):
        grade_class(tmp_path / "class", out, exercises=EXERCISES,
                    exercises_dirs=[course["exercises_dir"]])
    resumed = grade_class(tmp_path / "class", out, exercises=EXERCISES,
                          exercises_dirs=[course["exercises_dir"]], timeout_s=TIMEOUT_S, resume=True)
    keys = [(r["student"], r["exercise"]) for r in map(json.loads, results.read_text().splitlines())]
    assert len(keys) == len(set(keys)) == len(KILL_CLASS) * len(EXERCISES), "a kept grade was redone"
    first = {(o.student, o.exercise): (o.status, o.points) for o in graded.outcomes
             if o.student in KILL_CLASS}
    assert {(o.student, o.exercise): (o.status, o.points) for o in resumed.outcomes} == first
    assert _rows(out / "grades.csv")[1:] == [r for r in _rows(graded.out_dir / "grades.csv")[1:]
                                              if r[0] in KILL_CLASS]
