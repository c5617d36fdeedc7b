"""Plug-ins: the entry points of installed packages, and ``module:attribute`` references.

An installed package adds to probrob through four entry-point groups (the packaging
standard's entry points, read with :func:`importlib.metadata.entry_points`), without
touching probrob's files:

=================================  =========================  ===================================
group                              entry name                 value
=================================  =========================  ===================================
``probrob.scenarios``              the scenario's name        a ``ScenarioSpec``, or a callable
                                                              returning one
``probrob.estimators.<scenario>``  the estimator's name       a factory ``(scenario) -> Estimator``
``probrob.worlds``                 any label                  a package whose folder holds
                                                              ``*.toml`` world files
``probrob.exercises``              any label                  a package whose sub-folders are
                                                              exercises (``exercise.toml`` each)
=================================  =========================  ===================================

For example, in a plug-in's ``pyproject.toml``::

    [project.entry-points."probrob.estimators.corridor"]
    coarse_grid = "my_filters.corridor:make_coarse_grid"

The built-ins are registered in code, not through probrob's own entry points, so a source
checkout works without installing it. This module holds what the four groups share:
reading the entry points once per process, loading one, naming where it comes from
(:func:`origin`) and the one-line :class:`~probrob.core.errors.PluginError` of a broken
one. It also loads the ``module:attribute`` and ``path/to/file.py:attribute`` references
of one-off estimators (:func:`load_reference`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import re
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, MutableMapping

from probrob.core.errors import PluginError

#: The origin of everything probrob registers itself.
BUILTIN = "built in"

SCENARIO_GROUP = "probrob.scenarios"
ESTIMATOR_GROUP_PREFIX = "probrob.estimators."
WORLD_GROUP = "probrob.worlds"
EXERCISE_GROUP = "probrob.exercises"


def estimator_group(scenario: str) -> str:
    """The entry-point group of ``scenario``'s plug-in estimators: ``probrob.estimators.<scenario>``."""
    return f"{ESTIMATOR_GROUP_PREFIX}{scenario}"


@functools.cache
def _all_entry_points() -> metadata.EntryPoints:
    return metadata.entry_points()


def entry_points(group: str) -> tuple[metadata.EntryPoint, ...]:
    """The entry points of ``group`` in the installed distributions (read once per process).

    Sorted by distribution name, then entry name, so that errors and clashes come out the
    same way on every machine.
    """
    eps = _all_entry_points().select(group=group)
    return tuple(sorted(eps, key=lambda ep: (origin(ep), ep.name)))


def groups_with_prefix(prefix: str) -> list[str]:
    """The names of the entry-point groups starting with ``prefix``, sorted."""
    return sorted(g for g in _all_entry_points().groups if g.startswith(prefix))


def origin(ep: metadata.EntryPoint) -> str:
    """Where an entry point comes from: ``"<distribution> <version>"``."""
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "an unknown distribution"
    return f"{dist.name} {dist.version}"


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def plugin_error(ep: metadata.EntryPoint, problem: str) -> PluginError:
    """The one-line error of a broken entry point: distribution, group, name, then ``problem``."""
    plugin = origin(ep)
    return PluginError(f"plug-in {plugin}: entry point {ep.name!r} in group {ep.group!r} "
                       f"({ep.value}): {_one_line(problem)}",
                       plugin=plugin, group=ep.group, name=ep.name)


def load(ep: metadata.EntryPoint) -> Any:
    """Import the object ``ep`` names; any failure becomes a :class:`PluginError`."""
    try:
        return ep.load()
    except Exception as exc:  # an import of third-party code can raise anything
        raise plugin_error(ep, f"{type(exc).__name__}: {exc}") from exc


@dataclass(frozen=True)
class Entry:
    """One loaded entry point: its ``name``, the checked ``value`` and its ``origin``."""

    name: str
    value: Any
    origin: str


def load_group(group: str, check: Callable[[str, Any], Any],
               taken: MutableMapping[str, str] | None = None) -> tuple[list[Entry], list[PluginError]]:
    """Load every entry point of ``group``; the broken ones become errors, not exceptions.

    Parameters
    ----------
    group : str
    check : callable ``(name, value) -> value``
        Validates (and may convert) a loaded value; raises ``ValueError`` or ``TypeError``
        whose message says what was expected.
    taken : mutable mapping of str to str, optional
        Names already in use, each with its origin (the built-ins). An entry whose name is
        taken is an error; an accepted entry's name is added.

    Returns
    -------
    entries : list of Entry
    errors : list of PluginError
    """
    entries: list[Entry] = []
    errors: list[PluginError] = []
    taken = {} if taken is None else taken
    for ep in entry_points(group):
        if ep.name in taken:
            errors.append(plugin_error(ep, f"the name {ep.name!r} is already taken ({taken[ep.name]})"))
            continue
        try:
            value = check(ep.name, load(ep))
        except PluginError as err:
            errors.append(err)
            continue
        except (ValueError, TypeError) as err:
            errors.append(plugin_error(ep, str(err)))
            continue
        except Exception as err:  # check may call the plug-in's code (a spec factory)
            errors.append(plugin_error(ep, f"{type(err).__name__}: {err}"))
            continue
        taken[ep.name] = origin(ep)
        entries.append(Entry(ep.name, value, origin(ep)))
    return entries, errors


def package_folder(value: Any) -> Path:
    """The folder of a package given as an entry point's value (worlds, exercises).

    Raises
    ------
    ValueError
        If ``value`` is not an imported package with a folder on disk.
    """
    paths = list(getattr(value, "__path__", None) or [])
    if not isinstance(value, ModuleType) or not paths:
        raise ValueError(f"expected a package (a folder with __init__.py), got {type(value).__name__} "
                         f"{getattr(value, '__name__', value)!r}")
    folder = Path(paths[0])
    if not folder.is_dir():
        raise ValueError(f"the package {value.__name__!r} has no folder on disk ({folder})")
    return folder


# -- module:attribute references ------------------------------------------------------
def is_file_reference(module_part: str) -> bool:
    """True when the part before the colon names a ``.py`` file rather than a module."""
    return module_part.endswith(".py") or "/" in module_part or "\\" in module_part


def exec_file_module(path: Path, module_name: str) -> ModuleType:
    """Execute the Python file ``path`` as the module ``module_name`` (put in ``sys.modules``).

    The file's folder is on ``sys.path`` only while the file runs, so that it can import a
    module beside it; ``sys.path`` is as before when this returns or raises.
    """
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # dataclasses and pickle look the module up by name
    folder = str(Path(path).parent)
    sys.path.insert(0, folder)
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(module_name, None)
        raise
    finally:
        if folder in sys.path:
            sys.path.remove(folder)
    return module


def file_module_name(path: Path) -> str:
    """The ``sys.modules`` name of a file loaded by reference: stable per absolute path."""
    digest = hashlib.sha1(str(path).encode("utf-8")).hexdigest()[:10]
    return f"probrob_file_{re.sub(r'[^0-9A-Za-z_]', '_', path.stem)}_{digest}"


def load_reference(reference: str, *, what: str = "reference") -> Any:
    """The object named by ``"module:attribute"`` or ``"path/to/file.py:attribute"``.

    A module is imported as usual; a file is executed once per process, under the name
    :func:`file_module_name`, by :func:`exec_file_module` (so ``sys.path`` is not changed).
    ``attribute`` may be dotted (``"module:Class.factory"``).

    Raises
    ------
    ValueError
        A malformed reference, a missing file, a module that fails to import (the message
        says why) or a missing attribute; ``what`` (the argument's name) starts the message.
    """
    if not isinstance(reference, str):
        raise ValueError(f"{what}: expected 'module:attribute' or 'file.py:attribute', got "
                         f"{type(reference).__name__}")
    module_part, _, attr = reference.rpartition(":")
    if not module_part or not attr or not all(p.isidentifier() for p in attr.split(".")):
        raise ValueError(f"{what}: expected 'module:attribute' or 'file.py:attribute', got {reference!r}")
    try:
        if is_file_reference(module_part):
            path = Path(module_part).expanduser().resolve()
            if not path.is_file():
                raise ValueError(f"{what}: no such file {path} (in {reference!r})")
            name = file_module_name(path)
            module = sys.modules.get(name) or exec_file_module(path, name)
        else:
            module = importlib.import_module(module_part)
    except ValueError:
        raise
    except Exception as exc:  # the module is someone else's code: report whatever it raised
        raise ValueError(f"{what}: cannot import {module_part!r} of {reference!r}: "
                         f"{type(exc).__name__}: {_one_line(exc)}") from exc
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"{what}: {module_part!r} has no attribute {attr!r} (in {reference!r})")
        obj = getattr(obj, part)
    return obj
