"""Recovery episodes image by image, for the report's step-through viewer.

The recovery comparison's document lists its episodes (fault set, scene seed, what each
level did) but keeps no image. :func:`episode_steps` re-runs the first
:data:`EPISODES_PER_FAULT_SET` episodes of each fault set through the same closed loop the
comparison ran (:func:`probrob.recovery.loop.run_closed_loop` with the level's policy, the
recovery estimator, the document's world and the episode's scene seed: the same episode,
image for image) behind a :class:`RecordingPerception`, and keeps per image a small JPEG,
the indicators' values against their thresholds and the decision, the action taken next
(the camera move among them) and where the robot put the camera.

The level shown is the one that acts: ``full`` recovery where the document has it (Blessing,
Lanser and Zierl, "Vision-based handling with a mobile robot", Fig. 2: perceive, decide,
recover), else the first level the document names.
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

#: Episodes shown per fault set (the first scenes), and images kept per episode at most.
EPISODES_PER_FAULT_SET = 1
MAX_IMAGES = 12
#: Width of the kept images (pixels) and their JPEG quality.
THUMB_WIDTH = 200
JPEG_QUALITY = 70


def thumbnail_uri(image: Any, width: int = THUMB_WIDTH, quality: int = JPEG_QUALITY) -> str:
    """A grey ``image`` (any float or integer array) as a small JPEG data URI."""
    from PIL import Image

    a = np.nan_to_num(np.asarray(image, dtype=np.float64), nan=0.0)
    a = np.clip(a, 0, 255).astype(np.uint8)
    img = Image.fromarray(a if a.ndim == 2 else a[..., :3])
    h = max(1, round(img.height * width / img.width))
    buf = io.BytesIO()
    img.resize((width, h), Image.BILINEAR).save(buf, format="JPEG", quality=int(quality), optimize=True)
    return "data:image/jpeg;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


class RecordingPerception:
    """A perception, unchanged, that keeps every observation it captures (in ``log``)."""

    def __init__(self, perception: Any):
        self.perception, self.log = perception, []
        self.view_model = perception.view_model

    @property
    def truth(self) -> Any:
        return self.perception.truth

    def capture(self, request: Any) -> Any:
        obs = self.perception.capture(request)
        self.log.append(obs)
        return obs


def _factory(doc: dict) -> tuple[Any, Any]:
    from probrob.experiments.recovery import resolve_world
    from probrob.experiments.registry import get_scenario
    from probrob.recovery.episodes import synthetic_factory
    from probrob.recovery.models import WORKPIECES
    from probrob.recovery.recognition import build_view_model

    options = get_scenario(doc["scenario"]).resolve_options(doc.get("options") or None)
    world = resolve_world(doc.get("world"), options)
    if world["kind"] == "synthetic":
        return build_view_model(WORKPIECES[world["workpiece"]]()), synthetic_factory
    from probrob.sim.recovery import make_perception_factory

    factory = make_perception_factory(world["path"])
    return build_view_model(WORKPIECES[factory.workpiece]()), factory


def shown_level(episode: dict) -> str | None:
    """The level whose loop the viewer steps through: ``full``, else the first known one."""
    from probrob.experiments.recovery import LEVELS

    levels = [lv for lv in episode.get("levels", {}) if lv in LEVELS]
    return "full" if "full" in levels else (levels[0] if levels else None)


def chosen_episodes(episodes: list[dict], per_fault_set: int = EPISODES_PER_FAULT_SET) -> list[int]:
    """Indices of the first ``per_fault_set`` episodes of each fault set, in document order."""
    seen: dict[str, int] = {}
    out = []
    for i, ep in enumerate(episodes):
        key = str(ep.get("fault_set"))
        if seen.get(key, 0) < per_fault_set and shown_level(ep) is not None:
            seen[key] = seen.get(key, 0) + 1
            out.append(i)
    return out


def _step(obs: Any, decision: Any, after: str, origin: np.ndarray) -> dict:
    centre = np.asarray(obs.T_world_camera)[:3, 3]
    indicators = [] if decision is None else [
        [r.fault.value, round(float(r.value), 4), round(float(r.threshold), 4), bool(r.faulty)]
        for r in decision.indicators]
    return {"image": thumbnail_uri(obs.image),
            "viewpoint": int(obs.request.viewpoint),
            "camera_mm": np.round(1e3 * (centre - origin), 1).tolist(),
            "reliable": None if decision is None else bool(decision.reliable),
            "flagged": [] if decision is None else [f.value for f in decision.faults],
            "indicators": indicators, "next": after}


def record_episode(view_model: Any, factory: Any, episode: dict, level: str) -> dict:
    """One episode of ``level`` re-run in the closed loop, image by image (module docstring)."""
    from probrob.experiments.recovery import LEVELS
    from probrob.recovery.estimator import RecoveryEstimator
    from probrob.recovery.loop import run_closed_loop
    from probrob.recovery.synthetic import InjectedFault

    seed = int(episode["scene_seed"])
    perception, request = factory(view_model, tuple(InjectedFault(f) for f in episode["faults"]), seed)
    recording = RecordingPerception(perception)
    out = run_closed_loop(RecoveryEstimator(view_model), LEVELS[level].clone(), recording, request, rng=seed)
    origin = np.asarray(recording.log[0].T_world_camera)[:3, 3] if recording.log else np.zeros(3)
    actions = [a for a in out.actions]
    steps = []
    for k, obs in enumerate(recording.log[:MAX_IMAGES]):
        decision = out.decisions[k] if k < len(out.decisions) else None
        after = (f"{actions[k].operator.value}: {actions[k].detail}" if k < len(actions)
                 else f"stop: {out.stop.value}")
        steps.append(_step(obs, decision, after, origin))
    return {"level": level, "n_images": len(recording.log), "n_camera_moves": int(out.n_camera_moves),
            "stop": out.stop.value, "steps": steps}


def episode_steps(doc: dict, per_fault_set: int = EPISODES_PER_FAULT_SET) -> list[dict] | None:
    """``[{"episode": index into doc["episodes"], "level", "n_images", "n_camera_moves",
    "stop", "steps": [{"image", "viewpoint", "camera_mm", "reliable", "flagged",
    "indicators": [[fault, value, threshold, faulty], ...], "next"}, ...]}, ...]`` of a
    recovery document (None for other documents)."""
    episodes = doc.get("episodes")
    if doc.get("scenario") != "recovery" or not isinstance(episodes, list) or not episodes:
        return None
    view_model, factory = _factory(doc)
    out = []
    try:
        for i in chosen_episodes(episodes, per_fault_set):
            level = shown_level(episodes[i])
            out.append({"episode": i, **record_episode(view_model, factory, episodes[i], level)})
    finally:
        close = getattr(factory, "close", None)
        if callable(close):
            close()
    return out
