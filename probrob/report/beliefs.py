"""The belief over time, one viewer per lecture, from the document's run-0 snapshots.

* a 1-D belief (the corridor and any scenario whose snapshots are 1-D marginals): every
  estimator's density along the state component, the truth as a vertical line, the doors
  as grey bands;
* the localization map: the belief's mass per cell as a heatmap on the map's grid, with
  the true and estimated positions (a menu picks the estimator).

The 3-D viewers (tracking, arm, cooperative team) and the recovery episodes are in
:mod:`probrob.report.viewers3d`. Every viewer has a step slider and a play button
(:func:`probrob.report.slider.animated`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from probrob.report.slider import animated
from probrob.report.timeseries import color_of


def _gaussian_curve(mean: float, std: float, lo: float, hi: float, n: int = 200) -> tuple[list, list]:
    std = max(float(std), 1e-6 * max(hi - lo, 1.0))
    x = np.linspace(lo, hi, n)
    y = np.exp(-0.5 * ((x - mean) / std) ** 2) / (std * math.sqrt(2 * math.pi))
    return x.tolist(), y.tolist()


def density_xy(snap: dict, lo: float, hi: float) -> tuple[list, list]:
    """``(x, density)`` of a 1-D snapshot (:mod:`probrob.experiments.snapshots`) on ``[lo, hi]``."""
    kind = snap.get("kind")
    if kind == "grid":
        return list(snap["x"]), [0.0 if v is None else v for v in snap["density"]]
    if kind == "particle":
        edges, dens = snap["edges"], snap["density"]
        xs = [e for e in edges for _ in (0, 1)][1:-1]
        ys = [0.0 if d is None else d for d in dens for _ in (0, 1)]
        return xs, ys
    if snap.get("mean") is None:
        return [], []
    return _gaussian_curve(snap["mean"], snap.get("std") or 0.0, lo, hi)


def _x_range(doc: dict, snaps: dict) -> tuple[float, float]:
    info = doc.get("scenario_info") or {}
    if isinstance(info.get("x_range"), list):
        return float(info["x_range"][0]), float(info["x_range"][1])
    means = [s["mean"] for v in snaps.values() for s in v if s.get("mean") is not None]
    lo, hi = (min(means), max(means)) if means else (0.0, 1.0)
    pad = 0.2 * (hi - lo) + 1e-3
    return lo - pad, hi + pad


def density_viewer(doc: dict) -> dict | None:
    """The 1-D belief of every estimator over run 0's snapshot steps (None without snapshots)."""
    traces = doc.get("traces") or {}
    snaps, steps = traces.get("snapshots") or {}, traces.get("snapshot_steps") or []
    if not snaps or not steps:
        return None
    lo, hi = _x_range(doc, snaps)
    truth = (traces.get("truth") or [None])[0]
    names = list(snaps)
    # a fixed axis for the animation: the 90th percentile of the frames' peaks, so that one
    # very sharp Gaussian does not flatten every other belief
    peaks = [max(density_xy(s, lo, hi)[1] or [0.0]) for v in snaps.values() for s in v]
    top = max(float(np.percentile(peaks, 90)) if peaks else 0.0, 1e-9)
    frames = []
    for k, step in enumerate(steps):
        frame = []
        for i, name in enumerate(names):
            x, y = density_xy(snaps[name][k], lo, hi) if k < len(snaps[name]) else ([], [])
            frame.append(dict(type="scatter", x=x, y=y, mode="lines", name=name,
                              line=dict(color=color_of(i), width=2), fill="tozeroy",
                              opacity=0.8))
        t = float(truth[step][0]) if truth is not None and step < len(truth) else float("nan")
        frame.append(dict(type="scatter", x=[t, t], y=[0, 1.05 * top], mode="lines", name="truth",
                          line=dict(color="black", dash="dash", width=2)))
        frames.append(frame)
    info = doc.get("scenario_info") or {}
    half = 0.5 * float(info.get("door_width", 0.0) or 0.0)
    shapes = [dict(type="rect", xref="x", yref="paper", x0=c - half, x1=c + half, y0=0, y1=1,
                   fillcolor="rgba(128,128,128,0.25)", line=dict(width=0), layer="below")
              for c in info.get("door_centers", [])]
    layout = dict(xaxis=dict(title=dict(text="state component 0"), range=[lo, hi]),
                  yaxis=dict(title=dict(text="belief density"), range=[0, 1.05 * top]),
                  shapes=shapes, height=460, legend=dict(title=dict(text="click to toggle")))
    return animated(frames[0], frames, steps, f"{doc.get('scenario')}: belief of run 0", layout)


def map_viewer(doc: dict) -> dict | None:
    """The localization map's belief heatmap with the true and estimated positions (run 0)."""
    traces, info = doc.get("traces") or {}, doc.get("scenario_info") or {}
    room = info.get("map") or {}
    snaps, steps = traces.get("snapshots") or {}, traces.get("snapshot_steps") or []
    names = [n for n, v in snaps.items() if v and "cell_mass" in v[0]]
    if not names or not steps or "rows" not in room:
        return None
    rows, cols, size = int(room["rows"]), int(room["cols"]), float(room.get("cell_size_m", 1.0))
    centres_x = [(c + 0.5) * size for c in range(cols)]
    centres_y = [(r + 0.5) * size for r in range(rows)]
    truth = (traces.get("truth") or [None])[0]
    est = traces.get("estimate_run0") or {}

    blocked = {tuple(int(v) for v in b) for b in room.get("blocked", [])}
    free = [(r, c) for r in range(rows) for c in range(cols) if (r, c) not in blocked]

    def grid(mass: list) -> list:
        z = np.full((rows, cols), np.nan)     # free cells in row-major order, row = y
        for (r, c), v in zip(free, mass):
            z[r, c] = 0.0 if v is None else v
        return [[None if math.isnan(v) else v for v in row] for row in z.tolist()]

    frames = []
    for k, step in enumerate(steps):
        frame = [dict(type="heatmap", x=centres_x, y=centres_y, z=grid(snaps[n][k]["cell_mass"]),
                      zmin=0, zmax=1, colorscale="Viridis", visible=i == 0, name=n,
                      colorbar=dict(title=dict(text="mass")), showscale=i == 0,
                      hovertemplate="x %{x} m, y %{y} m<br>belief %{z:.3f}<extra>" + n + "</extra>")
                 for i, n in enumerate(names)]
        for i, n in enumerate(names):
            s = est.get(n, [])
            p = s[step] if step < len(s) else [None, None]
            frame.append(dict(type="scatter", x=[p[0]], y=[p[1]], mode="markers", name=f"{n} estimate",
                              visible=i == 0, marker=dict(size=14, symbol="x", color="#ef553b")))
        t = truth[step] if truth is not None and step < len(truth) else [None, None]
        frame.append(dict(type="scatter", x=[t[0]], y=[t[1]], mode="markers", name="truth",
                          marker=dict(size=14, symbol="circle-open", color="white", line=dict(width=3))))
        frames.append(frame)
    n = len(names)
    menu = dict(type="dropdown", x=1.0, xanchor="right", y=1.15, buttons=[
        dict(label=name, method="restyle",
             args=[{"visible": [j == i for j in range(n)] + [j == i for j in range(n)] + [True]}])
        for i, name in enumerate(names)])
    shapes = [dict(type="rect", x0=f["center"][0] - f["size"][0] / 2, x1=f["center"][0] + f["size"][0] / 2,
                   y0=f["center"][1] - f["size"][1] / 2, y1=f["center"][1] + f["size"][1] / 2,
                   line=dict(color="#888"), fillcolor="rgba(200,200,200,0.3)")
              for f in room.get("footprints", [])]
    layout = dict(xaxis=dict(title=dict(text="x (m)"), scaleanchor="y"), yaxis=dict(title=dict(text="y (m)")),
                  shapes=shapes, updatemenus=[menu], height=480)
    return animated(frames[0], frames, steps, f"{doc.get('scenario')}: belief per map cell, run 0", layout)


def belief_viewers(doc: dict) -> list[tuple[str, dict]]:
    """``(title, figure)`` of every belief viewer that the document's contents allow."""
    from probrob.report import viewers3d

    out = []
    for title, make in (("belief on the map", map_viewer), ("tracked pose", viewers3d.tracking_viewer),
                        ("flange trajectory", viewers3d.arm_viewer),
                        ("team poses", viewers3d.team_viewer),
                        ("recovery episodes", viewers3d.recovery_viewer)):
        fig = make(doc)
        if fig is not None:
            out.append((title, fig))
    if not out:
        fig = density_viewer(doc)
        if fig is not None:
            out.append(("belief over time", fig))
    return out


