"""The parts of grading on their own: LMS download layouts, the Gradescope bundle, ``new``,
the fork server's limits, per-test points, and bad arguments."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner

import classroom
from test_grade_class import validate_gradescope

from probrob.cli import main
from probrob.exercises.grading.submissions import find_submissions

ROOT = Path(__file__).resolve().parents[2]


def test_canvas_download_maps_files_to_students(tmp_path):
    down = tmp_path / "canvas"
    down.mkdir()
    (down / "smithjane_12345_67890_bayes_update.py").write_text("a = 1\n")
    (down / "smithjane_12345_67890_error_split-1.py").write_text("b = 2\n")    # uploaded again
    (down / "doejohn_LATE_555_777_bayes_update.py").write_text("c = 3\n")
    (down / "README.txt").write_text("not a submission")
    archive = tmp_path / "submissions.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for p in down.iterdir():
            zf.write(p, p.name)
    for source in (down, archive):
        students = find_submissions(source, tmp_path / f"work-{source.suffix or 'dir'}")
        assert [(s.id, s.name) for s in students] == [("12345", "smithjane"), ("555", "doejohn")]
        jane, john = students
        assert sorted(p.name for p in jane.folder.iterdir()) == ["bayes_update.py", "error_split.py"]
        assert (jane.folder / "error_split.py").read_text() == "b = 2\n"
        assert john.meta["late"] is True and jane.meta["canvas_user_id"] == "12345"


def test_moodle_download_maps_folders_to_participants(tmp_path):
    down = tmp_path / "moodle"
    (down / "Jane Smith_1043_assignsubmission_file_").mkdir(parents=True)
    (down / "Jane Smith_1043_assignsubmission_file_" / "bayes_update.py").write_text("a = 1\n")
    (down / "Jane Smith_1043_assignsubmission_onlinetext_").mkdir()
    (down / "Jane Smith_1043_assignsubmission_onlinetext_" / "onlinetext.html").write_text("<p/>")
    (down / "John Doe_987_assignsubmission_file_error_split.py").write_text("b = 2\n")  # flat
    students = find_submissions(down, tmp_path / "work")
    assert [(s.id, s.name) for s in students] == [("987", "John Doe"), ("1043", "Jane Smith")]
    assert sorted(p.name for p in students[1].folder.iterdir()) == ["bayes_update.py", "onlinetext.html"]
    assert (students[0].folder / "error_split.py").read_text() == "b = 2\n"
    with pytest.raises(ValueError, match="layout: expected one of"):
        find_submissions(down, tmp_path / "w2", layout="blackboard")
    with pytest.raises(ValueError, match="no student found"):
        find_submissions(tmp_path / "work" / "students" / "987", tmp_path / "w3", layout="canvas")


def test_moodle_worksheet_for_a_moodle_download(tmp_path, course):
    from probrob.exercises.grading.grader import grade_class
    from probrob.exercises.grading.outputs import MOODLE_WORKSHEET_COLUMNS

    folder = tmp_path / "moodle" / "Jane Smith_1043_assignsubmission_file_"
    folder.mkdir(parents=True)
    (folder / "weighted_mean.py").write_text(classroom.WMEAN_UNNORMALISED)
    grades = grade_class(tmp_path / "moodle", tmp_path / "out", exercises_dirs=[course["exercises_dir"]],
                         timeout_s=classroom.TIMEOUT_S)
    assert [(o.student, o.exercise, o.points) for o in grades.outcomes] == [("1043", "weighted_mean", 3)]
    import csv

    with open(tmp_path / "out" / "moodle" / "weighted_mean_grading_worksheet.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == MOODLE_WORKSHEET_COLUMNS
    assert rows[1][:2] == ["Participant 1043", "Jane Smith"] and rows[1][4:6] == ["3", "8"]


def test_gradescope_bundle_runs_as_gradescope_runs_it(tmp_path, course):
    bundle = tmp_path / "autograder.zip"
    result = CliRunner().invoke(main, ["exercise", "gradescope-bundle", "-x", "bayes_update,weighted_mean",
                                       "--exercises-dir", str(course["exercises_dir"]), "--out", str(bundle),
                                       "--timeout", "30"])
    assert result.exit_code == 0, result.output
    root = tmp_path / "autograder"
    with zipfile.ZipFile(bundle) as zf:
        names = zf.namelist()
        assert {"setup.sh", "run_autograder"} <= set(names)       # at the zip's root
        assert "exercises/weighted_mean/test_weighted_mean.py" in names
        assert not any(n.startswith("exercises/bayes_update") for n in names)   # comes with probrob
        zf.extractall(root / "source")
        mode = zf.getinfo("run_autograder").external_attr >> 16
    assert mode & stat.S_IXUSR
    assert "pip install" in (root / "source" / "setup.sh").read_text()
    submission = root / "submission" / "hw"                        # students upload folders too
    submission.mkdir(parents=True)
    (submission / "bayes_update.py").write_text(classroom.BAYES_OK)
    (submission / "weighted_mean.py").write_text(classroom.WMEAN_OFF_BY_ONE)
    env = {**os.environ, "AUTOGRADER_ROOT": str(root), "PROBROB_PYTHON": sys.executable,
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    subprocess.run(["bash", str(root / "source" / "run_autograder")], env=env, check=True,
                   timeout=300, capture_output=True)
    doc = json.loads((root / "results" / "results.json").read_text())
    validate_gradescope(doc)
    assert doc["score"] == 18 + 4
    assert len(doc["tests"]) == 18 + 7
    failed = [t for t in doc["tests"] if t["status"] == "failed"]
    assert failed and all(t["name"].startswith("weighted_mean: ") and t["output"] for t in failed)


def test_new_refuses_a_bad_id_and_an_existing_folder(tmp_path):
    from probrob.exercises.grading.scaffold import new_exercise

    new_exercise("my_kernel", tmp_path)
    assert sorted(p.name for p in (tmp_path / "my_kernel").iterdir()) == [
        "exercise.toml", "reference.py", "stub.py", "test_my_kernel.py"]
    with pytest.raises(ValueError, match="already exists"):
        new_exercise("my_kernel", tmp_path)
    with pytest.raises(ValueError, match="exercise_id: expected a Python identifier"):
        new_exercise("my-kernel", tmp_path)
    result = CliRunner().invoke(main, ["exercise", "new", "class", "--exercises-dir", str(tmp_path)])
    assert result.exit_code == 1 and "probrob: error: exercise_id" in result.stderr


def test_points_marker_must_be_positive(tmp_path):
    from probrob.exercises.catalog import read_exercise
    from probrob.exercises.grading.grader import reference_info
    from probrob.exercises.grading.scaffold import new_exercise

    folder = new_exercise("bad_points", tmp_path)
    test = folder / "test_bad_points.py"
    test.write_text(test.read_text().replace("@pytest.mark.points(2)", "@pytest.mark.points(-1)"))
    with pytest.raises(ValueError, match="its tests do not pass on the reference"):
        reference_info(read_exercise(folder), warm=False)


def test_fork_server_caps_output_and_reports_signals(tmp_path):
    from probrob.exercises.grading.forkserver import ForkServer

    (tmp_path / "test_noisy.py").write_text(
        "import os, ctypes\n"
        "def test_noisy():\n    os.write(1, b'z' * 3_000_000)\n\n"
        "def test_crash():\n    ctypes.string_at(0)\n")
    server = ForkServer(("pytest",))
    try:
        run = server.run([str(tmp_path / "test_noisy.py"), "-s", "-q", "-p", "no:cacheprovider"],
                         cwd=tmp_path, timeout_s=60, output_limit=1000)
    finally:
        server.close()
    assert run.exit_code == -11 and not run.timed_out           # SIGSEGV
    assert len(run.output.encode()) <= 1000 < 3_000_000 <= run.output_bytes


@pytest.mark.parametrize("kwargs, match", [({"jobs": 0}, "jobs: expected"),
                                           ({"memory_mb": 10}, "memory_mb: expected at least 100 MB"),
                                           ({"timeout_s": -1}, "timeout_s: expected"),
                                           ({"exercises": ["nope"]}, "exercises: unknown nope")])
def test_bad_arguments_are_value_errors_before_any_work(tmp_path, kwargs, match):
    from probrob.exercises.grading.grader import grade_class

    (tmp_path / "class" / "ann").mkdir(parents=True)
    with pytest.raises(ValueError, match=match):
        grade_class(tmp_path / "class", tmp_path / "out", **kwargs)
    assert not (tmp_path / "out" / "results.jsonl").exists()


def test_grading_on_a_dask_cluster_gives_the_local_grades(tmp_path, course):
    distributed = pytest.importorskip("distributed")
    from probrob.exercises.grading.grader import grade_class

    classroom.write_class(tmp_path / "class", str(course["escape"]),
                          only=["s01_correct", "s06_wmean_unnormalised"])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        grades = grade_class(tmp_path / "class", tmp_path / "out", exercises=["weighted_mean"],
                             exercises_dirs=[course["exercises_dir"]],
                             dask_scheduler=cluster.scheduler_address, timeout_s=classroom.TIMEOUT_S)
    assert [(o.student, o.status, o.points) for o in grades.outcomes] == [
        ("s01_correct", "passed", 8), ("s06_wmean_unnormalised", "partial", 3)]


def test_cli_grades_a_canvas_zip_into_a_relative_folder(tmp_path, monkeypatch):
    down = tmp_path / "download"
    down.mkdir()
    (down / "smithjane_12345_67890_error_split.py").write_text(classroom.SPLIT_CORRECT)
    (down / "doejohn_LATE_555_777_error_split-1.py").write_text(classroom.SPLIT_POPULATION)
    with zipfile.ZipFile(tmp_path / "submissions.zip", "w") as zf:
        for p in down.iterdir():
            zf.write(p, p.name)
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["exercise", "grade", "submissions.zip", "--out", "out", "-q",
                                       "--timeout", str(classroom.TIMEOUT_S)])
    assert result.exit_code == 0, result.output
    assert "graded 2 students x 1 exercises" in result.stdout
    import csv

    with open(tmp_path / "out" / "canvas_gradebook.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[2:] == [["smithjane", "12345", "", "", "", "15"], ["doejohn", "555", "", "", "", "11"]]
    again = CliRunner().invoke(main, ["exercise", "grade", "submissions.zip", "--out", "out"])
    assert again.exit_code == 1 and "pass --resume" in again.stderr


def test_a_log_cut_by_a_crash_is_read_up_to_its_last_whole_line(tmp_path):
    from probrob.exercises.catalog import exercises_with
    from probrob.exercises.grading.sandbox import GradeTask, outcome_from_log, read_log

    exercise = next(ex for ex in exercises_with() if ex.id == "error_split")
    tests = [{"id": f"t.py::test_{i}", "name": f"test_{i}", "points": 1.0 + i, "hint": ""} for i in range(3)]
    log = tmp_path / "log.jsonl"
    log.write_text("\n".join(json.dumps(e) for e in [
        {"event": "collected", "exercise": "error_split", "tests": tests},
        {"event": "start", "id": "t.py::test_0"},
        {"event": "outcome", "id": "t.py::test_0", "outcome": "passed", "duration": 0.1, "message": ""},
        {"event": "start", "id": "t.py::test_1"},
        {"event": "memory", "id": "t.py::test_1"}]) + '\n{"event": "outcome", "id": "t.py::te')
    events = read_log(log)
    assert len(events) == 5
    task = GradeTask("ann", exercise, tmp_path, tuple(tests), "d", timeout_s=None, memory_mb=None)
    crashed = outcome_from_log(task, events, exit_code=-9, timed_out=False, elapsed_s=1.0,
                               output="", output_bytes=0)
    assert (crashed.status, crashed.points, crashed.max_points) == ("crashed", 1.0, 6.0)
    assert crashed.message == "the tests' process ended by SIGKILL (killed) during t.py::test_1"
    assert [t.outcome for t in crashed.tests] == ["passed", "not_run", "not_run"]
    shortcut = outcome_from_log(task, events + [{"event": "shortcut", "message": "read it"}],
                                exit_code=1, timed_out=True, elapsed_s=1.0, output="", output_bytes=0)
    assert (shortcut.status, shortcut.points, shortcut.message) == ("shortcut", 0.0, "read it")
