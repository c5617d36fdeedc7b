"""A step slider and a play button on a plotly figure (its ``frames``, one per step)."""

from __future__ import annotations

from typing import Sequence

#: The frame title's prefix; the browser test reads it back to see the shown step.
STEP_PREFIX = "step "


def animated(data: list[dict], frames: Sequence[list[dict]], steps: Sequence[int], title: str,
             layout: dict, *, redraw: bool = True, slider_y: float = 0.0) -> dict:
    """A figure whose ``frames[i]`` (the data of every trace) is shown at ``steps[i]``.

    The slider's label and the title name the step (``"... | step 12"``); the play button
    runs through the frames, pause stops. ``data`` is the first frame's; ``slider_y`` (paper
    coordinates) lowers the slider and the buttons below what a figure draws under its axes.
    """
    if len(frames) != len(steps) or not frames:
        raise ValueError(f"frames: expected one frame per step (at least one), got "
                         f"{len(frames)} frames for {len(steps)} steps")
    names = [str(s) for s in steps]
    fr = [{"name": n, "data": d, "layout": {"title": {"text": f"{title} | {STEP_PREFIX}{n}"}}}
          for n, d in zip(names, frames)]
    anim = {"mode": "immediate", "frame": {"duration": 0, "redraw": redraw}, "transition": {"duration": 0}}
    slider = {"active": 0, "x": 0.16, "len": 0.84, "y": slider_y, "pad": {"t": 30},
              "currentvalue": {"prefix": STEP_PREFIX, "visible": True},
              "steps": [{"label": n, "method": "animate", "args": [[n], anim]} for n in names]}
    play = {"type": "buttons", "showactive": False, "x": 0.0, "y": slider_y, "xanchor": "left",
            "yanchor": "top", "pad": {"t": 30, "r": 10}, "direction": "left",
            "buttons": [{"label": "play", "method": "animate",
                         "args": [None, {**anim, "frame": {"duration": 250, "redraw": redraw},
                                         "fromcurrent": True}]},
                        {"label": "pause", "method": "animate", "args": [[None], anim]}]}
    full = {**layout, "title": {"text": f"{title} | {STEP_PREFIX}{names[0]}"}, "sliders": [slider],
            "updatemenus": [*layout.get("updatemenus", []), play]}
    full.setdefault("margin", {"l": 60, "r": 20, "t": 50, "b": 90})
    return {"data": data, "layout": full, "frames": fr}
