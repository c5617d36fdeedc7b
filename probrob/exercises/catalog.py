"""The exercises, found from their folders: one ``exercise.toml`` each, the id is the folder.

An exercise is a folder holding

* ``exercise.toml`` -- read with :mod:`tomllib`::

      title = "Discrete Bayes filter measurement update in log space (Thrun Table 4.1)"
      function = "discrete_bayes_update"                           # what the student writes
      reference = "probrob.corridor.kernels:discrete_bayes_update"  # what the tests compare with
      order = 10                                                    # optional: place in the list

  ``reference`` may also be ``"file.py:function"``, a file of the exercise's own folder
  (an instructor's solution, as ``probrob exercise new`` writes it);
* ``stub.py`` -- the student's starting file, and one or more ``test_*.py`` grading it.

The folder's name is the exercise's id (a Python identifier: the student's file is
``<id>.py``), written nowhere else. The catalog scans the sub-folders of
``probrob/exercises`` (the built-ins), then those of every plug-in package of entry-point
group ``probrob.exercises`` (entry name any label, value a package whose sub-folders are
exercises; see :mod:`probrob.core.plugins`). Each package's exercises come by ``order``,
then by id (those without an ``order`` last). A malformed ``exercise.toml`` is a one-line
error naming the file and the key; a plug-in's error also names the plug-in and its entry
point, and an id already taken is an error. A broken exercise is left out of the list
(:func:`exercise_errors`); asking for it raises its error. An instructor's folder of
exercise folders (``--exercises-dir``) comes after them all (:func:`exercises_with`).
"""

from __future__ import annotations

import ast
import functools
import importlib
import sys
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package
    import tomli as tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from probrob.core import plugins

METADATA_FILE = "exercise.toml"
STUB_FILE = "stub.py"

_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Exercise:
    """One exercise, as its folder describes it.

    Attributes
    ----------
    id : str
        The folder's name: the identifier used on the command line and the student's file
        name (``<id>.py``).
    title : str
        One line for ``probrob exercise list``.
    function : str
        Name of the function the student writes.
    reference : str
        ``"module:attribute"`` of the library kernel the tests hold the student to.
    folder : Path
        The exercise's folder (inside the installed package or plug-in).
    order : int or None
        Place in its package's list (``None``: after those with one, by id).
    origin : str
        ``"built in"`` or the plug-in's ``"<distribution> <version>"``.
    """

    id: str
    title: str
    function: str
    reference: str
    folder: Path
    order: int | None = None
    origin: str = plugins.BUILTIN

    @property
    def stub_path(self) -> Path:
        """The untouched stub (``stub.py``)."""
        return self.folder / STUB_FILE

    @property
    def test_paths(self) -> tuple[Path, ...]:
        """The pytest files that grade the exercise (``test_*.py`` in its folder)."""
        return tuple(sorted(self.folder.glob("test_*.py")))

    @property
    def student_filename(self) -> str:
        """Name of the student's copy: ``<id>.py``."""
        return f"{self.id}.py"

    @property
    def description(self) -> str:
        """The task as the stub states it (its module docstring)."""
        tree = ast.parse(self.stub_path.read_text(encoding="utf-8"))
        return ast.get_docstring(tree) or self.title

    def reference_function(self) -> Callable[..., Any]:
        """Import and return the library's reference kernel.

        A reference ``file.py:function`` is a file of the exercise's folder (an instructor's
        own reference solution), executed once per process.
        """
        module_name, attr = self.reference.split(":")
        if module_name.endswith(".py"):
            path = self.folder / module_name
            name = plugins.file_module_name(path)
            module = sys.modules.get(name) or plugins.exec_file_module(path, name)
            return getattr(module, attr)
        return getattr(importlib.import_module(module_name), attr)


def _key_error(file: Path, key: str, message: str) -> ValueError:
    return ValueError(f"{file}: key '{key}': {message}")


def read_exercise(folder: str | Path, origin: str = plugins.BUILTIN) -> Exercise:
    """The exercise of ``folder`` from its ``exercise.toml``.

    Raises
    ------
    ValueError
        ``"<file>: key '<key>': <what was expected>"`` for a missing, unknown or ill-typed
        key; the same naming the file for invalid TOML, a folder name that is not an
        identifier, or a missing stub or test file.
    """
    folder = Path(folder).resolve()
    file = folder / METADATA_FILE
    try:
        table = tomllib.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{file}: missing (every exercise folder needs one)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{file}: not valid TOML ({exc})") from None
    unknown = sorted(set(table) - {"title", "function", "reference", "order"})
    if unknown:
        raise _key_error(file, unknown[0], "unknown key; expected title, function, reference and "
                                           "optionally order")
    for key in ("title", "function", "reference"):
        if key not in table:
            raise _key_error(file, key, "missing (a string is required)")
        if not isinstance(table[key], str) or not table[key].strip():
            raise _key_error(file, key, f"expected a non-empty string, got {table[key]!r}")
    if not table["function"].isidentifier():
        raise _key_error(file, "function", f"expected a Python function name, got {table['function']!r}")
    module, _, attr = table["reference"].partition(":")
    if not module or not attr.isidentifier():
        raise _key_error(file, "reference", f"expected 'module:attribute' or 'file.py:function', "
                                            f"got {table['reference']!r}")
    if module.endswith(".py") and not (folder / module).is_file():
        raise _key_error(file, "reference", f"the file {module} is not in the exercise's folder")
    order = table.get("order")
    if order is not None and (isinstance(order, bool) or not isinstance(order, int)):
        raise _key_error(file, "order", f"expected an integer, got {order!r}")
    if not folder.name.isidentifier():
        raise ValueError(f"{file}: the folder name {folder.name!r} is the exercise's id and must be "
                         "a Python identifier")
    exercise = Exercise(id=folder.name, title=table["title"], function=table["function"],
                        reference=table["reference"], folder=folder, order=order, origin=origin)
    if not exercise.stub_path.is_file():
        raise ValueError(f"{file}: the folder has no {STUB_FILE}")
    if not exercise.test_paths:
        raise ValueError(f"{file}: the folder has no test_*.py")
    return exercise


def scan_exercises(package: Path, origin: str = plugins.BUILTIN) -> tuple[list[Exercise], dict[str, ValueError]]:
    """The exercises in the sub-folders of ``package``, in list order, and the broken ones.

    A sub-folder is an exercise when it holds an ``exercise.toml`` or a ``stub.py``
    (a stub without metadata is an error); ``_*`` and ``.*`` folders are skipped.

    Returns
    -------
    exercises : list of Exercise
    errors : dict of str to ValueError
        Folder name -> the error of that folder.
    """
    found: list[Exercise] = []
    errors: dict[str, ValueError] = {}
    for folder in sorted(p for p in Path(package).iterdir() if p.is_dir()):
        if folder.name.startswith(("_", ".")):
            continue
        if not (folder / METADATA_FILE).is_file() and not (folder / STUB_FILE).is_file():
            continue
        try:
            found.append(read_exercise(folder, origin))
        except ValueError as err:
            errors[folder.name] = err
    found.sort(key=lambda ex: (ex.order is None, ex.order or 0, ex.id))
    return found, errors


@dataclass(frozen=True)
class _Catalog:
    exercises: tuple[Exercise, ...]
    broken: dict[str, ValueError]        # id -> error, where the id is known
    errors: tuple[ValueError, ...]       # every error, in order


@functools.cache
def catalog() -> _Catalog:
    """The built-in exercises, then the plug-ins' (scanned once per process)."""
    exercises, broken = scan_exercises(_HERE)
    errors: list[ValueError] = list(broken.values())
    taken = {ex.id: plugins.BUILTIN for ex in exercises}
    for ep in plugins.entry_points(plugins.EXERCISE_GROUP):
        try:
            folder = plugins.package_folder(plugins.load(ep))
        except plugins.PluginError as err:
            errors.append(err)
            continue
        except ValueError as err:
            errors.append(plugins.plugin_error(ep, str(err)))
            continue
        found, bad = scan_exercises(folder, plugins.origin(ep))
        for ex_id, err in bad.items():
            error = plugins.plugin_error(ep, str(err))
            broken.setdefault(ex_id, error)
            errors.append(error)
        for ex in found:
            if ex.id in taken:
                errors.append(plugins.plugin_error(
                    ep, f"the exercise {ex.id!r} ({ex.folder}) is already taken ({taken[ex.id]})"))
                continue
            taken[ex.id] = ex.origin
            exercises.append(ex)
    return _Catalog(tuple(exercises), broken, tuple(errors))


def exercise_errors() -> tuple[ValueError, ...]:
    """The errors of the exercises left out of the list (malformed, clashing, plug-ins that fail)."""
    return catalog().errors


#: The origin of the exercises of an instructor's folder (``--exercises-dir``).
FOLDER_ORIGIN = "folder"


def exercise_at(path: str | Path) -> Exercise | None:
    """The exercise whose folder holds ``path`` (a test file or folder), or None.

    A listed exercise (built in or a plug-in's) first; else the nearest folder above
    ``path`` with an ``exercise.toml`` (an instructor's own exercise, ``--exercises-dir``),
    read as it is now.
    """
    path = Path(path).resolve()
    by_folder = {ex.folder: ex for ex in catalog().exercises}
    for folder in (path, *path.parents):
        if folder in by_folder:
            return by_folder[folder]
    for folder in (path, *path.parents):
        if (folder / METADATA_FILE).is_file():
            return read_exercise(folder, FOLDER_ORIGIN)
    return None


def exercises_with(folders: Sequence[str | Path] = ()) -> tuple[Exercise, ...]:
    """The listed exercises, then those of ``folders`` (each a folder of exercise folders).

    Raises
    ------
    ValueError
        If a folder does not exist, holds a malformed exercise, or an exercise whose id is
        already taken.
    """
    exercises = list(catalog().exercises)
    taken = {ex.id: ex.origin for ex in exercises}
    for folder in folders:
        folder = Path(folder)
        if not folder.is_dir():
            raise ValueError(f"exercises_dir: expected a folder of exercise folders, got {folder}")
        found, bad = scan_exercises(folder, f"{FOLDER_ORIGIN} {folder}")
        if bad:
            raise next(iter(bad.values()))
        for ex in found:
            if ex.id in taken:
                raise ValueError(f"exercises_dir: the exercise {ex.id!r} ({ex.folder}) is already "
                                 f"taken ({taken[ex.id]})")
            taken[ex.id] = ex.origin
            exercises.append(ex)
    return tuple(exercises)
