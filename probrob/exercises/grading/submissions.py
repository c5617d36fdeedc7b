"""A class's submissions, from the three layouts instructors have: folders, Canvas, Moodle.

``folders``
    one folder per student, named by the student's id, holding ``<exercise id>.py``.
``canvas``
    Canvas's "Download Submissions" of an assignment (the zip, or the folder it unpacks
    to): flat files ``{login}_{late_}{user_id}_{submission_id}_{filename}``, e.g.
    ``smithjane_12345_67890_bayes_update.py`` or ``smithjane_LATE_12345_67890_bayes_update.py``
    (Canvas Instructor Guide, "How do I download all student submissions for an
    assignment?"); a file uploaded again carries ``-1``, ``-2`` before its extension. The
    student is the Canvas user id (the gradebook's ``ID`` column); their name is the login.
``moodle``
    Moodle's assignment "Download all submissions" (the zip, or its folder): one folder
    per participant and submission plugin, ``{Full Name}_{participant id}_assignsubmission_file_``
    (``mod/assign/locallib.php``, ``download_submissions``: ``clean_filename(fullname . '_' .
    uniqueid)`` then ``_{subtype}_{type}_``), or with "download as folders" off the same
    prefix on each file. The student is the participant id (the grading worksheet's
    ``Identifier``, ``Participant {id}``).

``auto`` picks the layout from the names it finds.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["LAYOUTS", "Student", "find_submissions"]

LAYOUTS = ("auto", "folders", "canvas", "moodle")

_CANVAS = re.compile(r"^(?P<login>[^_]+)_(?:(?P<late>late)_)?(?P<user_id>\d+)_(?P<submission_id>\d+)_"
                     r"(?P<filename>.+)$", re.IGNORECASE)
_MOODLE = re.compile(r"^(?P<name>.+)_(?P<participant>\d+)_assignsubmission_(?P<plugin>[a-z]+)_(?P<rest>.*)$")
_RESUBMITTED = re.compile(r"^(?P<stem>.+)-\d+(?P<suffix>\.[^.]+)$")


@dataclass(frozen=True)
class Student:
    """One student's submission: ``id`` (in every output), ``name`` and their files' folder."""

    id: str
    name: str
    folder: Path
    meta: dict = field(default_factory=dict)


def _unzip(archive: Path, work_dir: Path) -> Path:
    target = work_dir / "unpacked"
    if target.exists():
        shutil.rmtree(target)
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():                      # no absolute or ../ paths
            name = Path(info.filename)
            if name.is_absolute() or ".." in name.parts:
                raise ValueError(f"submissions: {archive} holds an unsafe path {info.filename!r}")
        zf.extractall(target)
    return target


def _detect(root: Path) -> str:
    entries = list(root.iterdir())
    if any(_MOODLE.match(p.name) for p in entries):
        return "moodle"
    if any(p.is_file() and _CANVAS.match(p.name) for p in entries):
        return "canvas"
    return "folders"


def _folders(root: Path) -> list[Student]:
    return [Student(p.name, p.name, p) for p in sorted(root.iterdir())
            if p.is_dir() and not p.name.startswith((".", "_"))]


def _gather(groups: dict[str, list[tuple[Path, str]]], work_dir: Path) -> dict[str, Path]:
    """Copy each student's files, under their plain names, to ``work_dir/<id>/``."""
    folders = {}
    for student, files in groups.items():
        folder = work_dir / "students" / student
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        for source, name in sorted(files):
            shutil.copyfile(source, folder / name)
        folders[student] = folder
    return folders


def _canvas(root: Path, work_dir: Path) -> list[Student]:
    groups: dict[str, list[tuple[Path, str]]] = {}
    meta: dict[str, dict] = {}
    for path in sorted(p for p in root.iterdir() if p.is_file()):
        m = _CANVAS.match(path.name)
        if m is None:
            continue
        name = m["filename"]
        again = _RESUBMITTED.match(name)
        name = f"{again['stem']}{again['suffix']}" if again else name
        groups.setdefault(m["user_id"], []).append((path, name))
        meta[m["user_id"]] = {"login": m["login"], "canvas_user_id": m["user_id"],
                              "submission_id": m["submission_id"], "late": bool(m["late"])}
    folders = _gather(groups, work_dir)
    return [Student(uid, meta[uid]["login"], folders[uid], meta[uid]) for uid in sorted(groups)]


def _moodle(root: Path, work_dir: Path) -> list[Student]:
    groups: dict[str, list[tuple[Path, str]]] = {}
    names: dict[str, str] = {}
    for entry in sorted(root.iterdir()):
        m = _MOODLE.match(entry.name)
        if m is None:
            continue
        pid = m["participant"]
        names[pid] = m["name"]
        groups.setdefault(pid, [])
        if entry.is_dir():
            groups[pid] += [(p, p.name) for p in sorted(entry.iterdir()) if p.is_file()]
        elif m["rest"]:
            groups[pid].append((entry, m["rest"]))
    folders = _gather(groups, work_dir)
    return [Student(pid, names[pid], folders[pid], {"moodle_participant": pid})
            for pid in sorted(groups, key=int)]


def find_submissions(path: str | Path, work_dir: str | Path, layout: str = "auto") -> list[Student]:
    """The students of a class's submissions at ``path`` (a folder or a zip), by id.

    Parameters
    ----------
    path : path-like
        The submissions: a folder, or a zip (Canvas and Moodle hand out zips).
    work_dir : path-like
        Where a zip is unpacked and Canvas's and Moodle's files are sorted by student.
    layout : {"auto", "folders", "canvas", "moodle"}

    Raises
    ------
    ValueError
        If ``path`` does not exist, ``layout`` is unknown, or no student is found.
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout: expected one of {', '.join(LAYOUTS)}, got {layout!r}")
    path, work_dir = Path(path), Path(work_dir)
    if not path.exists():
        raise ValueError(f"submissions: {path} does not exist")
    work_dir.mkdir(parents=True, exist_ok=True)
    root = _unzip(path, work_dir) if path.is_file() and zipfile.is_zipfile(path) else path
    if not root.is_dir():
        raise ValueError(f"submissions: expected a folder or a zip, got {path}")
    chosen = _detect(root) if layout == "auto" else layout
    students = {"folders": lambda: _folders(root), "canvas": lambda: _canvas(root, work_dir),
                "moodle": lambda: _moodle(root, work_dir)}[chosen]()
    if not students:
        raise ValueError(f"submissions: no student found in {path} (layout {chosen})")
    return students
