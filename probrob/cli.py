"""The ``probrob`` command: list, compare, report, bench, exercise.

Errors a user can cause (an unknown scenario or estimator, a missing or malformed world
file, a bad option value) end as one line on stderr, ``probrob: error: ...``, and exit
status 1, without a traceback. Importing this module imports neither pybullet nor
matplotlib; the subcommands import what they need.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any, Callable

import click

from probrob.core.errors import ProbrobError

EXIT_ERROR = 1


def _fail(message: str) -> None:
    line = " ".join(str(message).split()) or "unexpected error"
    click.echo(f"probrob: error: {line}", err=True)
    raise SystemExit(EXIT_ERROR)


def _one_line_errors(fn: Callable) -> Callable:
    """Turn the errors a user can cause into one line on stderr and exit status 1."""
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (ValueError, ProbrobError, ImportError, OSError, TimeoutError) as exc:
            _fail(str(exc) or type(exc).__name__)
    return wrapper


def _interruptible(fn: Callable) -> Callable:
    """SIGINT, SIGTERM and SIGHUP end the command with one line and status 128 + the signal.

    Inside, they raise :class:`~probrob.experiments.interrupts.Interrupted`, so the runs'
    executor stops its worker processes before the process exits.
    """
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        import signal

        from probrob.experiments.interrupts import signal_name, signals_interrupt

        try:
            with signals_interrupt():
                return fn(*args, **kwargs)
        except KeyboardInterrupt as exc:
            signum = getattr(exc, "signum", signal.SIGINT)
            click.echo(f"probrob: error: interrupted by {signal_name(signum)}", err=True)
            raise SystemExit(128 + signum) from None
    return wrapper


def _interactive() -> bool:
    """Progress bars only on a terminal (not in logs, pipes or CliRunner)."""
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def _split_names(values: tuple[str, ...]) -> list[str] | None:
    names = [n.strip() for v in values for n in v.split(",") if n.strip()]
    return names or None


def _check_world(world: str | None) -> None:
    """A world given as a file path (not a packaged name) must exist before workers start."""
    if world is None:
        return
    p = Path(world)
    looks_like_path = p.suffix or len(p.parts) > 1
    if looks_like_path and not p.is_file():
        raise FileNotFoundError(f"world: no such world file {world}")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="probrob", prog_name="probrob")
def main() -> None:
    """probrob: classical probabilistic robotics, estimators side by side."""


def _by_origin(names: dict[str, str], mark: Callable[[str], str] = str) -> str:
    """``a, b (built in); c (dist 1.0)``: names grouped by origin, in their order."""
    groups: dict[str, list[str]] = {}
    for name, where in names.items():
        groups.setdefault(where, []).append(mark(name))
    return "; ".join(f"{', '.join(group)} ({where})" for where, group in groups.items())


def _config_lines(spec: Any) -> list[str]:
    """``options: ...`` (one line per option) and ``profiles: ...`` of a scenario, for ``list``."""
    from probrob.experiments.options import DEFAULT_PROFILE, describe_fields

    fields = describe_fields(spec.options)
    lines = [f"options (-o KEY=VALUE): {'none' if not fields else ''}".rstrip()]
    lines += [f"  {name} = {_text(default)}   {tp}: {help_}" for name, tp, default, help_ in fields]
    shown = []
    for name, profile in spec.profiles.items():
        values = ", ".join(f"{k}={_text(v)}" for k, _, v, _ in describe_fields(type(profile), profile))
        mark = "*" if name == DEFAULT_PROFILE else ""
        shown.append(f"{name}{mark} ({values})" if values else f"{name}{mark}")
    lines.append(f"profiles (--profile NAME; --fast = fast): {'; '.join(shown)}   (* = default)")
    return lines


def _text(value: Any) -> str:
    """An option's value as it is written on the command line (``duck,mug``, ``true``)."""
    if isinstance(value, tuple):
        return ",".join(_text(v) for v in value) or "(empty)"
    if isinstance(value, bool):
        return str(value).lower()
    return str(getattr(value, "value", value))


def _echo_plugin_errors(errors: list) -> None:
    for err in errors:
        click.echo(f"probrob: error: {' '.join(str(err).split())}", err=True)


@main.command("list", short_help="List scenarios, estimators, worlds and benchmarks.")
@_one_line_errors
def list_cmd() -> None:
    """List the scenarios, their estimators, plug-in worlds and the benchmark capabilities.

    Each entry says where it comes from: built in, or the plug-in distribution and its
    version. A broken plug-in is one error line on stderr; everything else is listed.
    """
    from probrob.core import plugins
    from probrob.experiments.registry import estimator_origins, list_scenarios, plugin_errors, scenario_origin

    for spec in list_scenarios():
        click.echo(f"{spec.name}: {spec.description}")
        ests = _by_origin(estimator_origins(spec.name),
                          lambda n: f"{n}*" if n in spec.default_estimators else n)
        click.echo(f"  estimators: {ests}   (* = default)")
        click.echo(f"  world: {spec.default_world}   default runs: {spec.default_runs}   "
                   f"from: {scenario_origin(spec.name)}")
        for line in _config_lines(spec):
            click.echo(f"  {line}")
    errors = plugin_errors()
    if plugins.entry_points(plugins.WORLD_GROUP):   # probrob.sim imports pybullet: only if needed
        from probrob.sim.paths import list_worlds, world_plugin_errors

        worlds = {n: o for n, o in list_worlds().items() if o != plugins.BUILTIN}
        if worlds:
            click.echo(f"plug-in worlds: {_by_origin(worlds)}   (--world NAME)")
        errors += world_plugin_errors()
    from probrob.bench import BENCHMARK_MODULES

    click.echo(f"benchmarks: {', '.join(BENCHMARK_MODULES)}   (probrob bench CAPABILITY)")
    _echo_plugin_errors(errors)


@main.command("compare", short_help="Run estimators side by side on a scenario.")
@click.argument("scenario")
@click.option("--estimators", "-e", multiple=True,
              help="Estimators to run, comma-separated or repeated (default: the scenario's): "
                   "names from `probrob list`, or your own factory as module:factory, "
                   "path/to/file.py:factory or NAME=module:factory.")
@click.option("--runs", "-n", type=click.IntRange(min=1), default=None,
              help="Number of episodes (default: the scenario's).")
@click.option("--seed", "-s", type=click.IntRange(min=0), default=0, show_default=True,
              help="Root seed of the comparison.")
@click.option("--jobs", "-j", type=int, default=1, show_default=True,
              help="Parallel runs with joblib (-1: all cores).")
@click.option("--dask-scheduler", metavar="ADDRESS", default=None,
              help="Send the runs to this Dask scheduler (tcp://host:8786).")
@click.option("--json", "json_path", type=click.Path(), default=None, metavar="FILE",   # checked first
              help="Also write the results document to this file.")
@click.option("--out", "out_dir", type=click.Path(), default=None, metavar="DIR",       # checked first
              help="Report folder (default: results/SCENARIO).")
@click.option("--world", default=None, help="One world file (or packaged world name).")
@click.option("--option", "-o", "option_texts", multiple=True, metavar="KEY=VALUE",
              help="A scenario option (repeatable; `probrob list` shows each scenario's), "
                   "converted by its type: text, number, true/false, a choice, or a "
                   "comma-separated list (-o objects=duck,mug).")
@click.option("--profile", default=None, metavar="NAME",
              help="The size of the run, one of the scenario's profiles (default: full).")
@click.option("--fast", is_flag=True, help="The same as --profile fast (a quick look, CI).")
@click.option("--no-figures", is_flag=True, help="Write results.json and table.md only.")
@click.option("--episodes", type=click.Path(file_okay=False), default=None, metavar="DIR",
              help="Score the estimators on the episodes recorded in DIR (probrob record), "
                   "without the simulator.")
@click.option("--resume", is_flag=True,
              help="Continue the comparison saved in --out DIR (DIR/runs): run only the runs "
                   "it had not finished.")
@_one_line_errors
@_interruptible
def compare_cmd(scenario: str, estimators: tuple[str, ...], runs: int | None, seed: int, jobs: int,
                dask_scheduler: str | None, json_path: str | None, out_dir: str | None,
                world: str | None, option_texts: tuple[str, ...], profile: str | None, fast: bool,
                no_figures: bool, episodes: str | None, resume: bool) -> None:
    """Run estimators side by side on SCENARIO; write the report and print the table.

    Each run is saved into the report folder (DIR/runs) as it finishes; after an
    interruption, the same command with --resume runs only the missing ones.
    """
    from probrob.experiments import compare, summary_line, write_json
    from probrob.experiments.options import check_world, parse_option_texts, profile_name
    from probrob.experiments.outputs import check_output_dir, check_output_file, write_text_atomic
    from probrob.experiments.registry import get_scenario
    from probrob.experiments.tables import results_table

    if resume and (out_dir is None or episodes is not None):
        raise ValueError("--resume: needs --out DIR, the report folder of the comparison to resume "
                         "(and no --episodes: a replay saves no runs)")
    out = check_output_dir(Path(out_dir) if out_dir is not None else Path("results") / scenario, "--out")
    if json_path is not None:
        check_output_file(json_path, "--json")
    spec = get_scenario(scenario)
    names = _split_names(estimators)
    spec.resolve_estimators(names)   # unknown names and bad references fail before any work
    options = spec.resolve_options(parse_option_texts(option_texts))
    spec.resolve_profile(profile_name(profile, fast))
    check_world(spec.name, spec.options, world)
    _check_world(world)
    if episodes is not None:
        from probrob.recordings.command import compare_episodes

        doc = compare_episodes(spec, names, episodes, jobs, click.get_current_context())
    else:
        doc = compare(spec, names, runs=runs, seed=seed, jobs=jobs, dask_scheduler=dask_scheduler,
                      world=world, options=options, profile=profile, fast=fast,
                      progress=_interactive(), runs_dir=out / "runs", resume=resume)
    from probrob.report import add_report

    add_report(doc, out, html=not no_figures)   # report.html; the document gains the world's scene
    if no_figures:
        write_json(doc, out / "results.json")
        write_text_atomic(out / "table.md", f"{summary_line(doc)}\n\n{results_table(doc)}")
    else:
        from probrob.viz import write_report

        write_report(doc, out)
    if json_path is not None:
        write_json(doc, json_path)
    click.echo(summary_line(doc))
    click.echo("")
    click.echo(results_table(doc), nl=False)
    click.echo(f"\nreport written to {out}/")


def _register_record() -> None:
    from probrob.recordings.command import record_cmd

    record_cmd.callback = _one_line_errors(record_cmd.callback)
    main.add_command(record_cmd)


_register_record()


@main.command("bench", short_help="Time hot paths against same-run baselines.")
@click.argument("capability", required=False)
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Write the benchmark document to this file.")
@click.option("--quick", is_flag=True, help="Small sizes, few repetitions (for tests).")
@_one_line_errors
def bench_cmd(capability: str | None, json_path: str | None, quick: bool) -> None:
    """Time probrob's hot paths against baselines measured in the same run."""
    from probrob.bench import bench_table, run_benchmarks
    from probrob.experiments import write_json

    doc = run_benchmarks(capability, quick=quick, progress=_interactive())
    m = doc["machine"]
    click.echo(f"{m['processor']}, {m['cpus_usable']} CPUs, python {m['python']}"
               f"{' (quick)' if quick else ''}; ratio = baseline / probrob (> 1: probrob faster)")
    click.echo(bench_table(doc), nl=False)
    if json_path is not None:
        write_json(doc, json_path)
        click.echo(f"wrote {json_path}")


@main.group("exercise")
def exercise_group() -> None:
    """Student exercises: list, start, check; for instructors: grade, new, gradescope-bundle."""


@exercise_group.command("list")
@_one_line_errors
def exercise_list() -> None:
    """List the exercises and where each comes from (built in, or a plug-in's distribution).

    A broken exercise (malformed exercise.toml, a plug-in that fails) is one error line on
    stderr; the others are listed.
    """
    from probrob.exercises import exercise_errors, list_exercises

    for ex in list_exercises():
        click.echo(f"{ex.id}: {ex.title}   ({ex.origin})")
    _echo_plugin_errors(list(exercise_errors()))


@exercise_group.command("start")
@click.argument("exercise_id", metavar="ID")
@click.argument("dest_dir", metavar="DIR", type=click.Path(file_okay=False))
@_one_line_errors
def exercise_start(exercise_id: str, dest_dir: str) -> None:
    """Copy exercise ID's stub into DIR."""
    from probrob.exercises import start_exercise

    target = start_exercise(exercise_id, dest_dir)
    click.echo(f"wrote {target}; edit it, then run: probrob exercise check {exercise_id} {dest_dir}")


@exercise_group.command("check", context_settings={"ignore_unknown_options": True})
@click.option("--timeout", "timeout_s", type=float, default=60.0, show_default=True,
              help="Stop the tests after this many seconds (an endless loop in the solution).")
@click.argument("exercise_id", metavar="ID")
@click.argument("student_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.argument("pytest_args", nargs=-1, type=click.UNPROCESSED)
@_one_line_errors
def exercise_check(timeout_s: float, exercise_id: str, student_dir: str,
                   pytest_args: tuple[str, ...]) -> None:
    """Grade the student's file in DIR with exercise ID's tests (exit status of pytest).

    Arguments after DIR go to pytest, e.g. ``probrob exercise check ID DIR -- -x -q``.
    """
    from probrob.exercises import check_exercise
    from probrob.exercises.runner import check_timeout

    check_timeout(timeout_s, "--timeout")
    code = int(check_exercise(exercise_id, student_dir, pytest_args=pytest_args,
                              timeout_s=timeout_s))
    if code:
        sys.exit(code)


from probrob.formats.commands import register as _register_formats  # noqa: E402

_register_formats(main, _one_line_errors)

from probrob.exercises.grading.cli import add_commands as _add_grading_commands  # noqa: E402

_add_grading_commands(exercise_group, _one_line_errors)   # grade, new, gradescope-bundle

from probrob.report.command import register as _register_report  # noqa: E402

_register_report(main, _one_line_errors)


if __name__ == "__main__":  # pragma: no cover
    main()
