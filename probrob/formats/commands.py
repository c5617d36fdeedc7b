"""``probrob formats ...``: export probrob episodes in the field's formats and run the
estimators on recordings in them.

    probrob formats tum-export arm OUT [--trajectory move_rnd --n-steps 30 --stride 4]
    probrob formats tum-export cooperative OUT [--world coop_room --max-robots 3]
    probrob formats tum-run SEQ [--tracker slam|vo] [--intrinsics fr1|fx,fy,cx,cy]
    probrob formats bop-export OUT [--n-steps 4 --runs 1 --object duck]
    probrob formats bop-run OUT/SCENE [--particles 20 --step-deg 15]
    probrob formats ros-export corridor|tracking OUT [--ros 1|2]
    probrob formats ros-run corridor|tracking BAG

Results go to stdout as one JSON document per run (``--json FILE`` also writes it). The
commands are registered on the ``probrob`` group by :func:`register`, which receives the
CLI's one-line error wrapper (so this module does not import :mod:`probrob.cli`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

import click

__all__ = ["register"]


def _emit(doc: Any, json_path: str | None) -> None:
    text = json.dumps(doc, indent=1)
    click.echo(text)
    if json_path is not None:
        Path(json_path).write_text(text + "\n", encoding="utf-8")


def _intrinsics(text: str | None) -> Any:
    """``fr1`` (a key of TUM_INTRINSICS) or ``fx,fy,cx,cy`` -> K, or None."""
    if text is None:
        return None
    from probrob.formats.tum import TUM_INTRINSICS, camera_matrix

    if text in TUM_INTRINSICS:
        return camera_matrix(*TUM_INTRINSICS[text])
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise ValueError(f"--intrinsics: expected one of {sorted(TUM_INTRINSICS)} or "
                         f"fx,fy,cx,cy, got {text!r}")
    return camera_matrix(*values)


def register(main: click.Group, one_line_errors: Callable) -> click.Group:
    """Add the ``formats`` group to ``main``; ``one_line_errors`` wraps every command."""

    @main.group("formats", short_help="TUM RGB-D and BOP: export episodes, run on recordings.")
    def formats_group() -> None:
        """The field's formats: TUM RGB-D sequences and BOP scenes, in and out."""

    @formats_group.command("tum-export")
    @click.argument("source", type=click.Choice(["arm", "cooperative"]))
    @click.argument("out", type=click.Path(file_okay=False))
    @click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True)
    @click.option("--world", multiple=True, help="World(s) (default: arm_cell / the five "
                                                 "cooperative data sets).")
    @click.option("--trajectory", default="move_rnd", show_default=True, help="Arm motion.")
    @click.option("--n-steps", type=click.IntRange(min=1), default=30, show_default=True,
                  help="Arm: steps after the first frame.")
    @click.option("--stride", type=click.IntRange(min=1), default=4, show_default=True,
                  help="Arm: every stride-th sample of the motion.")
    @click.option("--n-snapshots", type=click.IntRange(min=1), default=None,
                  help="Cooperative: snapshots per data set.")
    @click.option("--max-robots", type=click.IntRange(min=2), default=None,
                  help="Cooperative: the first robots of each data set only.")
    @one_line_errors
    def tum_export(source: str, out: str, seed: int, world: tuple[str, ...], trajectory: str,
                   n_steps: int, stride: int, n_snapshots: int | None,
                   max_robots: int | None) -> None:
        """Write an arm-cell episode (flange camera) or each cooperative robot's views as
        TUM RGB-D sequences under OUT."""
        from probrob.formats.tum_export import export_arm_sequence, export_cooperative_sequences

        if source == "arm":
            if len(world) > 1:
                raise ValueError("--world: expected one arm-cell world")
            folders = [export_arm_sequence(out, world=world[0] if world else "arm_cell",
                                           trajectory=trajectory, n_steps=n_steps,
                                           stride=stride, seed=seed)]
        else:
            folders = export_cooperative_sequences(out, worlds=list(world) or None, seed=seed,
                                                   n_snapshots=n_snapshots,
                                                   max_robots=max_robots)
        for f in folders:
            click.echo(f"wrote {f}/")

    @formats_group.command("tum-run")
    @click.argument("sequence", type=click.Path(file_okay=False))
    @click.option("--tracker", type=click.Choice(["slam", "vo"]), default="slam",
                  show_default=True)
    @click.option("--intrinsics", default=None, metavar="fr1|fr2|fr3|ros|FX,FY,CX,CY",
                  help="The camera when the sequence has no camera.json.")
    @click.option("--no-board", is_flag=True,
                  help="Anchor on the first frame even if camera.json names a board.")
    @click.option("--n-features", type=click.IntRange(min=50), default=1000,
                  show_default=True)
    @click.option("--estimate", "estimate_path", type=click.Path(dir_okay=False), default=None,
                  help="Write the estimated trajectory (TUM format) here.")
    @click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None)
    @one_line_errors
    def tum_run(sequence: str, tracker: str, intrinsics: str | None, no_board: bool,
                n_features: int, estimate_path: str | None, json_path: str | None) -> None:
        """Run the arm's SLAM front end (or VO) on a TUM sequence; print ATE and RPE (m)."""
        from probrob.formats.tum_run import run_sequence

        run = run_sequence(sequence, tracker, n_features=n_features, use_board=not no_board,
                           K=_intrinsics(intrinsics), estimate_out=estimate_path)
        _emit({"sequence": str(sequence), "tracker": tracker, **run.summary()}, json_path)

    @formats_group.command("bop-export")
    @click.argument("out", type=click.Path(file_okay=False))
    @click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True)
    @click.option("--runs", "-n", type=click.IntRange(min=1), default=1, show_default=True,
                  help="Episodes, one scene each (seeds seed, seed + 1, ...).")
    @click.option("--n-steps", type=click.IntRange(min=1), default=4, show_default=True)
    @click.option("--object", "object_name", default=None,
                  help="The tracked object (default: the seed's choice).")
    @click.option("--world", default="tracking_table", show_default=True)
    @one_line_errors
    def bop_export(out: str, seed: int, runs: int, n_steps: int, object_name: str | None,
                   world: str) -> None:
        """Write tracking episodes as BOP scenes (and the models as PLY) under OUT."""
        from probrob.formats.bop_export import export_tracking_scenes

        for f in export_tracking_scenes(out, world=world, seeds=range(seed, seed + runs),
                                        n_steps=n_steps, object_name=object_name):
            click.echo(f"wrote {f}/")

    @formats_group.command("bop-run")
    @click.argument("scene", type=click.Path(file_okay=False))
    @click.option("--particles", type=click.IntRange(min=2), default=20, show_default=True)
    @click.option("--step-deg", type=float, default=15.0, show_default=True,
                  help="The codebook's rotation grid.")
    @click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True)
    @click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None)
    @one_line_errors
    def bop_run(scene: str, particles: int, step_deg: float, seed: int,
                json_path: str | None) -> None:
        """Track a BOP scene's object with the single- and multi-view RBPF; ADD / ADD-S (mm)."""
        from probrob.formats.bop_run import run_scene

        result = run_scene(scene, n_particles=particles, step_deg=step_deg, seed=seed)
        _emit(result, json_path)

    @formats_group.command("ros-export")
    @click.argument("scenario", type=click.Choice(["corridor", "tracking"]))
    @click.argument("out", type=click.Path())
    @click.option("--ros", type=click.Choice(["1", "2"]), default="2", show_default=True,
                  help="ROS 1 (a .bag file) or ROS 2 (a folder, sqlite3).")
    @click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True)
    @click.option("--n-steps", type=click.IntRange(min=1), default=None,
                  help="Steps after the first (default: corridor's world, tracking 4).")
    @click.option("--object", "object_name", default=None, help="Tracking: the object.")
    @click.option("--world", default=None)
    @one_line_errors
    def ros_export(scenario: str, out: str, ros: str, seed: int, n_steps: int | None,
                   object_name: str | None, world: str | None) -> None:
        """Write a corridor or tracking episode as a ROS bag."""
        from probrob.formats.ros_episodes import export_corridor_bag, export_tracking_bag

        if scenario == "corridor":
            path = export_corridor_bag(out, world=world or "corridor", seed=seed,
                                       n_steps=n_steps, ros=int(ros))
        else:
            path = export_tracking_bag(out, world=world or "tracking_table", seed=seed,
                                       n_steps=n_steps or 4, object_name=object_name,
                                       ros=int(ros))
        click.echo(f"wrote {path}")

    @formats_group.command("ros-run")
    @click.argument("scenario", type=click.Choice(["corridor", "tracking"]))
    @click.argument("bag", type=click.Path())
    @click.option("--world", default=None, help="The world of the public models.")
    @click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True)
    @click.option("--particles", type=click.IntRange(min=2), default=20, show_default=True)
    @click.option("--step-deg", type=float, default=15.0, show_default=True)
    @click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None)
    @one_line_errors
    def ros_run(scenario: str, bag: str, world: str | None, seed: int, particles: int,
                step_deg: float, json_path: str | None) -> None:
        """Run the corridor filters or the tracking RBPF on a ROS bag."""
        from probrob.formats.ros_run import run_bag

        _emit(run_bag(bag, scenario, world=world, seed=seed, n_particles=particles,
                      step_deg=step_deg), json_path)

    return formats_group
