"""The 3-D belief viewers (tracking, arm, cooperative team) and the recovery episodes.

Each returns a plotly figure (dict) with a step slider and a play button, or None when the
document lacks what it draws:

* tracking: the heaviest translation particles of run 0 in 3-D (marker size by weight), the
  truth, and the orientation histogram's roll / pitch / yaw marginals;
* arm: the true and estimated flange trajectories (forward kinematics of the joints, from
  ``doc["scene"]["trajectories"]``) with the flange at the shown step;
* cooperative team: each robot's true and estimated position relative to robot 0, the
  localization tree's edges and the robots' down-sampled point clouds
  (``doc["scene"]["team_clouds"]``) placed with each estimator's poses, and with the true
  poses for comparison;
* recovery: one frame per image of each shown episode (``doc["scene"]["episode_steps"]``,
  :func:`probrob.report.episodes.episode_steps`): the image, its indicators against their
  thresholds and the decision, the action taken next, the camera's path, and per level of
  error handling the actions, camera moves and images taken and whether it succeeded.
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np

from probrob.report.scene import scene_axes
from probrob.report.slider import animated
from probrob.report.timeseries import color_of


def _run0(doc: dict) -> tuple[dict, list, Any]:
    traces = doc.get("traces") or {}
    return traces.get("snapshots") or {}, traces.get("snapshot_steps") or [], (traces.get("truth") or [None])[0]


def _xyz(points: Any) -> dict:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


def fixed_scene(frames: list[list[dict]]) -> dict:
    """A 3-D scene whose axes span every frame's points (so that playing does not rescale)."""
    pts = [np.column_stack([np.asarray(t[a], dtype=np.float64).reshape(-1) for a in "xyz"])
           for f in frames for t in f if t.get("type") == "scatter3d"]
    p = np.vstack(pts) if pts else np.zeros((1, 3))
    p = p[np.isfinite(p).all(axis=1)]
    return scene_axes(*((p.min(axis=0), p.max(axis=0)) if len(p) else (np.zeros(3), np.ones(3))))


def tracking_viewer(doc: dict) -> dict | None:
    """Translation particles in 3-D and the orientation marginals, run 0."""
    snaps, steps, truth = _run0(doc)
    names = [n for n, v in snaps.items() if v and "particles" in v[0]]
    if not names or not steps:
        return None
    scene_domain = {"x": [0.0, 0.58], "y": [0.0, 1.0]}
    layout: dict[str, Any] = {"height": 560, "barmode": "overlay",
                              "legend": {"title": {"text": "click to toggle"}}}
    for k, angle in enumerate(("roll", "pitch", "yaw")):
        lo, hi = 1.0 - (k + 1) / 3 + 0.06, 1.0 - k / 3
        layout[f"xaxis{k + 1}"] = {"domain": [0.66, 1.0], "anchor": f"y{k + 1}",
                                   "title": {"text": f"{angle} (deg)"}}
        layout[f"yaxis{k + 1}"] = {"domain": [lo, hi], "anchor": f"x{k + 1}", "rangemode": "tozero"}
    frames = []
    for i, step in enumerate(steps):
        frame = []
        for j, name in enumerate(names):
            s = snaps[name][i]
            w = np.asarray(s["particle_weights"], dtype=np.float64)
            size = 3 + 12 * w / max(float(w.max()), 1e-12)
            frame.append(dict(type="scatter3d", mode="markers", name=f"{name} particles", legendgroup=name,
                              marker=dict(size=size, color=color_of(j), opacity=0.7), **_xyz(s["particles"])))
            for k, angle in enumerate(("roll", "pitch", "yaw")):
                e = np.asarray(s["orientation"][f"{angle}_edges_deg"])
                frame.append(dict(type="bar", x=0.5 * (e[1:] + e[:-1]), y=s["orientation"][angle],
                                  name=f"{name} {angle}", legendgroup=name, showlegend=False,
                                  marker=dict(color=color_of(j)), opacity=0.6,
                                  xaxis=f"x{k + 1}", yaxis=f"y{k + 1}"))
        t = truth[step][:3] if truth is not None and step < len(truth) else [np.nan] * 3
        frame.append(dict(type="scatter3d", mode="markers", name="truth",
                          marker=dict(size=8, color="black", symbol="x"), **_xyz(t)))
        frames.append(frame)
    layout["scene"] = {**fixed_scene(frames), "domain": scene_domain}
    return animated(frames[0], frames, steps, f"{doc.get('scenario')}: translation particles and "
                    "orientation marginals, run 0", layout)


def _path_frames(paths: dict[str, np.ndarray], steps: list[int]) -> list[list[dict]]:
    frames = []
    for step in steps:
        frame = []
        for j, (name, p) in enumerate(paths.items()):
            color = "black" if name == "truth" else color_of(j - 1)
            upto = p[: step + 1]
            frame.append(dict(type="scatter3d", mode="lines", name=name, legendgroup=name,
                              line=dict(color=color, width=6 if name == "truth" else 4), **_xyz(upto)))
            frame.append(dict(type="scatter3d", mode="markers", name=f"{name} at step", legendgroup=name,
                              showlegend=False, marker=dict(size=6, color=color), **_xyz(upto[-1:])))
        frames.append(frame)
    return frames


def arm_viewer(doc: dict) -> dict | None:
    """True and estimated flange trajectories in 3-D (run 0)."""
    if not str(doc.get("scenario", "")).startswith("arm"):
        return None
    paths = ((doc.get("scene") or {}).get("trajectories")) or {}
    paths = {k: np.asarray(v, dtype=np.float64) for k, v in paths.items() if k != "frame"}
    if "truth" not in paths:
        return None
    n = len(paths["truth"])
    steps = sorted(set(np.linspace(0, n - 1, min(n, 60)).round().astype(int).tolist()))
    frames = _path_frames(paths, steps)
    layout = {"scene": fixed_scene(frames), "height": 560}
    return animated(frames[0], frames, steps, f"{doc.get('scenario')}: flange trajectory "
                    "(base frame), run 0", layout)


def placed_clouds(poses: np.ndarray, clouds: list, ok: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's down-sampled cloud (its camera frame) placed with its pose
    ``poses[i] = (t, rotvec)`` of T_0i: ``(points (n, 3) in robot 0's frame, robot of each)``.

    Robots whose ``ok`` flag is False (not localized: no pose to place them with) are left out.
    """
    from scipy.spatial.transform import Rotation

    placed, owner = [np.zeros((0, 3))], [np.zeros(0, dtype=int)]
    for r in range(min(len(poses), len(clouds))):
        pts = np.asarray(clouds[r], dtype=np.float64).reshape(-1, 3)
        if not len(pts) or (ok is not None and not ok[r]) or not np.isfinite(poses[r]).all():
            continue
        placed.append(Rotation.from_rotvec(poses[r, 3:6]).apply(pts) + poses[r, :3])
        owner.append(np.full(len(pts), r))
    return np.round(np.vstack(placed), 3), np.concatenate(owner)


def _cloud_trace(name: str, group: str, poses: np.ndarray, clouds: list, ok: Any = None) -> dict:
    pts, owner = placed_clouds(poses, clouds, ok)
    if not len(pts):
        pts, owner = np.full((1, 3), np.nan), np.zeros(1, dtype=int)
    return dict(type="scatter3d", mode="markers", name=name, legendgroup=group,
                marker=dict(size=1.5, color=[color_of(int(r) + 5) for r in owner], opacity=0.6),
                hovertext=[f"R{int(r)}" for r in owner], hoverinfo="text", **_xyz(pts))


def team_viewer(doc: dict) -> dict | None:
    """Each robot's true and estimated pose relative to robot 0, the localization tree's
    edges, and the robots' down-sampled point clouds placed with every estimator's poses
    (what the estimator believes the team saw together; its legend entry toggles it) and
    with the true poses for comparison (hidden until its legend entry is clicked)."""
    snaps, steps, truth = _run0(doc)
    names = [n for n, v in snaps.items() if v and "pose_mean" in v[0]]
    if not names or not steps or truth is None:
        return None
    clouds = ((doc.get("scene") or {}).get("team_clouds") or {}).get("points")
    frames = []
    for i, step in enumerate(steps):
        m = len(snaps[names[0]][i]["pose_mean"]) // 6
        poses = np.vstack([np.zeros(6), np.asarray(truth[step][: 6 * m]).reshape(m, 6)])
        step_clouds = (clouds[i] if i < len(clouds) else []) if clouds is not None else None
        frame = [dict(type="scatter3d", mode="markers+text", name="truth", text=[f"R{r}" for r in range(m + 1)],
                      marker=dict(size=7, color="black", symbol="circle-open"), **_xyz(poses[:, :3]))]
        if step_clouds is not None:
            frame.append(_cloud_trace("clouds at the true poses", "truth", poses, step_clouds))
        for j, name in enumerate(names):
            s = snaps[name][i]
            est = np.vstack([np.zeros(6), np.asarray(s["pose_mean"], dtype=np.float64).reshape(m, 6)])
            ok = [True] + [bool(v) for v in s.get("localized", [])]
            shown = np.where(np.asarray(ok)[:, None], est[:, :3], np.nan)
            edges = []
            for child, parent in enumerate(int(p) for p in s.get("parent", [])):
                if parent >= 0 and ok[child] and ok[parent]:
                    edges += [shown[parent], shown[child], [np.nan] * 3]
            frame.append(dict(type="scatter3d", mode="markers", name=name, legendgroup=name,
                              marker=dict(size=5, color=color_of(j)), **_xyz(shown)))
            frame.append(dict(type="scatter3d", mode="lines", name=f"{name} tree", legendgroup=name,
                              showlegend=False, line=dict(color=color_of(j), width=3),
                              **_xyz(edges if edges else [[np.nan] * 3])))
            if step_clouds is not None:
                frame.append(_cloud_trace(f"{name} clouds", name, est, step_clouds, ok))
        frames.append(frame)
    # visibility only in the first data, never in the frames: playing keeps the legend's toggles
    first = [dict(t) for t in frames[0]]
    if clouds is not None:
        seen = False
        for t in first:
            if t["name"].endswith(" clouds") or t["name"] == "clouds at the true poses":
                t["visible"] = True if (t["name"] != "clouds at the true poses" and not seen) else "legendonly"
                seen = seen or t["visible"] is True
    layout = {"scene": fixed_scene(frames), "height": 560, "legend": {"title": {"text": "click to toggle"}}}
    return animated(first, frames, steps, f"{doc.get('scenario')}: team poses and clouds relative to "
                    "robot 0, run 0", layout)


_LEVEL_KEYS = ("n_actions", "n_camera_moves", "n_images")


def _indicator_text(step: dict) -> str:
    rows = [f"{'<b>' if faulty else ''}{name}: {value:.3g} / {threshold:.3g}{'</b> ✗' if faulty else ''}"
            for name, value, threshold, faulty in step.get("indicators", [])]
    verdict = ("no decision" if step.get("reliable") is None else "reliable" if step["reliable"]
               else "faults: " + ", ".join(step.get("flagged") or []))
    return (f"<b>{verdict}</b><br>indicators (value / threshold):<br>" + "<br>".join(rows)
            + f"<br>next: {step.get('next', '')}")


def _legacy_steps(scene: dict) -> list[dict]:
    """The one-image episodes of a document written before the images were kept per step."""
    return [{"episode": k, "level": None, "steps": [{"image": uri, "camera_mm": [0.0, 0.0, 0.0],
                                                     "indicators": [], "reliable": None, "next": ""}]}
            for k, uri in enumerate(scene.get("episode_images") or [])]


def recovery_viewer(doc: dict) -> dict | None:
    """The recovery episodes image by image: one frame per (episode, image) of
    ``doc["scene"]["episode_steps"]``, with each level's counts, the image, its indicators
    and the decision, the action taken next, and the camera's path (top view)."""
    episodes = doc.get("episodes")
    if not isinstance(episodes, list) or not episodes or "levels" not in episodes[0]:
        return None
    scene = doc.get("scene") or {}
    shown = scene.get("episode_steps") or _legacy_steps(scene)
    if not shown:
        shown = [{"episode": k, "level": None, "steps": [{}]} for k in range(len(episodes))]
    levels = list(episodes[0]["levels"])
    top = max([float(episodes[e["episode"]]["levels"][lv].get(k) or 0) for e in shown for lv in levels
               for k in _LEVEL_KEYS] + [1.0])
    cams = [np.asarray([s.get("camera_mm", [0, 0, 0]) for s in e["steps"]], dtype=np.float64).reshape(-1, 3)
            for e in shown]
    span = max([float(np.abs(c[:, :2]).max()) for c in cams if len(c)] + [10.0]) * 1.2
    frames, names, titles, layouts = [], [], [], []
    for e, cam in zip(shown, cams):
        ep = episodes[e["episode"]]
        bars = [dict(type="bar", x=levels, y=[ep["levels"][lv].get(key) or 0 for lv in levels],
                     name=key.replace("n_", ""), marker=dict(color=color_of(j)))
                for j, key in enumerate(_LEVEL_KEYS)]
        notes = [dict(text=(f"<b>{'success' if ep['levels'][lv].get('success') else 'failed'}</b><br>flagged:<br>"
                            + ("<br>".join(ep["levels"][lv].get("flagged") or []) or "nothing")
                            + "<br>stop: " + "<br>".join(textwrap.wrap(str(ep["levels"][lv].get("stop", "")), 18))),
                      x=lv, xref="x", y=-0.08, yref="paper", yanchor="top", showarrow=False,
                      font=dict(size=10)) for lv in levels]
        n = int(e.get("n_images") or len(e["steps"]))      # the steps kept may be fewer
        for k, step in enumerate(e["steps"]):
            path = dict(type="scatter", mode="lines+markers", x=cam[:, 0], y=cam[:, 1], xaxis="x2", yaxis="y2",
                        name="camera path", showlegend=False, line=dict(color="#999"),
                        marker=dict(size=6, color="#999"))
            here = dict(type="scatter", mode="markers", x=cam[k:k + 1, 0], y=cam[k:k + 1, 1], xaxis="x2",
                        yaxis="y2", name="camera now", showlegend=False,
                        marker=dict(size=13, color="#d62728", symbol="diamond"))
            frames.append(bars + [path, here])
            names.append(f"{e['episode']}.{k + 1}")
            titles.append(f"episode {e['episode']}, {ep.get('fault_set')} (scene {ep.get('scene_seed')}), "
                          + (f"{e['level']} level, " if e.get("level") else "") + f"image {k + 1} of {n}")
            text = [dict(text=_indicator_text(step), xref="paper", yref="paper", x=0.47, y=0.5,
                         xanchor="left", yanchor="top", align="left", showarrow=False, font=dict(size=10))]
            caption = [dict(text=f"camera moves (top view, mm from the first image; viewpoint "
                                 f"{step.get('viewpoint', 0)})", xref="paper", yref="paper", x=1.0, y=1.07,
                            xanchor="right", showarrow=False, font=dict(size=10))]
            image = dict(source=step.get("image") or "", xref="paper", yref="paper", x=0.47, y=1.0,
                         sizex=0.25, sizey=0.48, xanchor="left", yanchor="top", layer="above",
                         visible=bool(step.get("image")))
            layouts.append({"annotations": notes + text + caption, "images": [image]})
    layout = {"barmode": "group", "height": 700, "margin": {"l": 60, "r": 20, "t": 60, "b": 270},
              "yaxis": {"title": {"text": "count"}, "range": [0, 1.1 * top]},
              "xaxis": {"domain": [0.0, 0.42], "showticklabels": True},
              "xaxis2": {"domain": [0.8, 1.0], "anchor": "y2", "range": [-span, span],
                         "title": {"text": "x (mm)"}},
              "yaxis2": {"domain": [0.45, 1.0], "anchor": "x2", "range": [-span, span],
                         "scaleanchor": "x2", "title": {"text": "y (mm)"}}}
    fig = animated(frames[0], frames, names, f"{doc.get('scenario')}: episodes (images, indicators, "
                   "camera moves)", layout, slider_y=-0.42)
    for fr, title, extra in zip(fig["frames"], titles, layouts):
        fr["layout"]["title"]["text"] += f": {title}"
        fr["layout"].update(extra)
    fig["layout"]["title"]["text"] += f": {titles[0]}"
    fig["layout"].update(layouts[0])
    return fig
