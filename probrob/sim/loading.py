"""pybullet's loaders with their failures as :class:`~probrob.core.errors.WorldError`.

``p.loadURDF``, ``p.loadTexture`` and ``p.createVisualShape`` raise a bare ``pybullet.error``
("Cannot load URDF file.") that names no file; these wrappers catch it where it happens and
name the asset's path and, for an asset of a world file, the file and its key. The world
file's own checks (:mod:`probrob.sim.assets`) refuse most bad assets before this point;
these catch what only pybullet's parser finds (a ``<robot>`` without links, say).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pybullet as p

from probrob.core.errors import WorldError


def _failure(what: str, path: str | os.PathLike, err: Exception,
             file: str | os.PathLike | None, key: str | None) -> WorldError:
    where = f"{os.fspath(file)}: key '{key}': " if file is not None and key is not None else ""
    return WorldError(f"{where}pybullet could not load the {what} {Path(path)}: {err}")


def load_urdf(path: str | os.PathLike, *args: Any, file: str | os.PathLike | None = None,
              key: str | None = None, **kwargs: Any) -> int:
    """``p.loadURDF(str(path), *args, **kwargs)``; a failure is a WorldError naming ``path``."""
    try:
        return p.loadURDF(os.fspath(path), *args, **kwargs)
    except p.error as err:
        raise _failure("URDF", path, err, file, key) from None


def load_texture(path: str | os.PathLike, *, file: str | os.PathLike | None = None,
                 key: str | None = None, **kwargs: Any) -> int:
    """``p.loadTexture(str(path), **kwargs)``; a failure is a WorldError naming ``path``."""
    try:
        texture = p.loadTexture(os.fspath(path), **kwargs)
    except p.error as err:
        raise _failure("texture", path, err, file, key) from None
    if texture < 0:
        raise _failure("texture", path, RuntimeError(f"texture id {texture}"), file, key)
    return texture


def mesh_visual_shape(path: str | os.PathLike, *, file: str | os.PathLike | None = None,
                      key: str | None = None, **kwargs: Any) -> int:
    """``p.createVisualShape(p.GEOM_MESH, fileName=str(path), **kwargs)``; a failure (an
    exception or a negative shape id) is a WorldError naming ``path``."""
    try:
        shape = p.createVisualShape(p.GEOM_MESH, fileName=os.fspath(path), **kwargs)
    except p.error as err:
        raise _failure("mesh", path, err, file, key) from None
    if shape < 0:
        raise _failure("mesh", path, RuntimeError(f"shape id {shape}"), file, key)
    return shape
