"""Files a comparison writes: never half-written, and their places checked before any work.

Every file of a report (``results.json``, the tables, the figures, the saved runs) is
written to a temporary file in its own folder and then renamed over the target
(:func:`os.replace`, atomic on POSIX and Windows within one file system): a reader sees
the old file or the new one, never a part. A process killed mid-write leaves only a
hidden ``.NAME.*.tmp`` file, which the next write of the same report does not read.

:func:`check_output_dir` and :func:`check_output_file` find an unusable output place
(a file where a folder must be, a folder that cannot be written) before the first episode
runs, with one line naming the option and the path.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

#: Suffix of the temporary files :func:`atomic_path` makes (``.NAME.<random>.tmp.SUFFIX``).
TMP_MARK = ".tmp"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path next to ``path`` that becomes ``path`` when the block ends without error.

    The temporary name keeps ``path``'s suffix, so writers that infer the format from it
    (``savefig``, Pillow) write the same bytes. On an error (or an interruption) the
    temporary file is removed and ``path`` is left as it was. Parent folders are created.

    Example
    -------
    >>> with atomic_path(out / "figure.png") as tmp:     # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f"{TMP_MARK}{path.suffix}")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_path`; return ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def _first_existing(path: Path, option: str) -> Path:
    """The nearest ancestor of ``path`` (itself included) that exists; it must be a folder."""
    for p in (path, *path.parents):
        if p.exists():
            return p
        if p.is_symlink():          # a dangling link: writing through it goes elsewhere
            raise ValueError(f"{option}: {path} goes through the dangling symbolic link {p}")
    return Path.cwd()


def _check_writable(folder: Path, option: str, path: Path) -> None:
    """Create and remove a file in ``folder`` (``os.access`` says yes to root on read-only mounts)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".probrob-probe.")
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise ValueError(f"{option}: cannot write into {folder} for {path} "
                         f"({exc.strerror or type(exc).__name__})") from None


def check_output_dir(path: str | os.PathLike, option: str = "out") -> Path:
    """Check that ``path`` is (or can be made) a writable folder; return it.

    Nothing is created: the nearest existing ancestor must be a folder one can write in
    (``path`` itself if it exists).

    Raises
    ------
    ValueError
        Naming ``option`` and the path: ``path`` or one of its parents is a file, or the
        folder cannot be written.
    """
    path = Path(path)
    found = _first_existing(path, option)
    if not found.is_dir():
        what = "is a file" if found == path else f"is inside {found}, which is a file"
        raise ValueError(f"{option}: {path} {what}; expected a folder")
    _check_writable(found, option, path)
    return path


def check_output_file(path: str | os.PathLike, option: str = "json") -> Path:
    """Check that a file can be written at ``path`` (its folder exists or can be made); return it.

    Raises
    ------
    ValueError
        Naming ``option`` and the path: ``path`` is a folder, one of its parents is a file,
        or its folder cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option}: {path} is a folder; expected a file name")
    found = _first_existing(path.parent, option)
    if not found.is_dir():
        raise ValueError(f"{option}: {path} is inside {found}, which is a file; expected a folder there")
    _check_writable(found, option, path)
    return path


def save_figure(fig: Any, path: str | os.PathLike, **savefig_kwargs: Any) -> Path:
    """``fig.savefig`` through :func:`atomic_path`, in the format ``path``'s suffix names."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix[1:] or None, **savefig_kwargs)
    return path
