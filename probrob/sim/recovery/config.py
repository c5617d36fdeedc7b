"""The ``[recovery]`` table of the recovery cell's world file (see :mod:`probrob.sim.recovery.world`).

:func:`read_recovery_table` checks it, and the names it gives against the world's robots,
cameras and bodies, before anything is built: a wrong key is a
:class:`~probrob.core.WorldError` naming the file, the key and what was expected.
"""

from __future__ import annotations

import os
from typing import Any

from probrob.recovery.models import WORKPIECES
from probrob.sim.paths import resolve_world_path
from probrob.sim.schema import Field, check_table, check_table_list, world_error
from probrob.sim.worldfile import WorldSpec, read_world_file

__all__ = ["read_recovery_table"]

_FIELDS = {
    "arm": Field("str"), "camera": Field("str"), "platform_group": Field("str"),
    "dist": Field("vector", length=(4, 5)),
    "focal_length_mm": Field("float", minimum=1e-3), "noise_std": Field("float", minimum=0.0),
    "supersample": Field("int", minimum=1),
    "hand_eye_nominal_position": Field("vector", length=3), "hand_eye_nominal_rpy": Field("vector", length=3),
    "grid_cols": Field("int", minimum=3), "grid_rows": Field("int", minimum=3),
    "grid_spacing": Field("float", minimum=1e-4), "grid_radius": Field("float", minimum=1e-5),
    "grid_margin": Field("float", minimum=0.0),
    "calibration_table_centre": Field("vector", length=3), "calibration_table_yaw_deg": Field("float"),
    "part_expected": Field("vector", length=3), "part_color": Field("vector", length=3, minimum=0.0),
    "part_specular": Field("float", minimum=0.0), "part_shininess": Field("float", minimum=0.0),
    "lamp_body": Field("str"), "lamp_intensity": Field("float", minimum=0.0),
    "room_light": Field("float", minimum=0.0), "ring_light": Field("float", 0.0, minimum=0.0), "workpiece": Field("str", "box", choices=tuple(WORKPIECES)),
}
_SHINY_FIELDS = {"body": Field("str"), "specular": Field("float", minimum=0.0),
                 "shininess": Field("float", minimum=0.0)}
_WORKPIECE_FIELDS = {"model": Field("str", choices=tuple(WORKPIECES)), "position": Field("vector", length=3),
                     "yaw_deg": Field("float", 0.0), "color": Field("vector", (0.6, 0.6, 0.6), length=3,
                                                                    minimum=0.0)}


def read_recovery_table(world: str | os.PathLike) -> tuple[WorldSpec, dict[str, Any], list[dict], list[dict]]:
    """``(spec, values, shiny, workpieces)`` of the world file named ``world``.

    ``values`` holds the checked keys of ``[recovery]``; ``shiny`` and ``workpieces`` the
    checked ``[[recovery.shiny]]`` and ``[[recovery.workpieces]]`` tables.

    Raises
    ------
    probrob.core.WorldError
        Not a recovery world, a wrong key, or a camera, robot or body it names is missing.
    """
    path = resolve_world_path(world)
    spec = read_world_file(path)
    if spec.scenario != "recovery":
        raise world_error(path, "world.scenario", f"expected 'recovery' for RecoveryWorld, got {spec.scenario!r}")
    raw = dict(spec.scenario_table)
    lists = {k: raw.pop(k, []) for k in ("shiny", "workpieces")}
    cfg = check_table(raw, _FIELDS, where="recovery", file=path)
    shiny = check_table_list(lists["shiny"], _SHINY_FIELDS, where="recovery.shiny", file=path)
    pieces = check_table_list(lists["workpieces"], _WORKPIECE_FIELDS, where="recovery.workpieces",
                              file=path)
    cams = {c.name: c for c in spec.cameras}
    if cfg["camera"] not in cams:
        raise world_error(path, "recovery.camera", f"no camera named {cfg['camera']!r}")
    cam = cams[cfg["camera"]]
    if cam.mount != "link" or cam.robot != cfg["arm"] or cam.link != "flange":
        raise world_error(path, "recovery.camera", "expected a camera on the arm's 'flange' link")
    if cfg["arm"] not in {r.name for r in spec.robots}:
        raise world_error(path, "recovery.arm", f"no robot named {cfg['arm']!r}")
    names = {b.name for b in spec.bodies}
    for i, s in enumerate(shiny):
        if s["body"] not in names:
            raise world_error(path, f"recovery.shiny[{i}].body", f"no body named {s['body']!r}")
    if cfg["lamp_body"] not in names:
        raise world_error(path, "recovery.lamp_body", f"no body named {cfg['lamp_body']!r}")
    return spec, cfg, shiny, pieces
