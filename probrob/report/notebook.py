"""The report's viewers inline in a notebook, and controls that rerun a short episode.

:func:`show_report` displays the same figures as ``report.html`` through plotly's notebook
renderers (Jupyter, JupyterLab, VS Code, Colab; plotly.js comes with the ``plotly`` package,
so nothing is fetched). :func:`rerun_panel` puts ipywidgets controls (particle count, noise,
number of cameras, ...) above an output area; each press of its button calls ``run`` with
the controls' values and shows the document it returns.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

__all__ = ["RerunPanel", "captured_outputs", "figure", "rerun_panel", "show_report"]


def figure(fig: dict) -> Any:
    """A :class:`plotly.graph_objects.Figure` of one of the report's figure dicts."""
    import plotly.graph_objects as go

    from probrob.report.page import jsonable

    return go.Figure(jsonable(fig))


def show_report(doc: dict, sections: Iterable[str] | None = None) -> list:
    """Display the report's figures of ``doc`` inline; returns the plotly figures shown.

    ``sections`` picks by heading words (``"belief"``, ``"error"``, ``"world"``); all if None.
    """
    from IPython.display import Markdown, display

    from probrob.report import attach_scene, report_figures

    try:
        attach_scene(doc)
    except (ImportError, OSError, ValueError):   # no world file to read: no 3-D world
        pass
    wanted = None if sections is None else [s.lower() for s in sections]
    shown = []
    for heading, figs in report_figures(doc):
        if wanted is not None and not any(w in heading.lower() for w in wanted):
            continue
        for title, fig in figs:
            display(Markdown(f"**{title}**"))
            f = figure(fig)
            f.show()
            shown.append(f)
    return shown


class RerunPanel:
    """Controls, a button and an output area; :meth:`rerun` runs and shows one episode."""

    def __init__(self, run: Callable[..., dict], controls: dict[str, Any],
                 show: Callable[[dict], Any] | None = None, description: str = "rerun"):
        import ipywidgets as widgets

        if not controls:
            raise ValueError("controls: expected at least one ipywidgets control by keyword")
        self.run, self.controls = run, dict(controls)
        self.show = show if show is not None else (lambda doc: show_report(doc, ["belief"]))
        self.button = widgets.Button(description=description, button_style="primary")
        self.output = widgets.Output()
        self.button.on_click(lambda _: self.rerun())
        self.widget = widgets.VBox([widgets.HBox(list(self.controls.values()) + [self.button]),
                                    self.output])
        self.doc: dict | None = None

    def values(self) -> dict[str, Any]:
        """The controls' current values by keyword."""
        return {name: w.value for name, w in self.controls.items()}

    def rerun(self) -> dict:
        """Call ``run(**values)``, show its document in the output area and return it.

        The figures are captured in the kernel (IPython's ``capture_output``) and handed to
        the output area in one update of its ``outputs``; the area never captures a running
        cell's messages itself (``with output:``). That capture makes a front end echo every
        captured message back to the kernel while the cell runs, which nbclient does on the
        socket that is waiting for the cell's reply: there the reply was intermittently never
        seen, and the notebook hung.
        """
        from IPython.utils.capture import capture_output

        self.output.outputs = ()
        self.doc = self.run(**self.values())     # errors reach the caller
        with capture_output(stdout=True, stderr=True, display=True) as captured:
            self.show(self.doc)
        self.output.outputs = captured_outputs(captured)
        return self.doc

    def _ipython_display_(self) -> None:
        from IPython.display import display

        display(self.widget)


def captured_outputs(captured: Any) -> tuple[dict, ...]:
    """IPython's :class:`~IPython.utils.capture.CapturedIO` as output-area entries (nbformat
    ``display_data`` and ``stream`` outputs), displays first."""
    out: list[dict] = [{"output_type": "display_data", "data": o.data, "metadata": o.metadata or {}}
                       for o in captured.outputs]
    for name, text in (("stdout", captured.stdout), ("stderr", captured.stderr)):
        if text:
            out.append({"output_type": "stream", "name": name, "text": text})
    return tuple(out)


def rerun_panel(run: Callable[..., dict], *, show: Callable[[dict], Any] | None = None,
                **controls: Any) -> RerunPanel:
    """:class:`RerunPanel` of ``run`` with ``controls`` (``name=ipywidgets control``)."""
    return RerunPanel(run, controls, show=show)
