"""Figures drawn from a results document alone (never from live estimators).

matplotlib is imported inside the functions and figures are made with
``matplotlib.figure.Figure`` (no pyplot, no global state): saving renders with Agg, and a
notebook shows the returned figure as is.
"""

from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np

from probrob.experiments.outputs import save_figure


# -- reading the document ------------------------------------------------------------------
def as_array(nested: Any) -> np.ndarray:
    """Nested lists (``None`` for NaN, ragged allowed) as a float array padded with NaN."""
    if not isinstance(nested, list) or not nested or not isinstance(nested[0], list):
        return np.array([np.nan if v is None else v for v in (nested or [])], dtype=np.float64)
    rows = [as_array(r) for r in nested]
    n = max(r.shape[0] for r in rows)
    out = np.full((len(rows), n, *rows[0].shape[1:]), np.nan)
    for i, r in enumerate(rows):
        out[i, : r.shape[0]] = r
    return out


def estimator_colors(doc: dict) -> dict[str, str]:
    """A fixed matplotlib colour per estimator, in document order."""
    return {name: f"C{i % 10}" for i, name in enumerate(doc["estimators"])}


def truth_at(doc: dict, step: int, run: int = 0, dim: int = 0) -> float:
    truth = doc["traces"]["truth"][run][step]
    value = truth[dim] if isinstance(truth, list) else truth
    return float("nan") if value is None else float(value)


def x_range(doc: dict, steps: Sequence[int] | None = None, dim: int = 0) -> tuple[float, float]:
    """The x-axis of belief plots: the scenario's own extent if it gives one, else the data's."""
    info = doc.get("scenario_info") or {}
    if "x_range" in info:
        lo, hi = info["x_range"]
        return float(lo), float(hi)
    traces = doc["traces"]
    steps = traces["snapshot_steps"] if steps is None else steps
    values = [truth_at(doc, s, dim=dim) for s in steps]
    for snaps in traces["snapshots"].values():
        for s in snaps:
            if s.get("step") in steps:
                values += [v for v in s.get("x", []) + s.get("edges", []) if v is not None]
                if s.get("mean") is not None and s.get("std") is not None:
                    values += [s["mean"] - 3 * s["std"], s["mean"] + 3 * s["std"]]
    v = np.asarray([x for x in values if np.isfinite(x)])
    if v.size == 0:
        return -1.0, 1.0
    pad = 0.05 * max(float(np.ptp(v)), 1e-3)
    return float(v.min() - pad), float(v.max() + pad)


def _save(fig: Any, path: str | os.PathLike | None, dpi: int = 120) -> None:
    if path is not None:
        save_figure(fig, path, dpi=dpi, bbox_inches="tight")


# -- error over time ---------------------------------------------------------------------
def error_over_time(doc: dict, path: str | os.PathLike | None = None, *, log_y: bool = False) -> Any:
    """Median error per step with the inter-quartile band across runs, one line per estimator.

    Parameters
    ----------
    doc : dict
        Results document with ``traces.error``.
    path : path, optional
        Where to save the PNG.
    log_y : bool, default False
        Logarithmic error axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    traces = doc["traces"]
    steps = np.asarray(traces["steps"])
    colors = estimator_colors(doc)
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.add_subplot()
    for name, runs in traces["error"].items():
        err = as_array(runs)                                   # (runs, n_steps + 1)
        with np.errstate(all="ignore"):
            q25, q50, q75 = np.nanpercentile(err, [25, 50, 75], axis=0)
        ax.fill_between(steps, q25, q75, color=colors[name], alpha=0.25, linewidth=0)
        ax.plot(steps, q50, color=colors[name], label=f"{name} (median, IQR)")
    ax.set_xlabel("step")
    ax.set_ylabel(traces.get("error_label", "error"))
    if log_y:
        ax.set_yscale("log")
    ax.set_title(f"{doc['scenario']}: {doc['runs']} runs, seed {doc['seed']}")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(alpha=0.3)
    _save(fig, path)
    return fig


# -- beliefs -------------------------------------------------------------------------------
def draw_snapshot(ax: Any, snap: dict, *, color: str, label: str, xlim: tuple[float, float]) -> None:
    """Draw one belief snapshot (grid line, particle histogram or Gaussian curve) on ``ax``."""
    kind = snap.get("kind")
    if kind == "grid":
        x, d = as_array(snap["x"]), as_array(snap["density"])
        ax.plot(x, d, color=color, label=f"{label} (grid)", linewidth=1.2)
    elif kind == "particle":
        ax.stairs(as_array(snap["density"]), as_array(snap["edges"]), color=color, fill=True,
                  alpha=0.35, label=f"{label} (particles)")
    elif snap.get("mean") is not None and snap.get("std") not in (None, 0.0):
        m, s = float(snap["mean"]), float(snap["std"])
        x = np.linspace(xlim[0], xlim[1], 400)
        pdf = np.exp(-0.5 * ((x - m) / s) ** 2) / (s * np.sqrt(2 * np.pi))
        style = "-" if kind == "gaussian" else ":"
        ax.plot(x, pdf, style, color=color, linewidth=2.4, alpha=0.8, label=f"{label} ({'Gaussian' if kind == 'gaussian' else 'moments'})")


def shade_doors(ax: Any, door_centers: Sequence[float], door_width: float) -> list[Any]:
    """One grey band per door, ``[c - w/2, c + w/2]`` along x, behind everything else.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    door_centers : sequence of float
        Door centres along the corridor (m), as ``CorridorMap.door_centers``.
    door_width : float
        Width of every door (m), positive.

    Returns
    -------
    list of matplotlib.patches.Rectangle
        The bands, in the order of ``door_centers``.
    """
    width = float(door_width)
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"door_width: expected a positive width in metres, got {door_width!r}")
    centers = np.asarray(door_centers, dtype=np.float64).reshape(-1)
    return [ax.axvspan(c - width / 2, c + width / 2, color="0.85", zorder=0) for c in centers]


def draw_landmarks(ax: Any, doc: dict) -> None:
    """Shade the doors (or any ``door_centers``/``door_width`` the scenario describes)."""
    info = doc.get("scenario_info") or {}
    if info.get("door_width"):
        shade_doors(ax, info.get("door_centers", []), info["door_width"])


def draw_belief_panel(ax: Any, doc: dict, step: int, xlim: tuple[float, float]) -> None:
    """Every estimator's snapshot at ``step`` (run 0) with the truth as a dashed line."""
    colors = estimator_colors(doc)
    draw_landmarks(ax, doc)
    for name, snaps in doc["traces"]["snapshots"].items():
        for snap in snaps:
            if snap.get("step") == step:
                draw_snapshot(ax, snap, color=colors[name], label=name, xlim=xlim)
    ax.axvline(truth_at(doc, step), color="k", linestyle="--", linewidth=1.0, label="truth")
    ax.set_xlim(*xlim)
    ax.set_title(f"step {step}", fontsize="medium")


def pick_steps(available: Sequence[int], n: int) -> list[int]:
    """``n`` steps spread evenly over ``available`` (all of them if there are fewer)."""
    available = list(available)
    if len(available) <= n:
        return available
    idx = np.round(np.linspace(0, len(available) - 1, n)).astype(int)
    return [available[i] for i in dict.fromkeys(idx.tolist())]


def belief_snapshots(doc: dict, path: str | os.PathLike | None = None, *, n_panels: int = 4,
                     steps: Sequence[int] | None = None) -> Any:
    """Grid, particle and Gaussian beliefs of run 0 over x at a few steps, truth marked.

    Parameters
    ----------
    doc : dict
        Results document with ``traces.snapshots``.
    path : path, optional
        Where to save the PNG.
    n_panels : int, default 4
        Number of steps shown (spread evenly over the stored snapshots).
    steps : sequence of int, optional
        Exactly these steps instead (each must be in ``traces.snapshot_steps``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    available = doc["traces"]["snapshot_steps"]
    if steps is None:
        steps = pick_steps(available, n_panels)
    missing = [s for s in steps if s not in available]
    if missing or not steps:
        raise ValueError(f"steps: expected steps among the stored snapshots {available}, got {list(steps)}")
    xlim = x_range(doc, steps)
    fig = Figure(figsize=(3.2 * len(steps), 3.6), layout="constrained")
    axes = fig.subplots(1, len(steps), sharey=False, squeeze=False)[0]
    for ax, step in zip(axes, steps):
        draw_belief_panel(ax, doc, step, xlim)
        ax.set_xlabel("x")
    axes[0].set_ylabel("density")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 5), fontsize="small")
    fig.suptitle(f"{doc['scenario']}: beliefs of run 0")
    _save(fig, path)
    return fig
