"""Interactive results: one offline HTML page per comparison, and the same viewers inline.

:func:`build_report` turns a results document (:mod:`probrob.experiments.results`) into a
self-contained page: the sortable table, the settings, versions and seeds, the errors and
spreads over time (per run and aggregated), each lecture's belief viewer with a step slider
and a play button, and the world in 3-D. :func:`write_report_html` writes it;
``probrob report results.json`` rebuilds it from the document alone.

Plotting library: plotly (plotly.py 7 with the plotly.js it bundles). It draws 2-D and 3-D
(``scatter3d``, ``mesh3d``) with zoom, hover and legend toggles, has animation frames with a
slider and play button built in, renders the same figures inline in Jupyter, JupyterLab,
VS Code and Colab, and its whole JavaScript can be inlined, so a page works offline.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from probrob.report.beliefs import belief_viewers
from probrob.report.page import render_page
from probrob.report.scene import attach_scene, scene_of, world_figure
from probrob.report.timeseries import time_figures

__all__ = ["attach_scene", "build_report", "report_figures", "scene_of", "write_report_html"]


def report_figures(doc: dict) -> list[tuple[str, list[tuple[str, dict]]]]:
    """The page's sections: ``(heading, [(title, plotly figure dict), ...])``."""
    scene = doc.get("scene")
    heading = "Errors and spreads over time" if doc.get("traces") else "Results per fault set"
    return [(heading, time_figures(doc)),
            ("The belief over time", belief_viewers(doc)),
            ("The world in 3-D", [("world", world_figure(scene))] if scene and scene.get("bodies") else [])]


def build_report(doc: dict) -> str:
    """The HTML page of ``doc`` (a results document, live or read back)."""
    if not isinstance(doc, dict) or "scenario" not in doc or "estimators" not in doc:
        raise ValueError("doc: expected a probrob results document (a dict with 'scenario' "
                         "and 'estimators')")
    return render_page(doc, report_figures(doc))


def write_report_html(doc: dict, path: str | os.PathLike) -> Path:
    """Write :func:`build_report` ``(doc)`` to ``path`` (parents created; replaced atomically)."""
    path = Path(path)
    text = build_report(doc)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def add_report(doc: dict, out_dir: str | os.PathLike, *, html: bool = True) -> Path | None:
    """What ``probrob compare`` does after the comparison: put the world's scene into ``doc``
    (:func:`attach_scene`, so the results document written next carries it) and, unless
    ``html`` is False (``--no-figures``), write ``out_dir/report.html``; returns its path.

    The comparison is what took the time: if the scene or the page fails, a
    ``RuntimeWarning`` says why and the results are still written (None is returned; the
    page can be made later with ``probrob report``).
    """
    try:
        attach_scene(doc)
        return write_report_html(doc, Path(out_dir) / "report.html") if html else None
    except Exception as exc:           # noqa: BLE001 -- reported, never losing the results
        warnings.warn(f"report.html not written ({type(exc).__name__}: {exc}); the results are; "
                      "rebuild the page with `probrob report results.json`", RuntimeWarning, stacklevel=2)
        return None
