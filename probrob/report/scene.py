"""The world in 3-D: a compact ``scene`` entry of the results document and its figure.

:func:`scene_of` reads the comparison's world file (bodies, robots, cameras) and, where the
state is a place in the world frame, the run-0 trajectories of the truth and of every
estimator, into plain numbers::

    {"world": "corridor",
     "bodies": [{"name", "kind", "group", "position": [3], "rotation": [[3x3]],
                 "size": [3], "color": [3]}],
     "robots": [{"name", "position": [3]}],
     "cameras": [{"name", "mount", "position": [3], "rotation": [[3x3]],
                  "hfov_deg", "vfov_deg", "far"}],
     "trajectories": {"frame": "world", "truth": [[x, y, z], ...], "<estimator>": [...]}}

A camera on a robot's base is placed with the robot's start pose; one on a link (the arm's
eye-in-hand camera) is left out of the static picture. A cooperative comparison adds
``team_clouds`` (:func:`probrob.report.clouds.team_clouds`), a recovery comparison
``episode_steps`` (:func:`probrob.report.episodes.episode_steps`). Nothing here is a
metric.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

#: Scenarios whose state starts with a position in the world frame, and how to lift it to 3-D.
_PLANAR = ("localization",)
_CORRIDOR_HEIGHT_M = 0.3


def _body_size(body: Any) -> list[float]:
    if body.size is not None:
        return [float(v) * body.scale for v in body.size]
    if body.radius is not None:
        r = 2.0 * float(body.radius)
        return [r, r, float(body.length) if body.length is not None else r]
    return [0.1 * body.scale] * 3        # a URDF mesh: a small box marks where it is


def _rotation(quaternion: Any) -> list[list[float]]:
    from scipy.spatial.transform import Rotation

    return np.round(Rotation.from_quat(quaternion).as_matrix(), 5).tolist()


def _camera(cam: Any, robots: dict[str, Any]) -> dict | None:
    from scipy.spatial.transform import Rotation

    R, t = Rotation.from_quat(cam.orientation).as_matrix(), np.asarray(cam.position, float)
    if cam.mount == "base":
        robot = robots.get(cam.robot) or next(iter(robots.values()), None)
        if robot is None:
            return None
        Rb = Rotation.from_quat(robot.orientation).as_matrix()
        R, t = Rb @ R, Rb @ t + np.asarray(robot.position, float)
    elif cam.mount != "world":
        return None
    return {"name": cam.name, "mount": cam.mount, "position": np.round(t, 4).tolist(),
            "rotation": np.round(R, 5).tolist(),
            "hfov_deg": round(math.degrees(2 * math.atan(cam.width / (2 * cam.fx))), 3),
            "vfov_deg": round(math.degrees(2 * math.atan(cam.height / (2 * cam.fy))), 3),
            "far": float(min(cam.far, 0.6))}


def _world_entry(path: Path) -> dict:
    from probrob.sim.worldfile import read_world_file

    spec = read_world_file(path)
    robots = {r.name: r for r in spec.robots}
    bodies = [{"name": b.name, "kind": b.kind, "group": b.group,
               "position": [round(float(v), 4) for v in b.position],
               "rotation": _rotation(b.orientation), "size": [round(v, 4) for v in _body_size(b)],
               "color": [round(float(c), 3) for c in (b.color or (0.6, 0.6, 0.6))[:3]]}
              for b in spec.bodies]
    cameras = [c for c in (_camera(c, robots) for c in spec.cameras) if c is not None]
    return {"world": spec.name, "bodies": bodies, "cameras": cameras,
            "robots": [{"name": r.name, "position": [round(float(v), 4) for v in r.position]}
                       for r in spec.robots]}


def flange_positions(joints: Any, robot: str = "irb120") -> list[list[float]]:
    """Flange positions (m, base frame) of joint vectors ``(n, n_joints)`` by the DH table."""
    from probrob.geometry import DH_TABLES, forward_kinematics

    dh = DH_TABLES[robot]
    q = np.asarray(joints, dtype=np.float64)
    return [np.round(forward_kinematics(dh, row[: dh.n_joints])[:3, 3], 5).tolist() for row in q]


def _trajectories(doc: dict, robot_names: list[str]) -> dict | None:
    traces = doc.get("traces") or {}
    truth = (traces.get("truth") or [None])[0]
    if truth is None:
        return None
    paths = {"truth": truth, **traces.get("estimate_run0", {})}
    family = str(doc.get("scenario", "")).split("-")[0].split("_")[0]
    if family == "corridor":
        return {"frame": "world", **{k: [[float(s[0]), 0.0, _CORRIDOR_HEIGHT_M] for s in v]
                                     for k, v in paths.items()}}
    if family in _PLANAR:
        return {"frame": "world", **{k: [[float(s[0]), float(s[1]), 0.05] for s in v]
                                     for k, v in paths.items()}}
    if family == "arm":
        from probrob.geometry import DH_TABLES

        robot = next((n for n in robot_names if n in DH_TABLES), None)
        if robot is None:
            return None
        return {"frame": "world", **{k: flange_positions(v, robot) for k, v in paths.items()}}
    return None


def scene_of(doc: dict) -> dict | None:
    """The ``scene`` entry for ``doc`` (see the module docstring); None without a world file."""
    world = doc.get("world")
    path = Path(str(world)) if world else None
    if path is None or path.suffix != ".toml" or not path.is_file():
        return None
    scene = _world_entry(path)
    trajectories = _trajectories(doc, [r["name"] for r in scene["robots"]])
    if trajectories is not None:
        scene["trajectories"] = trajectories
    return scene


def _without_sim(fn, doc: dict) -> Any:
    """``fn(doc)``, or None where the simulator (the ``sim`` extra: pybullet) is not installed."""
    try:
        return fn(doc)
    except ImportError:
        return None


def attach_scene(doc: dict) -> dict:
    """Put :func:`scene_of` ``(doc)`` into ``doc["scene"]`` (in place, if there is a world) and
    return ``doc``. A document that has a scene keeps it; without pybullet (the ``sim``
    extra) the parts read from the simulator are left out."""
    if "scene" not in doc:
        from probrob.report.clouds import team_clouds
        from probrob.report.episodes import episode_steps

        scene = _without_sim(scene_of, doc) or {}
        clouds, images = _without_sim(team_clouds, doc), _without_sim(episode_steps, doc)
        if clouds is not None:
            scene["team_clouds"] = clouds
        if images is not None:
            scene["episode_steps"] = images
        if scene:
            doc["scene"] = scene
    return doc


# -- the figure ---------------------------------------------------------------------------
_BOX_FACES = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                       [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 3, 7], [0, 7, 4]])
_BOX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                         [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]]) / 2.0


def _box_mesh(body: dict) -> dict:
    corners = (np.asarray(body["rotation"]) @ (_BOX_CORNERS * body["size"]).T).T + body["position"]
    r, g, b = (int(255 * c) for c in body["color"])
    return dict(type="mesh3d", x=corners[:, 0], y=corners[:, 1], z=corners[:, 2],
                i=_BOX_FACES[:, 0], j=_BOX_FACES[:, 1], k=_BOX_FACES[:, 2],
                color=f"rgb({r},{g},{b})", opacity=0.35 if body["size"][2] > 0.05 else 0.6,
                name=body["name"], hovertext=body["name"], hoverinfo="text",
                legendgroup="bodies", showlegend=False, flatshading=True)


def frustum_lines(camera: dict) -> np.ndarray:
    """Polyline (with NaN breaks) of a camera's frustum to depth ``far``: shape (n, 3)."""
    R, t, d = np.asarray(camera["rotation"]), np.asarray(camera["position"]), camera["far"]
    w, h = d * math.tan(math.radians(camera["hfov_deg"]) / 2), d * math.tan(math.radians(camera["vfov_deg"]) / 2)
    corners = [(R @ np.array([sx * w, sy * h, d])) + t for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    nan = np.full(3, np.nan)
    pts = [t, corners[0], corners[1], t, corners[2], corners[3], t, nan,
           corners[0], corners[3], nan, corners[1], corners[2]]
    return np.vstack(pts)


def _axis_ranges(data: list[dict]) -> dict:
    """Axis ranges around what matters: a body much larger than everything else (a floor of
    8 x 8 m under a 1 m table) is cut at the others' extent instead of shrinking them."""
    def bounds(trace: dict) -> np.ndarray:
        p = np.column_stack([np.asarray(trace[a], dtype=np.float64) for a in "xyz"])
        p = p[np.isfinite(p).all(axis=1)]
        return np.vstack([p.min(axis=0), p.max(axis=0)]) if len(p) else np.full((2, 3), np.nan)

    boxes = [bounds(t) for t in data]
    small = [b for t, b in zip(data, boxes) if t["type"] != "mesh3d" or np.ptp(b, axis=0).max() < 3.0]
    small = [b for b in small if np.isfinite(b).all()]
    if not small:
        return {}
    lo, hi = np.min([b[0] for b in small], axis=0), np.max([b[1] for b in small], axis=0)
    return scene_axes(lo, hi)


def scene_axes(lo, hi, pad_fraction: float = 0.1) -> dict:
    """A plotly 3-D ``scene`` spanning ``[lo, hi]`` (padded) with the true proportions
    (``aspectmode="manual"``; an axis thinner than a fifth of the widest is widened to it)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    pad = pad_fraction * max(float(np.max(hi - lo)), 1e-3)
    lo, hi = lo - pad, hi + pad
    ratio = np.maximum((hi - lo) / (hi - lo).max(), 0.2)
    scene: dict = {"aspectmode": "manual", "aspectratio": dict(zip("xyz", ratio.tolist()))}
    for k, a in enumerate("xyz"):
        scene[f"{a}axis"] = {"range": [float(lo[k]), float(hi[k])], "title": {"text": f"{a} (m)"}}
    return scene


def world_figure(scene: dict) -> dict:
    """A plotly figure (dict) of ``scene``: bodies as boxes, camera frusta, robots and paths."""
    data: list[dict] = [_box_mesh(b) for b in scene.get("bodies", [])]
    for cam in scene.get("cameras", []):
        p = frustum_lines(cam)
        data.append(dict(type="scatter3d", mode="lines", x=p[:, 0], y=p[:, 1], z=p[:, 2],
                         name=f"camera {cam['name']}", legendgroup="cameras",
                         line=dict(color="#444", width=3)))
    robots = scene.get("robots", [])
    if robots:
        pos = np.asarray([r["position"] for r in robots])
        data.append(dict(type="scatter3d", mode="markers+text", x=pos[:, 0], y=pos[:, 1], z=pos[:, 2],
                         text=[r["name"] for r in robots], name="robots",
                         marker=dict(size=6, color="#d62728", symbol="diamond")))
    for name, path in (scene.get("trajectories") or {}).items():
        if name == "frame":
            continue
        p = np.asarray(path, dtype=np.float64)
        data.append(dict(type="scatter3d", mode="lines", x=p[:, 0], y=p[:, 1], z=p[:, 2],
                         name=f"{name} (run 0)", line=dict(width=5 if name == "truth" else 3,
                                                          dash="solid" if name == "truth" else "dot")))
    layout = dict(title=dict(text=f"world {scene.get('world', '')}: bodies, cameras, robots, run-0 paths"),
                  scene=_axis_ranges(data) or {"aspectmode": "data"},
                  height=560, margin=dict(l=0, r=0, t=40, b=0))
    return {"data": data, "layout": layout}
