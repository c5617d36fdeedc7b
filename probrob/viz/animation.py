"""An animated GIF of the beliefs of run 0 over time, drawn from a results document."""

from __future__ import annotations

import os
from pathlib import Path

from probrob.experiments.outputs import atomic_path
from probrob.viz.figures import draw_belief_panel, pick_steps, x_range


def belief_animation(doc: dict, path: str | os.PathLike, *, max_frames: int = 60, fps: int = 8,
                     dpi: int = 80) -> Path:
    """Write a GIF of every estimator's belief (run 0) at the stored snapshot steps.

    Parameters
    ----------
    doc : dict
        Results document with ``traces.snapshots`` (the runner keeps up to 60).
    path : path
        Output ``.gif``.
    max_frames : int, default 60
        At most this many frames (spread evenly over the stored steps).
    fps : int, default 8
        Frames per second.
    dpi : int, default 80
        Resolution of each frame.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    if not (isinstance(max_frames, int) and max_frames > 0):
        raise ValueError(f"max_frames: expected a positive int, got {max_frames!r}")
    if not (isinstance(fps, int) and fps > 0):
        raise ValueError(f"fps: expected a positive int, got {fps!r}")
    from matplotlib.figure import Figure

    steps = pick_steps(doc["traces"]["snapshot_steps"], max_frames)
    if not steps:
        raise ValueError("doc: expected belief snapshots in traces.snapshots, found none")
    xlim = x_range(doc)
    ymax = _ymax(doc, steps)
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()

    def draw(i: int):
        ax.clear()
        draw_belief_panel(ax, doc, steps[i], xlim)
        ax.set_ylim(0.0, ymax)
        ax.set_xlabel("x")
        ax.set_ylabel("density")
        ax.set_title(f"{doc['scenario']}, run 0, step {steps[i]} / {doc['n_steps']}")
        ax.legend(loc="upper right", fontsize="x-small")
        return ()

    return save_gif(fig, draw, len(steps), path, fps=fps, dpi=dpi)


def _ymax(doc: dict, steps: list[int]) -> float:
    """A fixed y-limit for the animation: the largest grid/histogram density shown, capped."""
    peak = 0.0
    for snaps in doc["traces"]["snapshots"].values():
        for s in snaps:
            if s.get("step") in steps:
                dens = [d for d in s.get("density", []) if d is not None]
                peak = max(peak, max(dens, default=0.0))
                if s.get("kind") == "gaussian" and s.get("std"):
                    peak = max(peak, 0.3989 / s["std"])
    return 1.05 * min(peak, 50.0) if peak > 0 else 1.0


def save_gif(fig, draw, n_frames: int, path: str | os.PathLike, *, fps: int, dpi: int) -> Path:
    """Write the animation ``draw(i)`` for ``i < n_frames`` on ``fig`` as a GIF at ``path``."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    anim = FuncAnimation(fig, draw, frames=n_frames, blit=False, repeat=False)
    path = Path(path)
    with atomic_path(path) as tmp:     # the same suffix, so Pillow writes a GIF
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    return path
