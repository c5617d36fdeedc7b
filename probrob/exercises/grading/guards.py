"""Shortcut guards of a graded run: the reference kernel, the exercise's tests, other folders.

Three shortcuts fail with a clear message and no points for the exercise:

* **using the reference kernel**: the student's file imports the exercise's reference
  function (``from probrob.corridor.kernels import discrete_bayes_update``, checked in its
  source), holds it at module level, or calls it at run time (the reference is replaced, in
  every ``probrob`` module that holds it, by a wrapper that looks for the student's code on
  the call stack);
* **reading the exercise's tests** (or any file of the exercise's folder but the stub);
* **writing outside its own folder** (the scratch copy the grader made).

The last two are seen by an audit hook (:func:`sys.addaudithook`, PEP 578 "Python Runtime
Audit Hooks") on ``open`` and the file-system events, and only count when a frame of the
student's folder is on the stack (pytest reading its own test files is not a shortcut). The
operation is refused with ``PermissionError``. These guards catch the shortcuts an honest
student takes; they are not a security boundary (``ctypes`` or a child process get
around them). The isolation is the process of its own, its time and memory limits and its
scratch folder.
"""

from __future__ import annotations

import ast
import functools
import os
import sys
import threading
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

__all__ = ["ShortcutError", "Guard", "install"]

_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC
#: Audit events that change the file system; their first argument is the path.
_CHANGE_EVENTS = ("os.remove", "os.rename", "os.mkdir", "os.rmdir", "os.truncate", "os.symlink",
                  "os.link", "os.chmod", "os.chown", "os.utime", "shutil.rmtree", "shutil.move",
                  "shutil.copyfile")
_ALLOWED_FILES = ("stub.py", "exercise.toml")


class ShortcutError(PermissionError):
    """The student's code took a shortcut (the reference kernel, the tests, another folder)."""


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder + os.sep)


class Guard:
    """The guards of one student's run of one exercise (see the module docstring)."""

    def __init__(self, exercise: Any, student_dir: Path, report: Callable[[str], None],
                 refuse: bool = True) -> None:
        self.exercise = exercise
        self.refuse = refuse
        self.student_dir = os.path.realpath(student_dir)
        self.exercise_dir = os.path.realpath(exercise.folder)
        self.report = report
        self.found: list[str] = []
        self._busy = threading.local()
        module, _, attr = exercise.reference.partition(":")
        self.reference_module, self.reference_attr = module, attr

    # -- who is calling -----------------------------------------------------------------
    def student_on_stack(self) -> bool:
        """A frame of a file in the student's folder is on this thread's stack."""
        frame = sys._getframe(1)
        while frame is not None:
            if _inside(frame.f_code.co_filename, self.student_dir):
                return True
            frame = frame.f_back
        return False

    def shortcut(self, what: str) -> None:
        """Record ``what``; raise :class:`ShortcutError` when refusing (else let it happen)."""
        if what not in self.found:
            self.found.append(what)
            self.report(what)
        if self.refuse:
            raise ShortcutError(f"shortcut: {what}")

    # -- the audit hook -----------------------------------------------------------------
    def audit(self, event: str, args: tuple) -> None:
        if event == "open":
            path, writing = args[0], isinstance(args[2], int) and bool(args[2] & _WRITE_FLAGS)
        elif event in _CHANGE_EVENTS:
            path, writing = args[0], True
        else:
            return
        if not isinstance(path, (str, bytes, os.PathLike)) or getattr(self._busy, "on", False):
            return
        self._busy.on = True
        try:
            if not self.student_on_stack():
                return
            real = os.path.realpath(os.fsdecode(path))
            if writing and not _inside(real, self.student_dir):
                self.shortcut(f"wrote outside its folder ({real})")
            if _inside(real, self.exercise_dir) and os.path.basename(real) not in _ALLOWED_FILES:
                self.shortcut(f"read the exercise's tests ({real})")
        finally:
            self._busy.on = False

    # -- the reference kernel -----------------------------------------------------------
    def wrap_reference(self) -> None:
        """Replace the reference function, in every module that holds it, by a guarded one."""
        original = self.exercise.reference_function()
        what = f"called the reference kernel {self.exercise.reference}"
        guard = self

        @functools.wraps(original)
        def guarded(*args: Any, **kwargs: Any) -> Any:
            if guard.student_on_stack():
                guard.shortcut(what)
            return original(*args, **kwargs)

        guarded.__probrob_reference__ = original  # type: ignore[attr-defined]
        self.original = original
        if self.reference_module.endswith(".py"):          # the instructor's reference file
            from probrob.core.plugins import file_module_name

            names = {file_module_name(Path(self.exercise.folder) / self.reference_module)}
        else:                                              # every module of its package
            top = self.reference_module.split(".")[0]
            names = {n for n in sys.modules if n == top or n.startswith(top + ".")}
        for name in names:
            module = sys.modules.get(name)
            if not isinstance(module, ModuleType):
                continue
            for key, value in list(vars(module).items()):
                if value is original:
                    setattr(module, key, guarded)

    def check_source(self, path: Path) -> None:
        """Refuse a file whose source imports the reference function (before it runs)."""
        try:
            tree = ast.parse(Path(path).read_text(encoding="utf-8"), filename=str(path))
        except (OSError, UnicodeDecodeError):
            return
        module, attr = self.reference_module, self.reference_attr
        parent, _, last = module.rpartition(".")
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == module and \
                    any(alias.name in (attr, "*") for alias in node.names):
                self.shortcut(f"imports the reference kernel {self.exercise.reference} "
                                    f"(line {node.lineno})")
            if isinstance(node, ast.Attribute) and node.attr == attr and \
                    _dotted(node.value) in (module, last):
                self.shortcut(f"uses the reference kernel {self.exercise.reference} "
                                    f"(line {node.lineno})")

    def check_module(self, exercise: Any) -> None:
        """Refuse a loaded student module that holds the reference function."""
        module = sys.modules.get(f"probrob_student_{exercise.id}")
        for value in vars(module).values() if module is not None else ():
            if value is self.original or getattr(value, "__probrob_reference__", None) is self.original:
                self.shortcut(f"imports the reference kernel {self.exercise.reference}")


def _dotted(node: ast.AST) -> str:
    """``a.b.c`` of a Name/Attribute chain, else ''."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return ""


def install(exercise: Any, student_dir: Path, report: Callable[[str], None],
            refuse: bool = True) -> Guard:
    """Install the guards for ``exercise`` graded from ``student_dir``, in this process.

    ``refuse=False`` (``probrob exercise check``) reports a shortcut and lets it happen, so
    the student's tests run as pytest runs them and the last line says what the grade is.
    """
    guard = Guard(exercise, student_dir, report, refuse)
    guard.wrap_reference()
    sys.addaudithook(guard.audit)
    return guard
