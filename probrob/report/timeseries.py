"""Errors and spreads over time: every run, and the median with its inter-quartile band.

Drawn from ``doc["traces"]`` alone (see :mod:`probrob.experiments.results`). One colour per
estimator; clicking an estimator in the legend hides or shows all of its lines (plotly's
``legendgroup``), double-clicking isolates it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: plotly's default colour sequence ("Plotly" qualitative), one per estimator.
COLORS = ("#636efa", "#ef553b", "#00cc96", "#ab63fa", "#ffa15a", "#19d3f3", "#ff6692",
          "#b6e880", "#ff97ff", "#fecb52")


def color_of(i: int) -> str:
    """The colour of the ``i``-th estimator of a document."""
    return COLORS[i % len(COLORS)]


def _rgba(hex_color: str, alpha: float) -> str:
    r, g, b = (int(hex_color[k:k + 2], 16) for k in (1, 3, 5))
    return f"rgba({r},{g},{b},{alpha})"


def _array(runs: Any) -> np.ndarray:
    """``[run][step]`` lists (``None`` for NaN) as a float array of shape (runs, steps)."""
    return np.array([[np.nan if v is None else float(v) for v in run] for run in runs], dtype=np.float64)


def _quantiles(values: np.ndarray) -> tuple[np.ndarray, ...]:
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # an all-NaN step stays NaN
            return tuple(np.nanpercentile(values, q, axis=0) for q in (25, 50, 75))


def over_time(doc: dict, key: str, ylabel: str, *, aggregate: bool) -> dict | None:
    """A plotly figure (dict) of ``doc["traces"][key]`` (``"error"`` or ``"spread"``).

    ``aggregate=False`` draws every run as a thin line; ``True`` draws the median over the
    runs and the band between the quartiles. None if the document has no such traces.
    """
    traces = doc.get("traces") or {}
    series = traces.get(key) or {}
    if not series:
        return None
    steps = np.asarray(traces.get("steps") or [], dtype=np.float64)
    data: list[dict] = []
    for i, (name, runs) in enumerate(series.items()):
        values, color = _array(runs), color_of(i)
        x = steps if steps.size == values.shape[1] else np.arange(values.shape[1])
        if aggregate:
            q25, q50, q75 = _quantiles(values)
            data.append(dict(type="scatter", x=np.concatenate([x, x[::-1]]),
                             y=np.concatenate([q75, q25[::-1]]), fill="toself", mode="lines",
                             line=dict(width=0), fillcolor=_rgba(color, 0.18), hoverinfo="skip",
                             legendgroup=name, showlegend=False, name=f"{name} quartiles"))
            data.append(dict(type="scatter", x=x, y=q50, mode="lines", name=name, legendgroup=name,
                             line=dict(color=color, width=2.5),
                             hovertemplate=f"{name}<br>step %{{x}}<br>median %{{y:.4g}}<extra></extra>"))
            continue
        for r, row in enumerate(values):
            data.append(dict(type="scatter", x=x, y=row, mode="lines", name=name, legendgroup=name,
                             showlegend=r == 0, line=dict(color=color, width=1.2), opacity=0.7,
                             hovertemplate=f"{name} run {r}<br>step %{{x}}<br>%{{y:.4g}}<extra></extra>"))
    what = "median and quartiles over" if aggregate else "each of"
    layout = dict(title=dict(text=f"{ylabel}: {what} {doc.get('runs')} runs"),
                  xaxis=dict(title=dict(text="step")), yaxis=dict(title=dict(text=ylabel)),
                  hovermode="closest", height=420, margin=dict(l=60, r=20, t=50, b=50),
                  legend=dict(title=dict(text="estimator (click to toggle)")))
    return {"data": data, "layout": layout}


def time_figures(doc: dict) -> list[tuple[str, dict]]:
    """``(title, figure)`` of the errors and spreads, aggregated and per run."""
    label = (doc.get("traces") or {}).get("error_label") or "error"
    out = []
    for key, ylabel in (("error", label), ("spread", "spread (the estimate's own uncertainty)")):
        for aggregate in (True, False):
            fig = over_time(doc, key, ylabel, aggregate=aggregate)
            if fig is not None:
                out.append((f"{key} over time ({'aggregated' if aggregate else 'per run'})", fig))
    for key in ("success_rate", "detection_rate"):
        fig = per_fault_figure(doc, key)
        if fig is not None:
            out.append((f"{key} per fault set", fig))
    return out


def per_fault_figure(doc: dict, key: str = "success_rate") -> dict | None:
    """Grouped bars of ``per_fault[fault][key]`` for every estimator (the recovery
    comparison's error-handling levels), one group per fault set; None without them."""
    ests = {n: e["per_fault"] for n, e in (doc.get("estimators") or {}).items()
            if isinstance(e.get("per_fault"), dict)}
    if not ests:
        return None
    faults = list(dict.fromkeys(f for pf in ests.values() for f in pf))
    data = [dict(type="bar", x=faults, y=[(pf.get(f) or {}).get(key) for f in faults], name=name,
                 marker=dict(color=color_of(i)),
                 hovertemplate=f"{name}<br>%{{x}}: %{{y:.3g}}<extra></extra>")
            for i, (name, pf) in enumerate(ests.items())]
    layout = dict(title=dict(text=f"{key} per fault set"), barmode="group", height=420,
                  yaxis=dict(title=dict(text=key)), legend=dict(title=dict(text="click to toggle")))
    return {"data": data, "layout": layout}
