"""Figures of ``probrob compare localization``, drawn from the results document alone.

* :func:`bad_estimation_bars` -- the paper's Figure 4: the rate of bad estimations (state
  and cell) per method;
* :func:`recalibration_bars` -- the paper's Figure 5: successful recalibrations after a
  loss and the efficiency (pooled over runs: sum of recalibrations / sum of bad estimations);
* :func:`belief_map_animation` -- run 0's belief summed over the 8 headings of each cell,
  drawn on the floor plan (``scenario_info["map"]``) with the true pose and the estimate,
  one panel per method, as a GIF.

The drawing primitives :func:`draw_floor_plan`, :func:`draw_room`, :func:`draw_state_values`
and :func:`draw_pose` take plain values (the floor plan of ``map_description()``, a state
space, a pose), so the notebook draws live episodes with them too.

Needs the ``cell_mass`` snapshots of :func:`probrob.experiments.localization.cell_snapshot`
and the scenario facts of ``describe_localization``. matplotlib is imported inside the
functions.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from probrob.viz.animation import save_gif
from probrob.viz.figures import _save, as_array, estimator_colors, pick_steps


# -- reading the document ------------------------------------------------------------------
def _runs(doc: dict, name: str, metric: str) -> np.ndarray:
    entry = doc["estimators"][name]["metrics"].get(metric)
    return as_array(entry["runs"]) if entry is not None else np.array([np.nan])


def pooled_efficiency(doc: dict, name: str) -> float:
    """``sum(recalibrations) / sum(bad_estimations)`` over the runs (NaN if never wrong)."""
    bad = np.nansum(_runs(doc, name, "bad_estimations"))
    return float(np.nansum(_runs(doc, name, "recalibrations")) / bad) if bad > 0 else float("nan")


def _mean_std(doc: dict, name: str, metric: str) -> tuple[float, float]:
    v = _runs(doc, name, metric)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), 0.0
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _bars(ax: Any, doc: dict, metrics: Sequence[tuple[str, str]], *, ylabel: str) -> None:
    names = list(doc["estimators"])
    width = 0.8 / len(metrics)
    x = np.arange(len(names))
    for j, (metric, label) in enumerate(metrics):
        stats = [_mean_std(doc, n, metric) for n in names]
        ax.bar(x + (j - (len(metrics) - 1) / 2) * width, [s[0] for s in stats], width,
               yerr=[s[1] for s in stats], capsize=2, label=label, color=f"C{j}", alpha=0.85)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize="small")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    if len(metrics) > 1:
        ax.legend(fontsize="small")


def _title(doc: dict) -> str:
    info = doc.get("scenario_info") or {}
    return (f"{doc['scenario']} ({info.get('world_name', doc.get('world'))}), "
            f"{doc['runs']} runs of {doc['n_steps']} steps")


# -- the paper's Figures 4 and 5 -----------------------------------------------------------
def bad_estimation_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Figure 4: bad estimations (wrong state; wrong cell) per method, mean ± std over runs.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    _bars(ax, doc, [("bad_estimation_rate", "wrong state"), ("bad_position_rate", "wrong cell")],
          ylabel="rate of bad estimations")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(f"Bad estimations (paper Fig. 4)\n{_title(doc)}", fontsize="medium")
    _save(fig, path)
    return fig


def recalibration_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Figure 5: recalibrations after a loss (mean ± std per run) and the pooled efficiency.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    _bars(ax1, doc, [("bad_estimations", "bad estimations"), ("recalibrations", "recalibrations")],
          ylabel="steps per run")
    ax1.set_title("bad estimations and recalibrations", fontsize="medium")
    names = list(doc["estimators"])
    eff = [pooled_efficiency(doc, n) for n in names]
    ax2.bar(np.arange(len(names)), np.nan_to_num(eff), color="C2", alpha=0.85)
    for i, e in enumerate(eff):
        ax2.text(i, (0.0 if math.isnan(e) else e) + 0.01, "n/a" if math.isnan(e) else f"{e:.2f}",
                 ha="center", va="bottom", fontsize="x-small")
    ax2.set_xticks(np.arange(len(names)), names, rotation=30, ha="right", fontsize="small")
    ax2.set_ylim(0.0, 1.05)
    ax2.set_ylabel("recalibrations / bad estimations")
    ax2.set_title("efficiency (pooled over runs)", fontsize="medium")
    ax2.grid(axis="y", alpha=0.3)
    fig.suptitle(f"Recalibrations (paper Fig. 5): {_title(doc)}", fontsize="medium")
    _save(fig, path)
    return fig


# -- the belief on the floor plan ----------------------------------------------------------
def cell_grid(map_info: dict, cell_mass: Sequence[float]) -> np.ndarray:
    """``cell_mass`` (one value per free cell, in cell order: row-major over the free cells)
    as a (rows, cols) array, NaN on blocked cells."""
    rows, cols = int(map_info["rows"]), int(map_info["cols"])
    free = np.ones((rows, cols), dtype=bool)
    for r, c in map_info.get("blocked", []):
        free[r, c] = False
    mass = np.asarray([np.nan if v is None else v for v in cell_mass], dtype=np.float64)
    if mass.size != free.sum():
        raise ValueError(f"cell_mass: expected {int(free.sum())} free cells, got {mass.size}")
    grid = np.full((rows, cols), np.nan)
    grid[free] = mass                   # boolean indexing walks the free cells row-major
    return grid


def draw_floor_plan(ax: Any, map_info: dict) -> None:
    """Footprints (walls, furniture) as grey rectangles, the grid as thin lines."""
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Polygon
    from matplotlib.transforms import Affine2D

    cs = float(map_info["cell_size_m"])
    rows, cols = int(map_info["rows"]), int(map_info["cols"])
    patches = []
    for fp in map_info.get("footprints", []):
        (cx, cy), (w, h) = fp["center"], fp["size"]
        corners = Affine2D().rotate_around(cx, cy, fp.get("yaw", 0.0)).transform(
            [(cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2), (cx + w / 2, cy + h / 2),
             (cx - w / 2, cy + h / 2)])
        patches.append(Polygon(corners))
    ax.add_collection(PatchCollection(patches, facecolor="0.55", edgecolor="0.3", linewidth=0.4,
                                      alpha=0.8, zorder=1))
    lines = [[(0, r * cs), (cols * cs, r * cs)] for r in range(rows + 1)] + \
            [[(c * cs, 0), (c * cs, rows * cs)] for c in range(cols + 1)]
    ax.add_collection(LineCollection(lines, colors="0.8", linewidths=0.3, zorder=4))


def draw_room(ax: Any, map_info: dict) -> None:
    """:func:`draw_floor_plan` on axes in metres: the whole grid with a margin, equal aspect."""
    draw_floor_plan(ax, map_info)
    rows, cols, size = int(map_info["rows"]), int(map_info["cols"]), float(map_info["cell_size_m"])
    ax.set_xlim(-0.3, cols * size + 0.3)
    ax.set_ylim(-0.3, rows * size + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_state_values(ax: Any, space: Any, values: ArrayLike, *, cmap: str = "viridis",
                      vmin: float | None = None, vmax: float | None = None) -> Any:
    """One wedge per state, in its cell and pointing along its heading, coloured by its value.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    space : GridStateSpace
        The states (``centers``, ``cell_size``, ``n_orientations``), e.g.
        ``LocalizationScenario.state_space``.
    values : array_like of shape (n_states,)
        A value per state (a distance, a likelihood, a belief); NaN is left out of the
        colour range.
    cmap : str, default "viridis"
    vmin, vmax : float, optional
        The colour range (default: the finite values' minimum and maximum).

    Returns
    -------
    matplotlib.cm.ScalarMappable
        For a colour bar.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Wedge

    v = np.asarray(values, dtype=np.float64)
    if v.shape != (space.n_states,):
        raise ValueError(f"values: expected shape ({space.n_states},), one per state, got {v.shape}")
    norm = Normalize(np.nanmin(v) if vmin is None else vmin, np.nanmax(v) if vmax is None else vmax)
    colors = matplotlib.colormaps[cmap](norm(v))
    half = 180.0 / space.n_orientations                  # each wedge spans one heading bin
    for s, (x, y, heading) in enumerate(space.centers):
        deg = math.degrees(heading)
        ax.add_patch(Wedge((x, y), 0.45 * space.cell_size, deg - half, deg + half,
                           facecolor=colors[s], edgecolor="white", lw=0.4, zorder=3))
    return ScalarMappable(norm=norm, cmap=cmap)


def draw_pose(ax: Any, pose: ArrayLike, *, color: str = "red", label: str = "truth",
              length: float = 0.4) -> None:
    """A pose ``(x, y, heading)`` as a dot with an arrow of ``length`` metres along the heading."""
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    if p.shape[0] < 3 or not np.all(np.isfinite(p[:3])):
        raise ValueError(f"pose: expected finite (x, y, heading), got {pose!r}")
    x, y, heading = p[:3]
    ax.annotate("", xy=(x + length * math.cos(heading), y + length * math.sin(heading)),
                xytext=(x, y), arrowprops=dict(arrowstyle="->", color=color, lw=2), zorder=5)
    ax.plot([x], [y], "o", color=color, ms=5, label=label, zorder=5)


class _BeliefMapPanel:
    """The artists of one panel: the floor plan (drawn once), the cell belief, two poses."""

    def __init__(self, ax: Any, doc: dict, name: str, vmax: float = 1.0) -> None:
        info = doc["scenario_info"]
        self.map_info, self.doc, self.name = info["map"], doc, name
        self.snaps = {s["step"]: s for s in doc["traces"]["snapshots"][name]}
        cs = float(self.map_info["cell_size_m"])
        rows, cols = int(self.map_info["rows"]), int(self.map_info["cols"])
        self.length = 0.4 * cs
        draw_floor_plan(ax, self.map_info)
        self.image = ax.imshow(np.full((rows, cols), np.nan), origin="lower",
                               extent=(0, cols * cs, 0, rows * cs), cmap="viridis", vmin=0.0,
                               vmax=vmax, alpha=0.85, zorder=3, interpolation="nearest")
        self.poses = {}
        for key, color, label in (("truth", "red", "truth"), ("estimate", "cyan", "estimate")):
            (dot,) = ax.plot([], [], "o", color=color, markeredgecolor="black",
                             markeredgewidth=0.6, markersize=5, zorder=6, label=label)
            (tick,) = ax.plot([], [], "-", color=color, linewidth=1.6, zorder=5)
            self.poses[key] = (dot, tick)
        pad = 0.6 * cs
        ax.set_xlim(-pad, cols * cs + pad)
        ax.set_ylim(-pad, rows * cs + pad)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(name, fontsize="small")

    def _set_pose(self, key: str, pose: Sequence[float]) -> None:
        x, y, h = (float(np.nan if v is None else v) for v in pose[:3])
        dot, tick = self.poses[key]
        dot.set_data([x], [y])
        tick.set_data([x, x + self.length * math.cos(h)], [y, y + self.length * math.sin(h)])

    def show(self, step: int) -> None:
        snap = self.snaps.get(step)
        if snap is not None and "cell_mass" in snap:
            self.image.set_data(cell_grid(self.map_info, snap["cell_mass"]))
        self._set_pose("truth", self.doc["traces"]["truth"][0][step])
        self._set_pose("estimate", self.doc["traces"]["estimate_run0"][self.name][step])


def draw_belief_map(ax: Any, doc: dict, name: str, step: int, *, vmax: float = 1.0) -> Any:
    """One panel: estimator ``name``'s cell belief at ``step`` (run 0), truth and estimate
    (the truth red, the estimate cyan, a tick along the heading). Returns the image."""
    panel = _BeliefMapPanel(ax, doc, name, vmax)
    panel.show(step)
    return panel.image


def belief_map_animation(doc: dict, path: str | os.PathLike, *, estimators: Sequence[str] | None = None,
                         max_frames: int = 60, fps: int = 4, dpi: int = 70) -> Path:
    """GIF of run 0: per method the belief summed over headings on the floor plan, per step.

    Parameters
    ----------
    doc : dict
        A localization results document (``cell_mass`` snapshots, ``scenario_info["map"]``).
    path : path
        Output ``.gif``.
    estimators : sequence of str, optional
        Panels to draw (default: every estimator of the document).
    max_frames : int, default 60
        At most this many frames, spread evenly over the stored snapshot steps.
    fps, dpi : int
        Frame rate and resolution.

    Returns
    -------
    pathlib.Path
        The GIF written (``path``).
    """
    if not (isinstance(max_frames, int) and max_frames > 0):
        raise ValueError(f"max_frames: expected a positive int, got {max_frames!r}")
    info = doc.get("scenario_info") or {}
    if "map" not in info:
        raise ValueError("doc: expected scenario_info['map'] (a localization document)")
    names = list(doc["estimators"]) if estimators is None else list(estimators)
    unknown = [n for n in names if n not in doc["estimators"]]
    if not names or unknown:
        raise ValueError(f"estimators: expected names from {list(doc['estimators'])}, got {names}")
    steps = pick_steps(doc["traces"]["snapshot_steps"], max_frames)
    if not steps:
        raise ValueError("doc: expected belief snapshots in traces.snapshots, found none")
    from matplotlib.figure import Figure

    map_info = info["map"]
    aspect = float(map_info["rows"]) / float(map_info["cols"])
    n_cols = min(4, len(names))
    n_rows = math.ceil(len(names) / n_cols)
    fig = Figure(figsize=(3.2 * n_cols, n_rows * (3.2 * aspect + 0.6) + 0.4), layout="constrained")
    axes = fig.subplots(n_rows, n_cols, squeeze=False).ravel()
    for ax in axes[len(names):]:
        ax.set_axis_off()
    panels = [_BeliefMapPanel(ax, doc, name) for ax, name in zip(axes, names)]
    axes[0].legend(loc="upper left", fontsize="xx-small", framealpha=0.6)
    title = fig.suptitle("", fontsize="small")

    def draw(i: int):
        for panel in panels:
            panel.show(steps[i])
        title.set_text(f"{doc['scenario']}: belief summed over headings, run 0, step {steps[i]} / "
                       f"{doc['n_steps']}")
        return ()

    return save_gif(fig, draw, len(steps), path, fps=fps, dpi=dpi)


def localization_figures(doc: dict, out_dir: str | os.PathLike, *, max_frames: int = 60) -> list[Path]:
    """Write ``localization_bad_estimations.png`` (Fig. 4), ``localization_recalibrations.png``
    (Fig. 5) and ``localization_belief_map.gif`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "localization_bad_estimations.png", out / "localization_recalibrations.png"]
    bad_estimation_bars(doc, written[0])
    recalibration_bars(doc, written[1])
    if doc["traces"].get("snapshot_steps") and "map" in (doc.get("scenario_info") or {}):
        written.append(belief_map_animation(doc, out / "localization_belief_map.gif",
                                            max_frames=max_frames))
    return written
