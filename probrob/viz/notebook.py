"""Tables for the coursework notebooks: rows of already formatted cells as Markdown.

:func:`markdown_table` returns the text (no IPython needed); :func:`show_table` displays it
in Jupyter (IPython is imported when it is called). The tables of a results document are
:func:`probrob.experiments.metrics_table` and the scenarios' own table functions.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

__all__ = ["markdown_table", "show_table"]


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
