"""The first image of each recovery episode, as small PNG thumbnails for the report.

The recovery comparison's document lists its episodes (fault set, scene seed, what each
level did) but keeps no image. :func:`episode_thumbnails` re-makes each episode's scene
through the same perception factory and seed the comparison used (the synthetic world or
the document's world file) and captures the initial request's image: the picture the
fault indicators looked at first. At most :data:`MAX_EPISODES` thumbnails, each
:data:`THUMB_WIDTH` pixels wide, as ``data:image/png;base64`` URIs.
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

MAX_EPISODES = 60
THUMB_WIDTH = 112


def thumbnail_uri(image: Any, width: int = THUMB_WIDTH) -> str:
    """A grey ``image`` (any float or integer array) as a small PNG data URI."""
    from PIL import Image

    a = np.nan_to_num(np.asarray(image, dtype=np.float64), nan=0.0)
    a = np.clip(a, 0, 255).astype(np.uint8)
    img = Image.fromarray(a if a.ndim == 2 else a[..., :3])
    h = max(1, round(img.height * width / img.width))
    buf = io.BytesIO()
    img.resize((width, h), Image.BILINEAR).save(buf, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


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


def episode_thumbnails(doc: dict) -> list[str] | None:
    """One thumbnail per episode of a recovery document (None for other documents)."""
    episodes = doc.get("episodes")
    if doc.get("scenario") != "recovery" or not isinstance(episodes, list) or not episodes:
        return None
    from probrob.recovery.synthetic import InjectedFault

    view_model, factory = _factory(doc)
    out = []
    try:
        for ep in episodes[:MAX_EPISODES]:
            faults = tuple(InjectedFault(f) for f in ep["faults"])
            perception, request = factory(view_model, faults, int(ep["scene_seed"]))
            out.append(thumbnail_uri(perception.capture(request).image))
    finally:
        close = getattr(factory, "close", None)
        if callable(close):
            close()
    return out
