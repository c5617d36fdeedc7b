"""Down-sampled point clouds of the cooperative team, for the report's team viewer.

The results document keeps the team's poses, not its depth images. :func:`team_clouds`
re-makes run 0's scenario exactly as the comparison did (the spec's ``make_scenario`` with
the document's options and profile, ``reset`` with run 0's scenario seed: the Scenario
contract makes that the same episode, bit for bit), back-projects each robot's depth image
(:func:`probrob.cooperative.kernels.depth_to_points`) and keeps at most
:data:`MAX_POINTS` evenly spaced points per robot at the document's snapshot steps, in that
robot's camera frame (metres, millimetre precision).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Points kept per robot and step.
MAX_POINTS = 150


def downsampled_cloud(depth: Any, K: Any, max_points: int = MAX_POINTS) -> list[list[float]]:
    """At most ``max_points`` evenly spaced valid points of a depth image, camera frame."""
    from probrob.cooperative.kernels import depth_to_points

    vertices, valid = depth_to_points(depth, K)
    pts = vertices[valid]
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).round().astype(int)]
    return np.round(pts, 3).tolist()


def team_clouds(doc: dict) -> dict | None:
    """``{"frame": "camera", "steps": [...], "points": [step][robot][n][3]}`` of run 0, or
    None for a document that is not a cooperative comparison (or whose spec is unknown)."""
    from probrob.experiments.registry import get_scenario

    traces = doc.get("traces") or {}
    steps = traces.get("snapshot_steps") or []
    if not str(doc.get("scenario", "")).startswith("cooperative") or not steps or not doc.get("run_seeds"):
        return None
    try:
        spec = get_scenario(doc["scenario"])
        options = spec.resolve_options(doc.get("options") or None)
        profile = spec.resolve_profile(doc.get("profile"))
    except ValueError:
        return None
    scenario = spec.make_scenario(None, options, profile)
    keep, points = set(steps), []
    try:
        obs, _ = scenario.reset(seed=int(doc["run_seeds"][0]))
        for t in range(int(scenario.n_steps) + 1):
            if t > 0:
                _, obs, _ = scenario.step()
            if t in keep:
                points.append([downsampled_cloud(d, K) for d, K in zip(obs.depth, obs.K)])
    finally:
        scenario.close()
    return {"frame": "camera", "steps": list(steps), "points": points}
