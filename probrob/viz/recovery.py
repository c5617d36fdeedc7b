"""Figures of ``probrob compare recovery``, drawn from the results document only.

* :func:`success_bars` -- per fault set, the success rate of every level of error handling
  (grouped bars), with the wrong-pose rate (a pose returned outside the tolerance) hatched
  on top: what error handling turns from silent failures into reports or recoveries;
* :func:`action_bars` -- per fault set, the mean number of recovery actions and of camera
  moves of the closed loop (every level that acts);
* :func:`pose_errors` -- ADD-S, translation and rotation error of the returned poses per
  level (every episode a dot, the box its quartiles), with the gripper's tolerance.

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["success_bars", "action_bars", "pose_errors", "recovery_figures"]


def _check(doc: dict) -> list[str]:
    levels = list(doc.get("estimators", {}))
    if not levels or "per_fault" not in doc["estimators"][levels[0]] or "fault_sets" not in doc:
        raise ValueError("doc: expected a recovery results document (estimators with per_fault, fault_sets)")
    return levels


def _colors(levels: list[str]) -> dict[str, str]:
    fixed = {"none": "C3", "indicators": "C1", "full": "C2"}
    return {n: fixed.get(n, f"C{4 + i}") for i, n in enumerate(levels)}


def _save(fig: Any, path: str | os.PathLike | None) -> None:
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)


def success_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Success rate per fault set and level; hatched: wrong poses returned.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    levels = _check(doc)
    sets = doc["fault_sets"]
    colors = _colors(levels)
    x = np.arange(len(sets))
    w = 0.8 / len(levels)
    fig = Figure(figsize=(max(7.0, 0.9 * len(sets) + 2), 4.2), layout="constrained")
    ax = fig.add_subplot()
    for i, n in enumerate(levels):
        pf = doc["estimators"][n]["per_fault"]
        s = np.array([pf[f]["success_rate"] for f in sets])
        wrong = np.array([pf[f]["wrong_pose_rate"] for f in sets])
        ax.bar(x + (i - (len(levels) - 1) / 2) * w, 100 * s, w, color=colors[n], label=f"{n}: success")
        ax.bar(x + (i - (len(levels) - 1) / 2) * w, 100 * wrong, w, bottom=100 * s, color="none",
               edgecolor=colors[n], hatch="//", label=f"{n}: wrong pose")
    ax.set_xticks(x, sets, rotation=30, ha="right")
    ax.set_ylabel("episodes (%)")
    ax.set_ylim(0, 105)
    ax.set_title(f"recovery: success per injected fault ({doc['runs']} episodes each, "
                 f"ADD-S <= {doc.get('tolerance_mm', 5.0):g} mm)")
    ax.legend(fontsize="small", ncol=len(levels), loc="upper center", bbox_to_anchor=(0.5, -0.3))
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)
    return fig


def action_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Mean recovery actions (solid) and camera moves (hatched) per fault set and level."""
    from matplotlib.figure import Figure

    levels = _check(doc)
    sets = doc["fault_sets"]
    colors = _colors(levels)
    x = np.arange(len(sets))
    w = 0.8 / len(levels)
    fig = Figure(figsize=(max(7.0, 0.9 * len(sets) + 2), 4.0), layout="constrained")
    ax = fig.add_subplot()
    for i, n in enumerate(levels):
        pf = doc["estimators"][n]["per_fault"]
        a = np.array([pf[f]["mean_actions"] for f in sets])
        m = np.array([pf[f]["mean_camera_moves"] for f in sets])
        xs = x + (i - (len(levels) - 1) / 2) * w
        ax.bar(xs, a, w, color=colors[n], alpha=0.6, label=f"{n}: actions")
        ax.bar(xs, m, w, color="none", edgecolor="k", hatch="..", label="camera moves (any level)" if i == 0 else None)
    ax.set_xticks(x, sets, rotation=30, ha="right")
    ax.set_ylabel("per episode (mean)")
    ax.set_title("recovery actions and camera moves")
    ax.legend(fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)
    return fig


def pose_errors(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """ADD-S (mm), translation (mm) and rotation (deg) error of every returned pose, by level."""
    from matplotlib.figure import Figure

    levels = _check(doc)
    colors = _colors(levels)
    keys = (("adds_mm", "ADD-S (mm)"), ("translation_mm", "translation error (mm)"),
            ("rotation_deg", "rotation error (deg)"))
    fig = Figure(figsize=(10.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (key, label) in zip(axes, keys):
        data = []
        for n in levels:
            v = [e["levels"][n][key] for e in doc.get("episodes", []) if n in e["levels"]
                 and e["levels"][n]["returned_pose"] and e["levels"][n][key] is not None]
            data.append(np.asarray(v, float))
        for i, (n, v) in enumerate(zip(levels, data)):
            if len(v):
                ax.boxplot([v], positions=[i], widths=0.5, showfliers=False)
                jitter = np.linspace(-0.15, 0.15, len(v)) if len(v) > 1 else np.zeros(1)
                ax.scatter(i + jitter, v, s=10, color=colors[n], alpha=0.7, zorder=3)
        ax.set_xticks(range(len(levels)), levels)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
        if key == "adds_mm":
            ax.axhline(doc.get("tolerance_mm", 5.0), color="k", linestyle="--", linewidth=1, label="tolerance")
            ax.legend(fontsize="small")
    fig.suptitle("errors of the returned poses (a dot per episode)")
    _save(fig, path)
    return fig


def recovery_figures(doc: dict, out_dir: str | os.PathLike) -> list[Path]:
    """The spec's figures hook: the three figures as PNG files in ``out_dir``."""
    out = Path(out_dir)
    paths = [out / "recovery_success.png", out / "recovery_actions.png", out / "recovery_pose_errors.png"]
    for fn, p in zip((success_bars, action_bars, pose_errors), paths):
        fn(doc, p)
    return paths
