"""The ``probrob record`` command, and ``probrob compare --episodes`` (registered by
:mod:`probrob.cli`, which also turns their errors into one line). Importing this module
imports click only."""

from __future__ import annotations

import sys
from typing import Any

import click

#: compare's options that a recording fixes (they come from its recording.json).
FIXED_BY_RECORDING = ("runs", "seed", "world", "option_texts", "profile", "fast", "dask_scheduler")


def _interactive() -> bool:
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


@click.command("record", short_help="Write a scenario's episodes to files (for compare --episodes).")
@click.argument("scenario")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="A new (or empty) folder for the recording.")
@click.option("--runs", "-n", type=click.IntRange(min=1), default=None,
              help="Number of episodes (default: the scenario's).")
@click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True,
              help="Root seed (compare at the same seed scores the same episodes).")
@click.option("--estimators", "-e", multiple=True,
              help="Whose public models to record, comma-separated or repeated "
                   "(default: the scenario's default estimators).")
@click.option("--world", default=None, help="One world file (or packaged world name).")
@click.option("--option", "-o", "option_texts", multiple=True, metavar="KEY=VALUE",
              help="A scenario option, as for compare.")
@click.option("--profile", default=None, metavar="NAME", help="The size of the run (default: full).")
@click.option("--fast", is_flag=True, help="The same as --profile fast.")
@click.option("--jobs", "-j", type=int, default=1, show_default=True,
              help="Parallel runs with joblib (-1: all cores).")
@click.option("--overwrite", is_flag=True, help="Replace a recording already in --out.")
def record_cmd(scenario: str, out_dir: str, runs: int | None, seed: int, estimators: tuple[str, ...],
               world: str | None, option_texts: tuple[str, ...], profile: str | None, fast: bool,
               jobs: int, overwrite: bool) -> None:
    """Record SCENARIO's episodes -- observations (images and depth included), controls, the
    public models its estimators are made from, and the ground truth apart -- into --out
    (JSON, .npz and PNG; see docs/your_own_data.md)."""
    from probrob.experiments.options import check_world, parse_option_texts
    from probrob.experiments.registry import get_scenario
    from probrob.recordings import record

    spec = get_scenario(scenario)
    check_world(spec.name, spec.options, world)
    names = [n.strip() for v in estimators for n in v.split(",") if n.strip()] or None
    m = record(spec, out_dir, runs=runs, seed=seed, estimators=names, world=world,
               options=spec.resolve_options(parse_option_texts(option_texts)), profile=profile,
               fast=fast, jobs=jobs, progress=_interactive(), overwrite=overwrite)
    click.echo(f"recorded {m['runs']} episodes of {m['scenario']} (seed {m['seed']}, profile "
               f"{m['profile']}; models of {', '.join(m['estimators'])}) in {out_dir}/; "
               f"score them with: probrob compare {m['scenario']} --episodes {out_dir}")


def compare_episodes(spec: Any, names: list[str] | None, episodes: str, jobs: int,
                     ctx: click.Context) -> dict:
    """``probrob compare SCENARIO --episodes DIR``: the document of the recorded runs.

    Raises
    ------
    ValueError
        If the command line also sets what the recording fixes (``--runs``, ``--seed``, ...).
    """
    from probrob.recordings import compare_recorded

    given = [f"--{p.replace('_texts', '').replace('_', '-')}" for p in FIXED_BY_RECORDING
             if ctx.get_parameter_source(p) not in (None, click.core.ParameterSource.DEFAULT)]
    if given:
        raise ValueError(f"episodes: the recording fixes {', '.join(given)} (its recording.json); "
                         "drop them, or record again with them")
    return compare_recorded(spec, episodes, names, jobs=jobs, progress=_interactive())
