"""Figures of ``probrob compare recovery_nbv``, drawn from the results document only.

* :func:`entropy_figure` -- left: the belief's entropy before and after the move per
  strategy (orientation and translation parts stacked, mean over runs); right: the
  planner's expected reduction against the realised one, one point per run and strategy;
* :func:`pose_error_figure` -- translation (mm), orientation (deg) error and ADD-S (mm, the
  symmetric objects' fair measure) after the move per strategy (points: runs, bar:
  median), the error before the move for reference.

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from probrob.experiments.outputs import save_figure, write_text_atomic

__all__ = ["entropy_figure", "pose_error_figure", "nbv_figures"]


def _check(doc: dict) -> list[str]:
    ests = list(doc.get("estimators", {}))
    if not ests or "realised_reduction_nats" not in doc["estimators"][ests[0]]["metrics"]:
        raise ValueError("doc: expected a recovery_nbv results document "
                         "(no realised_reduction_nats metric)")
    return ests


def _runs(doc: dict, est: str, key: str) -> np.ndarray:
    return np.asarray(doc["estimators"][est]["metrics"][key]["runs"], dtype=np.float64)


def _save(fig: Any, path: str | os.PathLike | None) -> None:
    if path is not None:
        save_figure(fig, path, dpi=100)


def entropy_figure(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Entropy before/after per strategy and expected vs realised reduction.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    ests = _check(doc)
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax, ax2 = fig.subplots(1, 2)
    labels = ["before"] + ests
    rot = [np.mean(_runs(doc, ests[0], "orientation_entropy_before_nats"))] + \
        [np.mean(_runs(doc, e, "orientation_entropy_after_nats")) for e in ests]
    tr = [np.mean(_runs(doc, ests[0], "translation_entropy_before_nats"))] + \
        [np.mean(_runs(doc, e, "translation_entropy_after_nats")) for e in ests]
    x = np.arange(len(labels))
    ax.bar(x, rot, 0.6, label="orientation H_R", color="C0")
    ax.bar(x, tr, 0.6, bottom=rot, label="translation H_T (1 mm cells)", color="C1")
    ax.set_xticks(x, labels)
    ax.set_ylabel("entropy (nats), mean over runs")
    ax.set_title(f"belief entropy before and after the move ({doc.get('runs')} runs)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    lo, hi = np.inf, -np.inf
    for j, e in enumerate(ests):
        ex, re = _runs(doc, e, "expected_reduction_nats"), _runs(doc, e, "realised_reduction_nats")
        ax2.scatter(ex, re, s=18, color=f"C{j + 2}", label=e, alpha=0.8)
        lo, hi = min(lo, ex.min(), re.min()), max(hi, ex.max(), re.max())
    ax2.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="realised = expected")
    ax2.set_xlabel("expected reduction (nats)")
    ax2.set_ylabel("realised reduction (nats)")
    ax2.set_title("planner's prediction against the filter's step", fontsize=9)
    ax2.legend(fontsize=8, loc="lower right")
    ax2.grid(alpha=0.3)
    _save(fig, path)
    return fig


def pose_error_figure(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Translation, orientation error and ADD-S after the move per strategy (before:
    reference).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    ests = _check(doc)
    fig = Figure(figsize=(12.0, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    panels = (("translation_error", "_mm", "translation error (mm)"),
              ("orientation_error", "_deg", "orientation error (deg)"),
              ("adds", "_mm", "ADD-S (mm)"))
    rng = np.random.default_rng(0)                      # jitter of the points only
    for ax, (stem, unit, label) in zip(axes, panels):
        series = [("before", _runs(doc, ests[0], f"{stem}_before{unit}"))] + \
            [(e, _runs(doc, e, f"{stem}_after{unit}")) for e in ests]
        for j, (name, v) in enumerate(series):
            ax.scatter(j + rng.uniform(-0.15, 0.15, v.size), v, s=14, alpha=0.7,
                       color="0.5" if name == "before" else f"C{j + 1}")
            ax.plot([j - 0.3, j + 0.3], [np.median(v)] * 2, color="k", lw=2)
        ax.set_xticks(range(len(series)), [n for n, _ in series])
        ax.set_ylabel(label)
        ax.set_title(f"{label} after the move (bar: median)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    _save(fig, path)
    return fig


def nbv_figures(doc: dict, out_dir: Any) -> list:
    """The spec's figures: ``nbv_table.md``, ``nbv_entropy.png``, ``nbv_pose_error.png``."""
    from probrob.experiments.nbv import nbv_table

    out = Path(out_dir)
    table = out / "nbv_table.md"
    write_text_atomic(table, nbv_table(doc))
    ent, err = out / "nbv_entropy.png", out / "nbv_pose_error.png"
    entropy_figure(doc, ent)
    pose_error_figure(doc, err)
    return [table, ent, err]
