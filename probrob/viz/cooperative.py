"""Figures of ``probrob compare cooperative``, drawn from the results document only.

* :func:`error_bars` -- location and orientation error and connectivity per method per
  data set (bars: mean over runs, whiskers: std);
* :func:`team_poses` -- top-down view (the reference camera's x-z plane) of the estimated
  and true robot poses of run 0 with the dependency tree, one panel per data set.

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from probrob.experiments.outputs import save_figure, write_text_atomic

__all__ = ["error_bars", "team_poses"]

_PANELS = (("location_error_mm", "location error (mm)"),
           ("orientation_error_deg", "orientation error (deg)"),
           ("robots_localized", "robots localized"))


def _datasets(doc: dict) -> list[str]:
    first = next(iter(doc["estimators"].values()))["metrics"]
    return [k[:-len("_range_max_m")] for k in first if k.endswith("_range_max_m")]


def _save(fig: Any, path: str | os.PathLike | None) -> None:
    if path is not None:
        save_figure(fig, path, dpi=110)


def error_bars(doc: dict, path: str | os.PathLike | None = None) -> Any:
    """Grouped bars: per data set, one bar per method; three panels (see module doc).

    Parameters
    ----------
    doc : dict
        A ``cooperative`` results document.
    path : path, optional
        Where to save the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    datasets = _datasets(doc)
    if not datasets:
        raise ValueError("doc: expected a cooperative results document (no *_range_max_m metric)")
    methods = list(doc["estimators"])
    fig = Figure(figsize=(4.2 * len(_PANELS), 3.8), layout="constrained")
    axes = fig.subplots(1, len(_PANELS), squeeze=False)[0]
    width = 0.8 / len(methods)
    x = np.arange(len(datasets))
    for ax, (metric, label) in zip(axes, _PANELS):
        for j, method in enumerate(methods):
            ms = doc["estimators"][method]["metrics"]
            mean = [ms.get(f"{d}_{metric}", {}).get("mean", np.nan) for d in datasets]
            std = [ms.get(f"{d}_{metric}", {}).get("std", 0.0) for d in datasets]
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, np.nan_to_num(mean, nan=0.0),
                   width, yerr=std, capsize=2, label=method)
        if metric == "robots_localized":
            totals = [doc["estimators"][methods[0]]["metrics"].get(f"{d}_robots_total", {})
                      .get("mean", np.nan) for d in datasets]
            ax.scatter(x, totals, marker="_", s=600, color="k", zorder=3, label="robots")
        ax.set_xticks(x, datasets)
        ax.set_ylabel(label)
        if metric == "location_error_mm":
            ax.set_yscale("log")
    axes[0].legend(fontsize="small")
    fig.suptitle(f"{doc['scenario']}: {doc['runs']} runs, seed {doc['seed']}")
    _save(fig, path)
    return fig


def _heading(rotvec: np.ndarray) -> np.ndarray:
    """(x, z) of the camera's optical axis R e_z in the reference camera frame."""
    from scipy.spatial.transform import Rotation

    z = Rotation.from_rotvec(rotvec).as_matrix()[:, 2]
    return np.array([z[0], z[2]])


def team_poses(doc: dict, path: str | os.PathLike | None = None, *,
               estimator: str | None = None) -> Any:
    """Top-down estimated vs true poses of run 0 with the dependency tree, per data set.

    The first snapshot of each data set, in the reference robot's camera frame seen from
    above (x right, z forward). True poses: grey circles; estimated: coloured crosses;
    arrows: optical axes; lines: tree edges between the estimated positions.
    Disconnected robots are marked at their true pose.

    Parameters
    ----------
    doc : dict
        A ``cooperative`` results document (with the run-0 snapshots).
    path : path, optional
    estimator : str, optional
        Method to draw (default ``bidirectional_icp`` if present, else the first).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    names = list(doc["estimators"])
    estimator = estimator or ("bidirectional_icp" if "bidirectional_icp" in names else names[0])
    if estimator not in names:
        raise ValueError(f"estimator: expected one of {names}, got {estimator!r}")
    steps = doc["scenario_info"]["steps"]
    snaps = {s["step"]: s for s in doc["traces"]["snapshots"][estimator]}
    truth = np.asarray(doc["traces"]["truth"][0], dtype=np.float64)
    first: dict[str, int] = {}
    for t, s in enumerate(steps):
        if t in snaps:
            first.setdefault(s["dataset"], t)
    if not first:
        raise ValueError("doc: expected run-0 snapshots of the cooperative scenario")
    fig = Figure(figsize=(3.6 * len(first), 3.9), layout="constrained")
    axes = fig.subplots(1, len(first), squeeze=False)[0]
    m = truth.shape[1] // 7
    for ax, (dataset, t) in zip(axes, first.items()):
        n = steps[t]["n_robots"]
        est = np.asarray(snaps[t]["pose_mean"], dtype=np.float64).reshape(m, 6)
        tru = truth[t, :6 * m].reshape(m, 6)
        localized = [True] + list(snaps[t]["localized"][:n - 1])
        parent = snaps[t]["parent"]
        pos_e = {0: np.zeros(2)}
        pos_t = {0: np.zeros(2)}
        ax.plot(0, 0, "o", color="0.5", ms=9)
        ax.quiver(0, 0, 0, 1, color="0.3", angles="xy", scale_units="xy", scale=3, width=0.01)
        for i in range(1, n):
            pos_t[i] = tru[i - 1, [0, 2]]
            ax.plot(*pos_t[i], "o", color="0.5", ms=9, mfc="none" if not localized[i] else "0.5")
            h = _heading(tru[i - 1, 3:])
            ax.quiver(*pos_t[i], *h, color="0.5", angles="xy", scale_units="xy", scale=3,
                      width=0.008)
            if localized[i]:
                pos_e[i] = est[i - 1, [0, 2]]
                ax.plot(*pos_e[i], "x", color=f"C{i}", ms=9, mew=2)
                ax.quiver(*pos_e[i], *_heading(est[i - 1, 3:]), color=f"C{i}", angles="xy",
                          scale_units="xy", scale=3, width=0.006)
            else:
                ax.annotate("disconnected", pos_t[i], textcoords="offset points", xytext=(4, -12),
                            color="C3", fontsize="small")
            ax.annotate(f"r{i}", pos_t[i], textcoords="offset points", xytext=(5, 5),
                        fontsize="small")
        for child in range(1, n):
            p = parent[child] if child < len(parent) else -1
            if p >= 0 and child in pos_e and p in pos_e:
                ax.plot(*np.c_[pos_e[p], pos_e[child]], "-", color="k", lw=1.2, alpha=0.6)
        ax.annotate("r0 (reference)", (0, 0), textcoords="offset points", xytext=(5, -12),
                    fontsize="small")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{dataset} (step {t})", fontsize="medium")
        ax.set_xlabel("x of r0's camera (m)")
    axes[0].set_ylabel("z (forward) of r0's camera (m)")
    fig.suptitle(f"{doc['scenario']}: {estimator}, run 0 -- true (grey o), estimated (x), "
                 "dependency tree (lines)", fontsize="medium")
    _save(fig, path)
    return fig


def cooperative_figures(doc: dict, out_dir: Any) -> list:
    """The spec's figures: ``paper_table.md``, ``cooperative_errors.png``, ``cooperative_poses.png``."""
    from pathlib import Path

    from probrob.experiments.cooperative import paper_table

    out = Path(out_dir)
    table = out / "paper_table.md"
    write_text_atomic(table, paper_table(doc))
    bars, poses = out / "cooperative_errors.png", out / "cooperative_poses.png"
    error_bars(doc, bars)
    team_poses(doc, poses)
    return [table, bars, poses]
