"""Output places are checked before any work: one line naming the option and the path, at once.

Before, ``--out`` under a file was refused only after every run had finished (and the runs
were lost), and ``--json`` under a file said only "File exists".
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments.outputs import check_output_dir, check_output_file

#: A comparison that would take minutes: a check that waits for it cannot pass.
LONG = ["compare", "corridor", "--runs", "200", "--no-figures"]
FAST_ENOUGH_S = 3.0


@pytest.fixture
def a_file(tmp_path) -> Path:
    p = tmp_path / "notes.txt"
    p.write_text("not a folder\n")
    return p


def _fails_fast(args: list[str], *expected: str) -> str:
    start = time.perf_counter()
    result = CliRunner().invoke(main, args)
    elapsed = time.perf_counter() - start
    assert result.exit_code == 1, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert all(e in lines[0] for e in expected), lines[0]
    assert elapsed < FAST_ENOUGH_S, f"refused only after {elapsed:.1f} s"
    return lines[0]


def test_out_inside_a_file_is_refused_before_any_run(a_file, tmp_path):
    _fails_fast([*LONG, "--out", str(a_file / "report")], "--out:", str(a_file / "report"),
                f"inside {a_file}, which is a file")
    _fails_fast([*LONG, "--out", str(a_file)], "--out:", str(a_file), "is a file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]       # nothing was made


def test_json_inside_a_file_or_onto_a_folder_is_refused_before_any_run(a_file, tmp_path):
    out = tmp_path / "report"
    _fails_fast([*LONG, "--out", str(out), "--json", str(a_file / "doc.json")], "--json:",
                str(a_file / "doc.json"), "which is a file")
    _fails_fast([*LONG, "--out", str(out), "--json", str(tmp_path)], "--json:", "is a folder")
    assert not out.exists()                                                   # no run happened


def test_the_default_report_folder_is_checked_too(a_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").write_text("a file where the reports go\n")
    _fails_fast(LONG, "--out:", os.path.join("results", "corridor"), "which is a file")


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0,
                    reason="the owner's permission bits bind only a non-root POSIX user")
def test_a_folder_without_write_permission_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        _fails_fast([*LONG, "--out", str(locked / "report")], "--out:", "cannot write into", str(locked))
        _fails_fast([*LONG, "--out", str(tmp_path / "r"), "--json", str(locked / "d.json")], "--json:",
                    "cannot write into")
    finally:
        locked.chmod(0o700)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_a_place_nobody_can_write_is_refused_even_for_root():
    """``os.access`` says yes to root everywhere; the check creates a file instead."""
    _fails_fast([*LONG, "--out", "/proc/self/report"], "--out:", "cannot write into /proc/self")
    _fails_fast([*LONG, "--out", "/tmp/x", "--json", "/proc/self/doc.json"], "--json:", "cannot write into")


def test_the_checks_create_nothing_and_accept_what_can_be_made(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    assert check_output_dir(deep, "--out") == deep
    assert check_output_file(deep / "doc.json", "--json") == deep / "doc.json"
    assert list(tmp_path.iterdir()) == []                                     # no probe left behind
    link = tmp_path / "gone"
    link.symlink_to(tmp_path / "missing")
    with pytest.raises(ValueError, match=r"--out: .*dangling symbolic link"):
        check_output_dir(link / "report", "--out")
