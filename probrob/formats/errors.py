"""The one error of a malformed or incomplete file in one of the field's formats."""

from __future__ import annotations

import os

from probrob.core.errors import ProbrobError

__all__ = ["FormatError"]


class FormatError(ProbrobError, ValueError):
    """A file of a recording is missing, malformed or incomplete.

    The message is one line: ``<file>: <where>: <what was expected>``, ``where`` being the
    field (``scene_gt.json: 3[0].cam_t_m2c``) or the line (``line 7``). Readers raise it
    before they return anything, so nothing is half-loaded.

    Attributes
    ----------
    path : str
        The file.
    where : str
        The field or line.
    """

    def __init__(self, path: str | os.PathLike, where: str, message: str) -> None:
        self.path, self.where = str(path), str(where)
        text = " ".join(f"{self.path}: {self.where}: {message}".split())
        super().__init__(text)
