"""A pytest session in a child process with a wall-clock limit.

``probrob exercise check`` grades a student's file with it, and a class grader can run the
same function over every student's folder: a solution that never returns (``while True:``,
a wait on input that never comes) costs ``timeout_s`` seconds and a clear message, not a
hung session. The child runs in a session of its own, so at the limit its whole process
group is killed (pytest and anything it started), and so is it when the caller is
interrupted.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence, TextIO

__all__ = ["DEFAULT_TIMEOUT_S", "PytestRun", "check_timeout", "run_pytest"]

#: The default limit of one exercise check, seconds (every built-in exercise's tests take a
#: few seconds on the reference kernel).
DEFAULT_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class PytestRun:
    """The outcome of :func:`run_pytest`.

    Attributes
    ----------
    exit_code : int
        pytest's exit status (``pytest.ExitCode``); -9 (killed) when ``timed_out``.
    timed_out : bool
        The session ran past the limit and was killed.
    elapsed_s : float
        Wall-clock seconds from start to end (or kill).
    output : str
        The session's standard output and error, interleaved (its first ``output_limit``
        characters, when a limit was given).
    output_bytes : int
        How much the session wrote (characters for :func:`run_pytest`, bytes for a fork
        server's run), kept or not.
    cpu_s : float
        CPU seconds (user and system) of the child, where known (a fork server's run), else NaN.
    """

    exit_code: int
    timed_out: bool
    elapsed_s: float
    output: str = ""
    output_bytes: int = 0
    cpu_s: float = math.nan


def check_timeout(timeout_s: float | None, name: str = "timeout_s") -> float | None:
    """``timeout_s`` as a float (None: no limit), else ``ValueError`` naming ``name``."""
    if timeout_s is None:
        return None
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) \
            or not (math.isfinite(timeout_s) and timeout_s > 0):
        raise ValueError(f"{name}: expected a positive number of seconds, got {timeout_s!r}")
    return float(timeout_s)


def _kill_group(proc: subprocess.Popen) -> None:
    """Kill the child's process group (its own session: pytest and what it started)."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(proc.pid, signal.SIGKILL)
        else:                                                  # pragma: no cover - Windows
            proc.kill()
    except ProcessLookupError:
        pass


def _child_env(env: Mapping[str, str] | None) -> dict[str, str]:
    """The caller's environment with this probrob first on the path, so the child imports
    the same package (also when the caller found it through ``sys.path``)."""
    out = dict(os.environ if env is None else env)
    here = str(Path(__file__).resolve().parents[2])
    out["PYTHONPATH"] = os.pathsep.join(p for p in (here, out.get("PYTHONPATH")) if p)
    return out


def run_pytest(args: Sequence[str], *, timeout_s: float | None = DEFAULT_TIMEOUT_S,
               echo: TextIO | None = None, cwd: str | os.PathLike | None = None,
               env: Mapping[str, str] | None = None,
               output_limit: int | None = None) -> PytestRun:
    """``python -m pytest args`` in a child process, killed with its process group at the limit.

    Parameters
    ----------
    args : sequence of str
        pytest's command-line arguments.
    timeout_s : float or None, default DEFAULT_TIMEOUT_S
        Wall-clock limit in seconds; None for none.
    echo : text stream, optional
        Where the session's report is copied line by line as it comes (``sys.stdout`` for
        a terminal or a notebook); it is in :attr:`PytestRun.output` either way.
    cwd, env : optional
        Working directory and environment of the child (default: this process's).
    output_limit : int, optional
        Characters of the report kept (and echoed); the rest is read, counted and dropped,
        so a session that prints without end cannot fill the caller's memory.

    Returns
    -------
    PytestRun

    Raises
    ------
    ValueError
        If ``timeout_s`` is not a positive number or None.
    """
    limit = check_timeout(timeout_s)
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "pytest", *map(str, args)], cwd=cwd,
                            env=_child_env(env), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    room = [math.inf if output_limit is None else int(output_limit)]
    written = [0]

    def pump() -> None:                                        # the report, as it comes
        while chunk := proc.stdout.read(1 << 14) if output_limit is not None else proc.stdout.readline():
            written[0] += len(chunk)
            if room[0] <= 0:
                continue
            kept = chunk if len(chunk) <= room[0] else chunk[:int(room[0])]
            room[0] -= len(kept)
            lines.append(kept)
            if echo is not None:
                echo.write(kept)
                echo.flush()

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        proc.wait(timeout=limit)
        timed_out = False
    except subprocess.TimeoutExpired:
        _kill_group(proc)
        proc.wait()
        timed_out = True
    except BaseException:                                      # Ctrl-C, SIGTERM as an error
        _kill_group(proc)
        proc.wait()
        raise
    reader.join(timeout=5.0)                                   # the pipe closes with the group
    if timed_out and echo is not None and lines and not lines[-1].endswith("\n"):
        echo.write("\n")                                      # end the report's last line
    return PytestRun(proc.returncode, timed_out, time.monotonic() - start, "".join(lines),
                     written[0])
