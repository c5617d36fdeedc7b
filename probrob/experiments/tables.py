"""Markdown tables drawn from a results document (never from live objects)."""

from __future__ import annotations

import math
from typing import Any


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    v = float(value)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def _metric_names(doc: dict) -> list[str]:
    names: dict[str, None] = {}
    for entry in doc["estimators"].values():
        names.update(dict.fromkeys(entry.get("metrics", {})))
    return list(names)


def metrics_table(doc: dict, *, digits: int = 3, timing: bool = True) -> str:
    """Markdown table of estimators (rows) by metrics (columns), ``mean ± std`` over runs.

    Parameters
    ----------
    doc : dict
        A results document (live or read back with :func:`read_json`).
    digits : int, default 3
        Significant digits of the means (the std gets two).
    timing : bool, default True
        Add the median wall time of one ``step`` (ms). It is measured on this machine and
        never compared between documents.

    Returns
    -------
    str
        The table, one line per row, with a trailing newline.
    """
    metrics = _metric_names(doc)
    header = ["estimator", *metrics] + (["step ms (median)"] if timing else [])
    rows = [header, ["---"] + ["---:"] * (len(header) - 1)]
    for name, entry in doc["estimators"].items():
        cells = [name]
        for m in metrics:
            s = entry.get("metrics", {}).get(m)
            if s is None:
                cells.append("")
            else:
                cells.append(f"{_fmt(s.get('mean'), digits)} ± {_fmt(s.get('std'), 2)}")
        if timing:
            cells.append(_fmt(entry.get("timing", {}).get("step_ms_median"), 3))
        rows.append(cells)
    return "".join("| " + " | ".join(r) + " |\n" for r in rows)


def summary_line(doc: dict) -> str:
    """One line naming the comparison: scenario, world, runs, steps (if any) and seed."""
    steps = f" of {doc['n_steps']} steps" if doc.get("n_steps") is not None else ""
    return (f"{doc.get('scenario')}: {doc.get('runs')} runs{steps}, "
            f"seed {doc.get('seed')}, world {doc.get('world')}")


def results_table(doc: dict) -> str:
    """The table of ``doc``'s scenario: its spec's ``table`` hook, else :func:`metrics_table`."""
    import importlib

    from probrob.experiments.registry import get_scenario

    try:
        hook = get_scenario(doc["scenario"]).table
    except ValueError:                  # a spec passed to compare() without registering it
        hook = None
    if hook is None:
        return metrics_table(doc)
    if isinstance(hook, str):
        module, _, name = hook.partition(":")
        hook = getattr(importlib.import_module(module), name)
    return hook(doc)
