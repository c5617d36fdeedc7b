"""Figures of ``probrob compare tracking``, drawn from the results document only.

* :func:`errors_over_time` -- translation (mm) and orientation (deg) error per step, one
  row per object, one line per estimator (mean over that object's runs, thin lines: runs);
* :func:`add_bars` -- final ADD and ADD-S per object and estimator (bars: mean over runs,
  whiskers: std);
* :func:`uncertainty_over_time` -- the filter's translation (mm) and orientation (deg)
  spread and the log-likelihood of the true orientation per step (mean over all runs per
  estimator; documents without these traces draw nothing).

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from probrob.experiments.outputs import save_figure, write_text_atomic

__all__ = ["errors_over_time", "add_bars", "uncertainty_over_time", "tracking_figures"]


def _check(doc: dict) -> list[str]:
    ests = list(doc.get("estimators", {}))
    if not ests or "object_index" not in doc["estimators"][ests[0]]["metrics"]:
        raise ValueError("doc: expected a tracking results document (no object_index metric)")
    return ests


def _traces(doc: dict, est: str, prefix: str) -> dict[str, np.ndarray]:
    """Per object: array (runs, n_steps + 1) of the per-step metric ``prefix_kk``."""
    from probrob.experiments.tracking import per_object

    m = doc["estimators"][est]["metrics"]
    keys = sorted(k for k in m if k.startswith(prefix))
    per = [per_object(doc, est, k) for k in keys]
    return {obj: np.array([p[obj] for p in per]).T for obj in per[0]} if per else {}


def _save(fig: Any, path: str | os.PathLike | None) -> None:
    if path is not None:
        save_figure(fig, path, dpi=100)


def errors_over_time(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Rows: objects; columns: translation error (mm), orientation error (deg) per step.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    ests = _check(doc)
    data = {e: (_traces(doc, e, "t_err_mm_"), _traces(doc, e, "r_err_deg_")) for e in ests}
    objects = sorted(data[ests[0]][0])
    fig = Figure(figsize=(8.0, 1.9 * len(objects) + 0.6), layout="constrained")
    axes = fig.subplots(len(objects), 2, squeeze=False, sharex=True)
    colors = {e: f"C{i}" for i, e in enumerate(ests)}
    for r, obj in enumerate(objects):
        for c, label in enumerate(("translation error (mm)", "orientation error (deg)")):
            ax = axes[r, c]
            for e in ests:
                runs = data[e][c][obj]
                steps = np.arange(runs.shape[1])
                for run in runs:
                    ax.plot(steps, run, color=colors[e], lw=0.6, alpha=0.35)
                ax.plot(steps, runs.mean(axis=0), color=colors[e], lw=2,
                        label=f"{e} ({runs.shape[0]} runs)")
            ax.set_ylabel(label if c == 0 else "deg")
            ax.set_title(f"{obj}: {label}", fontsize=9)
            ax.grid(alpha=0.3)
            if c == 1:
                ax.set_ylim(0, 180)
        axes[r, 0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("step")
    _save(fig, path)
    return fig


def add_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Final ADD and ADD-S (mm) per object, one bar per estimator (mean +- std over runs).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from probrob.experiments.tracking import per_object

    ests = _check(doc)
    panels = (("add_final_mm", "final ADD (mm)"), ("adds_final_mm", "final ADD-S (mm)"))
    objects = sorted(per_object(doc, ests[0], "add_final_mm"))
    fig = Figure(figsize=(max(6.0, 1.0 * len(objects) + 2), 6.0), layout="constrained")
    axes = fig.subplots(2, 1, squeeze=False)[:, 0]
    width = 0.8 / len(ests)
    x = np.arange(len(objects))
    for ax, (key, label) in zip(axes, panels):
        for j, e in enumerate(ests):
            per = per_object(doc, e, key)
            mean = [np.mean(per[o]) for o in objects]
            std = [np.std(per[o]) for o in objects]
            ax.bar(x + (j - (len(ests) - 1) / 2) * width, mean, width, yerr=std, capsize=3,
                   label=e, color=f"C{j}")
        ax.set_xticks(x, objects, rotation=20)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    _save(fig, path)
    return fig


_UNCERTAINTY = (("t_spread_mm_", "translation spread (mm)"),
                ("r_spread_deg_", "orientation spread (deg)"),
                ("loglik_", "log R_t(true bin) + log N"))


def uncertainty_over_time(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Three panels over the steps: translation spread, orientation spread and the
    orientation log-likelihood of the truth (0: uniform), one line per estimator (mean over
    its runs, band: 25-75 %).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    ests = _check(doc)
    fig = Figure(figsize=(11.0, 3.2), layout="constrained")
    axes = fig.subplots(1, 3, squeeze=False)[0]
    for c, (prefix, label) in enumerate(_UNCERTAINTY):
        ax = axes[c]
        for j, e in enumerate(ests):
            m = doc["estimators"][e]["metrics"]
            keys = sorted(k for k in m if k.startswith(prefix) and k[len(prefix):].isdigit())
            if not keys:
                continue
            runs = np.array([m[k]["runs"] for k in keys], dtype=float)      # (steps, runs)
            steps = np.arange(len(keys))
            ax.plot(steps, runs.mean(axis=1), color=f"C{j}", lw=2, label=e)
            ax.fill_between(steps, *np.percentile(runs, [25, 75], axis=1), color=f"C{j}",
                            alpha=0.15)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
    if axes[0].lines:
        axes[0].legend(fontsize=7)
    _save(fig, path)
    return fig


def tracking_figures(doc: dict, out_dir: Any) -> list:
    """The spec's figures: ``tracking_table.md``, ``tracking_errors.png``, ``tracking_add.png``,
    ``tracking_uncertainty.png``."""
    from pathlib import Path

    from probrob.experiments.tracking import tracking_table

    out = Path(out_dir)
    table = out / "tracking_table.md"
    write_text_atomic(table, tracking_table(doc))
    errors, bars = out / "tracking_errors.png", out / "tracking_add.png"
    errors_over_time(doc, errors)
    add_bars(doc, bars)
    spread = out / "tracking_uncertainty.png"
    uncertainty_over_time(doc, spread)
    return [table, errors, bars, spread]
