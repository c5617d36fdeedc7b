"""The 3-D belief viewers (tracking, arm, cooperative team) and the recovery episodes.

Each returns a plotly figure (dict) with a step slider and a play button, or None when the
document lacks what it draws:

* tracking: the heaviest translation particles of run 0 in 3-D (marker size by weight), the
  truth, and the orientation histogram's roll / pitch / yaw marginals;
* arm: the true and estimated flange trajectories (forward kinematics of the joints, from
  ``doc["scene"]["trajectories"]``) with the flange at the shown step;
* cooperative team: each robot's true and estimated position relative to robot 0, the
  localization tree's edges and each robot's down-sampled point cloud placed with its true
  pose (``doc["scene"]["team_clouds"]``);
* recovery: one frame per episode, its first image (``doc["scene"]["episode_images"]``),
  the indicators each error-handling level flagged, its actions, camera moves and images
  taken, and whether it succeeded.
"""

from __future__ import annotations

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


def _cloud_trace(poses: np.ndarray, clouds: list, robot: int) -> dict:
    """Robot ``robot``'s down-sampled cloud placed with its true pose T_0i = (t, rotvec)."""
    from scipy.spatial.transform import Rotation

    pts = np.asarray(clouds[robot] if robot < len(clouds) else [], dtype=np.float64).reshape(-1, 3)
    if len(pts):
        pts = Rotation.from_rotvec(poses[robot, 3:6]).apply(pts) + poses[robot, :3]
    else:
        pts = np.full((1, 3), np.nan)
    return dict(type="scatter3d", mode="markers", name=f"R{robot} cloud (true pose)",
                legendgroup="clouds", marker=dict(size=1.5, color=color_of(robot + 5), opacity=0.6),
                **_xyz(pts))


def team_viewer(doc: dict) -> dict | None:
    """Each robot's true and estimated position relative to robot 0 and the tree's edges."""
    snaps, steps, truth = _run0(doc)
    names = [n for n, v in snaps.items() if v and "pose_mean" in v[0]]
    if not names or not steps or truth is None:
        return None
    clouds = ((doc.get("scene") or {}).get("team_clouds") or {}).get("points")
    frames = []
    for i, step in enumerate(steps):
        m = len(snaps[names[0]][i]["pose_mean"]) // 6
        poses = np.vstack([np.zeros(6), np.asarray(truth[step][: 6 * m]).reshape(m, 6)])
        tru = poses[:, :3]
        frame = [dict(type="scatter3d", mode="markers+text", name="truth", text=[f"R{r}" for r in range(m + 1)],
                      marker=dict(size=7, color="black", symbol="circle-open"), **_xyz(tru))]
        if clouds is not None:
            frame += [_cloud_trace(poses, clouds[i] if i < len(clouds) else [], r) for r in range(m + 1)]
        for j, name in enumerate(names):
            s = snaps[name][i]
            est = np.vstack([np.zeros(3), np.asarray(s["pose_mean"]).reshape(m, 6)[:, :3]])
            ok = [True] + [bool(v) for v in s.get("localized", [])]
            shown = np.where(np.asarray(ok)[:, None], est, np.nan)
            edges = []
            for child, parent in enumerate(int(p) for p in s.get("parent", [])):
                if parent >= 0 and ok[child] and ok[parent]:
                    edges += [shown[parent], shown[child], [np.nan] * 3]
            frame.append(dict(type="scatter3d", mode="markers", name=name, legendgroup=name,
                              marker=dict(size=5, color=color_of(j)), **_xyz(shown)))
            frame.append(dict(type="scatter3d", mode="lines", name=f"{name} tree", legendgroup=name,
                              showlegend=False, line=dict(color=color_of(j), width=3),
                              **_xyz(edges if edges else [[np.nan] * 3])))
        frames.append(frame)
    layout = {"scene": fixed_scene(frames), "height": 560}
    return animated(frames[0], frames, steps, f"{doc.get('scenario')}: team poses relative to robot 0, "
                    "run 0", layout)


_LEVEL_KEYS = ("n_actions", "n_camera_moves", "n_images")


def recovery_viewer(doc: dict) -> dict | None:
    """One frame per episode: actions, camera moves and images per level, flagged indicators."""
    episodes = doc.get("episodes")
    if not isinstance(episodes, list) or not episodes or "levels" not in episodes[0]:
        return None
    levels = list(episodes[0]["levels"])
    frames, titles, notes = [], [], []
    top = max([float(ep["levels"][lv].get(k) or 0) for ep in episodes for lv in levels for k in _LEVEL_KEYS] + [1.0])
    for ep in episodes:
        frames.append([dict(type="bar", x=levels, y=[ep["levels"][lv].get(key) or 0 for lv in levels],
                            name=key.replace("n_", ""), marker=dict(color=color_of(j)))
                       for j, key in enumerate(_LEVEL_KEYS)])
        notes.append([dict(text=(f"<b>{'success' if ep['levels'][lv].get('success') else 'failed'}</b><br>"
                                 f"flagged: {', '.join(ep['levels'][lv].get('flagged') or []) or 'nothing'}"
                                 f"<br>stop: {ep['levels'][lv].get('stop', '')}"),
                           x=lv, xref="x", y=-0.08, yref="paper", yanchor="top", showarrow=False,
                           font=dict(size=10)) for lv in levels])
        titles.append(f"{ep.get('fault_set')} (scene {ep.get('scene_seed')})")
    images = (doc.get("scene") or {}).get("episode_images") or []
    layout = {"barmode": "group", "height": 520, "margin": {"l": 60, "r": 20, "t": 60, "b": 200},
              "yaxis": {"title": {"text": "count"}, "range": [0, 1.1 * top]},
              "xaxis": {"domain": [0.0, 0.7] if images else [0, 1], "showticklabels": True}}
    fig = animated(frames[0], frames, list(range(len(episodes))),
                   f"{doc.get('scenario')}: episodes (faults, indicators, recovery moves)", layout,
                   slider_y=-0.3)
    caption = [dict(text="first image", xref="paper", yref="paper", x=0.87, y=1.07, showarrow=False,
                    xanchor="center")] if images else []
    for k, (fr, title) in enumerate(zip(fig["frames"], titles)):
        fr["layout"]["title"]["text"] += f": {title}"
        fr["layout"]["annotations"] = notes[k] + caption
        if images:
            fr["layout"]["images"] = [_first_image(images[k] if k < len(images) else None)]
    fig["layout"]["title"]["text"] += f": {titles[0]}"
    fig["layout"]["annotations"] = notes[0] + caption
    if images:
        fig["layout"]["images"] = [_first_image(images[0])]
    return fig


def _first_image(uri: str | None) -> dict:
    """The episode's first image in the figure's right-hand third (nothing if None)."""
    return dict(source=uri or "", xref="paper", yref="paper", x=0.74, y=1.0, sizex=0.26, sizey=0.9,
                xanchor="left", yanchor="top", layer="above", visible=uri is not None)
