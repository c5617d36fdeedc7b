"""Everything a comparison leaves on disk, drawn from its results document."""

from __future__ import annotations

import importlib

import os
from pathlib import Path

from probrob.experiments.outputs import write_text_atomic
from probrob.experiments.results import write_json
from probrob.experiments.tables import results_table, summary_line
from probrob.viz.animation import belief_animation
from probrob.viz.figures import belief_snapshots, error_over_time


def write_report(doc: dict, out_dir: str | os.PathLike, *, gif: bool = True,
                 max_frames: int = 60) -> dict[str, Path]:
    """Write ``results.json``, ``table.md``, ``error_over_time.png``, ``belief_snapshots.png``
    and ``belief.gif`` (plus the scenario's own figures, if its spec has any) into ``out_dir``.

    A document without per-step ``traces`` (a custom ``run`` hook's) gets the JSON, the
    table and the scenario's own figures only.

    Returns
    -------
    dict of str to pathlib.Path
        What was written, by short name (``"json"``, ``"table"``, ``"error"``,
        ``"snapshots"``, ``"gif"``, and ``"extra_<i>"``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"json": write_json(doc, out / "results.json")}
    table = out / "table.md"
    write_text_atomic(table, f"{summary_line(doc)}\n\n{results_table(doc)}")
    written["table"] = table
    traces = doc.get("traces") or {}
    if traces.get("error"):             # a custom comparison may have no per-step traces
        written["error"] = out / "error_over_time.png"
        error_over_time(doc, written["error"])
    if traces.get("snapshot_steps"):
        written["snapshots"] = out / "belief_snapshots.png"
        belief_snapshots(doc, written["snapshots"])
        if gif:
            written["gif"] = belief_animation(doc, out / "belief.gif", max_frames=max_frames)
    for i, p in enumerate(_extra_figures(doc, out)):
        written[f"extra_{i}"] = Path(p)
    return written


def _extra_figures(doc: dict, out: Path) -> list:
    from probrob.experiments.registry import get_scenario

    try:
        spec = get_scenario(doc["scenario"])
    except ValueError:          # a spec that was passed to compare() without registering it
        return []
    figures = spec.figures
    if figures is None:
        return []
    if isinstance(figures, str):       # "package.module:function", so experiments need not import viz
        module, _, name = figures.partition(":")
        figures = getattr(importlib.import_module(module), name)
    return list(figures(doc, out))
