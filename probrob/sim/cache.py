"""The disk cache of what the scenarios render or fit once: its folder, keys and writes.

Every capability caches under one folder (:func:`default_cache_dir`, a subfolder each:
``localization/``, ``tracking/``, ``recovery/``). A file's name holds a key made from
everything its content depends on (the world file and the files it names, the settings,
the pybullet version), so a changed input gives a new file and a stale one is never read.
Files are written whole to a temporary name and then renamed, so parallel runs that build
the same file at once are safe; a read-only cache is used as no cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any, Callable, TypeVar

import pybullet as p

__all__ = ["default_cache_dir", "cache_folder", "cached", "digest", "world_fingerprint_bytes"]

T = TypeVar("T")


def default_cache_dir() -> Path:
    """``$PROBROB_CACHE_DIR``, else ``$XDG_CACHE_HOME/probrob``, else ``~/.cache/probrob``."""
    if os.environ.get("PROBROB_CACHE_DIR"):
        return Path(os.environ["PROBROB_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "probrob"


def cache_folder(cache_dir: str | os.PathLike | None, subfolder: str = "") -> Path:
    """``cache_dir`` as given (``~`` expanded), else ``default_cache_dir() / subfolder``."""
    if cache_dir is not None:
        return Path(cache_dir).expanduser()
    return default_cache_dir() / subfolder


def cached(path: Path, load: Callable[[Path], T], build: Callable[[], T],
           save: Callable[[T, Path], Any]) -> T:
    """Load ``path`` if it is readable and valid, else build, save atomically and return.

    ``load`` may raise ``OSError``, ``ValueError`` or ``KeyError`` for a file it cannot use
    (truncated, of another size or version): the value is built again and the file replaced.
    ``save(value, tmp)`` writes to a temporary ``.npz`` path beside ``path``.
    """
    if path.is_file():
        try:
            return load(path)
        except (OSError, ValueError, KeyError):
            pass
    value = build()
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
    try:                                    # write whole, then rename: parallel runs are safe
        path.parent.mkdir(parents=True, exist_ok=True)
        save(value, tmp)
        os.replace(tmp, path)
    except OSError:                         # a read-only cache: use the value uncached
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
    return value


def digest(*parts: Any) -> str:
    """16 hex digits of the sha1 of ``parts`` in order: bytes as they are, anything else as
    its ``repr`` (so ``digest(a, b) == digest(a + b)`` for bytes)."""
    h = hashlib.sha1()
    for part in parts:
        h.update(part if isinstance(part, bytes) else repr(part).encode())
    return h.hexdigest()[:16]


def world_fingerprint_bytes(world: Any) -> bytes:
    """sha256 of the world file's bytes, then every file it names (URDFs, textures), then
    pybullet's API version: the part of a cache key that says which world rendered it."""
    spec = world.spec
    h = hashlib.sha256(Path(spec.path).read_bytes())
    assets = sorted({str(b.urdf) for b in spec.bodies if b.urdf is not None}
                    | {str(b.texture) for b in spec.bodies if b.texture is not None}
                    | {str(r.urdf) for r in spec.robots})
    for asset in assets:
        h.update(Path(asset).read_bytes())
    h.update(str(p.getAPIVersion()).encode())
    return h.digest()
