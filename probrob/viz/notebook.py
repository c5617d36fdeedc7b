"""Helpers of the coursework notebooks: Markdown tables, and whether PyBullet is there.

:func:`markdown_table` returns the text (no IPython needed); :func:`show_table` displays it
in Jupyter (IPython is imported when it is called). The tables of a results document are
:func:`probrob.experiments.metrics_table` and the scenarios' own table functions.
:func:`have_sim` tells a notebook whether it can render (the ``sim`` extra); without it the
notebooks replay the recordings that ship with probrob (:func:`probrob.recordings.shipped`).
"""

from __future__ import annotations

import importlib.util
from typing import Any, Iterable, Sequence

__all__ = ["markdown_table", "show_table", "have_sim", "compare_or_replay"]


def have_sim() -> bool:
    """Whether PyBullet (the ``probrob[sim]`` extra) is importable, without importing it."""
    return importlib.util.find_spec("pybullet") is not None


def _cell(value: Any) -> str:
    # a "|" inside a cell would end it; a line break would end the row
    return str(value).replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[Any], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown (GitHub) table: the header, a rule, one line per row.

    Parameters
    ----------
    header : sequence
        Column titles (at least one).
    rows : iterable of sequences
        Cells, already formatted (``str()`` of anything else); each row as long as the header.

    Returns
    -------
    str
        The table, lines joined by ``\\n``, no trailing newline.

    Examples
    --------
    >>> print(markdown_table(["method", "error (mm)"], [["icp", "1.2"], ["ransac", 4]]))
    | method | error (mm) |
    |---|---|
    | icp | 1.2 |
    | ransac | 4 |
    """
    header = list(header)
    if not header:
        raise ValueError("header: expected at least one column title, got none")
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    for i, row in enumerate(rows):
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"rows[{i}]: expected {len(header)} cells (one per column of the "
                             f"header), got {len(row)}")
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return "\n".join(lines)


def show_table(header: Sequence[Any], rows: Iterable[Sequence[Any]]) -> None:
    """Display :func:`markdown_table` ``(header, rows)`` in the notebook (IPython's display)."""
    from IPython.display import Markdown, display

    display(Markdown(markdown_table(header, rows)))


def compare_or_replay(scenario: str, **compare_kwargs: Any) -> dict:
    """``compare(scenario, **compare_kwargs)`` with PyBullet; without it, the replay of the
    recording of ``scenario`` that ships with probrob, said in one printed line.

    The shipped recording holds the episodes of the notebooks' fast mode
    (:data:`probrob.recordings.shipped.SHIPPED`), so in fast mode the replay's document is the
    live one, metric for metric. Of ``compare_kwargs`` only ``estimators`` applies to a replay.
    """
    if have_sim():
        from probrob.experiments import compare

        return compare(scenario, **compare_kwargs)
    from probrob.recordings import compare_recorded, shipped
    from probrob.recordings.shipped import SHIPPED

    settings = SHIPPED.get(scenario)
    path = shipped(scenario)
    print(f"PyBullet is not installed: {scenario!r} replays the recording shipped with probrob "
          f"({settings.runs} fast-mode runs at seed {settings.seed})")
    return compare_recorded(settings.scenario, path, compare_kwargs.get("estimators"))
