"""Figures of ``probrob compare recovery``, drawn from the results document only.

* :func:`success_bars` -- per fault set, the success rate of every level of error handling
  (grouped bars), with the wrong-pose rate (a pose returned outside the tolerance) hatched
  on top: what error handling turns from silent failures into reports or recoveries;
* :func:`action_bars` -- per fault set, the mean number of recovery actions and of camera
  moves of the closed loop (every level that acts);
* :func:`pose_errors` -- ADD-S, translation and rotation error of the returned poses per
  level (every episode a dot, the box its quartiles), with the gripper's tolerance.

The notebook's closed-loop episode is drawn from the loop's own objects (the requests,
the observations and the :class:`~probrob.recovery.RecoveryOutcome`):

* :func:`draw_model_edges` -- a model's visible edges projected with a pose;
* :func:`episode_table` -- one row per image: request, decision, the action taken next;
* :func:`episode_figure` -- every image with its decision, the pose once it is reliable.

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from probrob.experiments.outputs import save_figure
from probrob.viz.notebook import markdown_table

__all__ = ["success_bars", "action_bars", "pose_errors", "recovery_figures", "draw_model_edges",
           "episode_table", "episode_figure"]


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
        save_figure(fig, path, dpi=110)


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


# -- one closed-loop episode, from the loop's own objects ---------------------------------
def draw_model_edges(ax: Any, model: Any, T_camera_object: ArrayLike, K: ArrayLike,
                     **style: Any) -> list[Any]:
    """The edges of ``model`` visible from ``T_camera_object`` (hidden lines removed),
    projected with the intrinsics ``K``; ``style`` goes to ``ax.plot``. Returns the lines."""
    from probrob.recovery.views import project_edges, visible_edges

    T = np.asarray(T_camera_object, dtype=np.float64)
    segments, _ = visible_edges(model, T)
    drawn = []
    for (u0, v0), (u1, v1) in project_edges(segments, T, np.asarray(K, dtype=np.float64)):
        drawn += ax.plot([u0, u1], [v0, v1], **style)
    return drawn


def _verdict(decision: Any) -> str:
    return "reliable" if decision.reliable else ", ".join(f.value for f in decision.faults)


def _check_episode(n_images: int, outcome: Any, name: str) -> None:
    if n_images != len(outcome.decisions):
        raise ValueError(f"{name}: expected one per decision of the outcome "
                         f"({len(outcome.decisions)}), got {n_images}")


def episode_table(requests: Sequence[Any], outcome: Any) -> str:
    """Markdown table of one episode of ``run_recovery``: per image its request (viewpoint,
    focus, exposure), the decision on it and the action planned next.

    Parameters
    ----------
    requests : sequence of PerceptionRequest
        The requests the perception was called with, in order (one per image).
    outcome : RecoveryOutcome
        The loop's result (``decisions``, one per image; ``actions``).
    """
    _check_episode(len(requests), outcome, "requests")
    rows = []
    for k, (req, d) in enumerate(zip(requests, outcome.decisions)):
        action = outcome.actions[k] if k < len(outcome.actions) else None
        rows.append([k, f"viewpoint {req.viewpoint}, focus {req.camera.focus:.2f} m, "
                        f"exposure x{req.camera.exposure:g}", _verdict(d),
                     "-" if action is None else f"{action.operator.value}: {action.detail}"])
    return markdown_table(["image", "request", "decision", "next action"], rows)


def episode_figure(observations: Sequence[Any], outcome: Any, model: Any, K: ArrayLike, *,
                   max_cols: int = 4) -> Any:
    """Every image of one episode with its decision; the returned pose in green on the image
    whose decision was reliable (:func:`draw_model_edges`).

    Parameters
    ----------
    observations : sequence of ImageObservation
        The images the perception captured, in order (one per decision of ``outcome``).
    outcome : RecoveryOutcome
    model : PolyhedralModel
        The workpiece's model.
    K : array_like of shape (3, 3)
        The camera's intrinsics.
    max_cols : int, default 4
        Images per row of the figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    _check_episode(len(observations), outcome, "observations")
    if not (isinstance(max_cols, int) and max_cols > 0):
        raise ValueError(f"max_cols: expected a positive int, got {max_cols!r}")
    n = len(observations)
    cols = max(1, min(n, max_cols))
    rows = max(1, (n + cols - 1) // cols)
    fig = Figure(figsize=(3.6 * cols, 3.0 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes:
        ax.set_axis_off()
    for k, (obs, d) in enumerate(zip(observations, outcome.decisions)):
        ax = axes[k]
        ax.imshow(obs.image, cmap="gray", vmin=0, vmax=255)
        if d.reliable:
            draw_model_edges(ax, model, outcome.T_camera_object, K, color="lime", linewidth=1)
        ax.set_title(f"image {k}: {_verdict(d)}", fontsize=7)
    return fig
