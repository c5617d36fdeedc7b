"""Locating the packaged ``worlds/`` folder and resolving world and asset names.

In an installed wheel the world files live in ``probrob/worlds`` (pyproject force-includes
the repository's top-level ``worlds/`` there); in an editable or development checkout they
are in the repository's top-level ``worlds/``. :func:`worlds_dir` looks in that order.

A bare world name (``--world NAME``) is looked up there first, then among the worlds of
plug-ins: entry-point group ``probrob.worlds`` (see :mod:`probrob.core.plugins`), entry name
any label, value a package whose folder holds ``*.toml`` world files (shipped as package
data); each file's stem is a world name. A plug-in world never hides a built-in one: a
clash, like a package that fails to import, is a one-line
:class:`~probrob.core.errors.PluginError` (:func:`world_plugin_errors`), and the rest works.
Assets named in a plug-in's world file are found relative to that file, as usual.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import probrob
from probrob.core import plugins
from probrob.core.errors import PluginError, WorldError

PYBULLET_DATA_PREFIX = "pybullet_data:"


def worlds_dir() -> Path:
    """The folder holding the packaged world files (``corridor.toml``, ``assets/``, ...).

    Returns
    -------
    pathlib.Path
        ``Path(probrob.__file__).parent / "worlds"`` if it exists (installed wheel),
        otherwise the repository's top-level ``worlds/`` (editable checkout).

    Raises
    ------
    probrob.core.WorldError
        Neither folder exists.
    """
    package_dir = Path(probrob.__file__).resolve().parent
    candidates = (package_dir / "worlds", package_dir.parent / "worlds")
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise WorldError(
        "worlds folder not found: looked in " + " and ".join(str(c) for c in candidates)
    )


def resolve_world_path(name_or_path: str | os.PathLike) -> Path:
    """Absolute path of a world file from a bare name (``"corridor"``) or a path.

    A bare name (no folder part and no ``.toml`` suffix) names ``worlds_dir() / name.toml``,
    or else a plug-in's world of that name (:func:`list_worlds`); anything else is taken as
    a path (relative to the current directory).

    Raises
    ------
    probrob.core.WorldError
        The file does not exist (the message names the path that was tried).
    """
    if isinstance(name_or_path, (str, os.PathLike)):
        text = os.fspath(name_or_path)
    else:
        raise WorldError(f"world: expected a world name or a path, got {type(name_or_path).__name__}")
    if not text:
        raise WorldError("world: expected a world name or a path, got an empty string")
    candidate = Path(text)
    if candidate.suffix != ".toml" and candidate.name == text:
        candidate = worlds_dir() / f"{text}.toml"
        if not candidate.is_file():
            worlds, errors = _plugin_worlds()
            if text in worlds:
                return worlds[text][0]
            if errors:  # the world may be in the broken plug-in
                raise WorldError(f"world file not found: {candidate}, nor a plug-in world {text!r} "
                                 f"(and {errors[0]})")
    candidate = candidate.expanduser().resolve()
    if not candidate.is_file():
        raise WorldError(f"world file not found: {candidate}")
    return candidate


def list_worlds() -> dict[str, str]:
    """Every world name, built in then from plug-ins, with its origin (``"built in"``, ...)."""
    out = {path.stem: plugins.BUILTIN for path in sorted(worlds_dir().glob("*.toml"))}
    out.update({name: origin for name, (_, origin) in _plugin_worlds()[0].items()})
    return out


def world_plugin_errors() -> list[PluginError]:
    """The errors of the ``probrob.worlds`` plug-ins (import failures, clashing names)."""
    return list(_plugin_worlds()[1])


@functools.cache
def _plugin_worlds() -> tuple[dict[str, tuple[Path, str]], tuple[PluginError, ...]]:
    """``name -> (world file, origin)`` of the plug-in worlds, and the errors (read once)."""
    taken = {path.stem: plugins.BUILTIN for path in worlds_dir().glob("*.toml")}
    worlds: dict[str, tuple[Path, str]] = {}
    errors: list[PluginError] = []
    for ep in plugins.entry_points(plugins.WORLD_GROUP):
        try:
            folder = plugins.package_folder(plugins.load(ep))
        except PluginError as err:
            errors.append(err)
            continue
        except ValueError as err:
            errors.append(plugins.plugin_error(ep, str(err)))
            continue
        for path in sorted(folder.glob("*.toml")):
            if path.stem in taken:
                errors.append(plugins.plugin_error(ep, f"the world {path.stem!r} ({path}) is "
                                                       f"already taken ({taken[path.stem]})"))
                continue
            taken[path.stem] = plugins.origin(ep)
            worlds[path.stem] = (path.resolve(), plugins.origin(ep))
    return worlds, tuple(errors)


def pybullet_data_dir() -> Path:
    """The folder of the ``pybullet_data`` package (URDFs shipped with pybullet).

    Imported lazily: ``pybullet_data`` is a plain data package and imports nothing.
    """
    import pybullet_data

    return Path(pybullet_data.getDataPath()).resolve()


def resolve_asset(reference: str, base_dir: Path) -> Path:
    """Absolute path of an asset named in a world file.

    ``"pybullet_data:husky/husky.urdf"`` is looked up in pybullet's data folder; any other
    string is a path relative to ``base_dir`` (the folder of the world file) unless absolute.
    The file is not checked here (see :func:`probrob.sim.assets.check_urdf_assets`).
    """
    if reference.startswith(PYBULLET_DATA_PREFIX):
        return (pybullet_data_dir() / reference[len(PYBULLET_DATA_PREFIX):]).resolve()
    path = Path(reference).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    return path.resolve()
