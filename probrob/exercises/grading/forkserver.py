"""Warm pytest runs: a server process imports pytest, numpy and the exercises once, then forks.

Starting Python, pytest, numpy and scipy costs about a second, several times what most
exercises' tests take. A class grader pays it once per worker instead: :class:`ForkServer`
starts ``python -m probrob.exercises.grading.forkserver``, which imports what the
exercises' tests and references import and then, for every request, forks a child that

* starts a session of its own (``os.setsid``: its process group is killed at the limit, with
  everything it started) and dies with the server (``PR_SET_PDEATHSIG`` on Linux);
* writes its standard output and error to a pipe the server reads, keeping the first
  ``output_limit`` bytes and counting the rest (a student's print loop cannot fill memory);
* runs ``pytest.main(args)`` in the request's working directory and environment.

The server enforces the wall-clock limit and answers with the child's exit status (negative:
the signal that ended it, e.g. -11 for a segmentation fault) and its CPU time. The result is a
:class:`~probrob.exercises.runner.PytestRun`, the same as the cold
:func:`~probrob.exercises.runner.run_pytest` gives.
"""

from __future__ import annotations

import atexit
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
from typing import Any, Mapping, Sequence

from probrob.exercises.runner import PytestRun, _child_env, check_timeout

__all__ = ["ForkServer", "OUTPUT_LIMIT", "server_for_thread"]

#: Bytes of a run's output kept (the rest is counted, not stored).
OUTPUT_LIMIT = 64 * 1024


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _die_with_parent() -> None:
    """Linux: SIGKILL this process when its parent (the server) ends."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)                      # PR_SET_PDEATHSIG
    except (OSError, AttributeError):                      # pragma: no cover - not Linux
        pass


def _child(request: dict, write_fd: int) -> None:
    """In the forked child: become a session, redirect output, run pytest, exit."""
    code = 70
    try:
        os.setsid()
        _die_with_parent()
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(write_fd, 1)
        os.dup2(write_fd, 2)
        os.environ.update(request.get("env") or {})
        os.chdir(request["cwd"])
        import pytest

        code = int(pytest.main(list(request["args"])))
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException as exc:                           # report, never return to the loop
        os.write(2, f"probrob forkserver: {type(exc).__name__}: {exc}\n".encode())
    finally:
        os._exit(code)


def _serve_one(request: dict) -> dict:
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:                                           # pragma: no cover - in the child
        os.close(read_fd)
        _child(request, write_fd)
    os.close(write_fd)
    limit = request.get("timeout_s")
    deadline = None if limit is None else start + float(limit)
    keep = int(request.get("output_limit", OUTPUT_LIMIT))
    kept, total, status, timed_out, eof = bytearray(), 0, None, False, False
    while status is None:
        wait = 0.05 if deadline is None else max(0.0, min(0.05, deadline - time.monotonic()))
        if not eof and select.select([read_fd], [], [], wait)[0]:
            data = os.read(read_fd, 1 << 16)
            eof = not data
            total += len(data)
            if len(kept) < keep:
                kept += data[:keep - len(kept)]
        elif eof:
            time.sleep(wait)
        done, raw, usage = os.wait4(pid, os.WNOHANG)
        if done:
            status = os.waitstatus_to_exitcode(raw)
        elif deadline is not None and time.monotonic() >= deadline:
            _kill_group(pid)
            _, raw, usage = os.wait4(pid, 0)
            status = os.waitstatus_to_exitcode(raw)
            timed_out = True
    _kill_group(pid)                                       # what the tests left running
    while not eof and select.select([read_fd], [], [], 0)[0]:
        data = os.read(read_fd, 1 << 16)
        eof = not data
        total += len(data)
        if len(kept) < keep:
            kept += data[:keep - len(kept)]
    os.close(read_fd)
    return {"exit_code": status, "timed_out": timed_out, "elapsed_s": time.monotonic() - start,
            "output": kept.decode("utf-8", "replace"), "output_bytes": total,
            "cpu_s": usage.ru_utime + usage.ru_stime}


def serve(preload: Sequence[str]) -> None:
    """The server's loop: one JSON request per line on stdin, one JSON answer per line."""
    for name in preload:
        try:
            importlib.import_module(name)
        except Exception:                                  # a module a test file names; the
            pass                                           # test run will report it
    import gc

    from probrob.exercises.catalog import catalog

    catalog()
    gc.freeze()               # what is loaded now is never collected: cheap gc in the children
    out = sys.stdout
    sys.stdout = sys.stderr                                # stray prints never reach the channel
    for line in sys.stdin:
        answer = _serve_one(json.loads(line))
        out.write(json.dumps(answer) + "\n")
        out.flush()


class ForkServer:
    """A running server (see the module docstring); ``run`` is one pytest session."""

    def __init__(self, preload: Sequence[str] = ()) -> None:
        env = _child_env(None)
        env.setdefault("OPENBLAS_NUM_THREADS", "1")        # the workers are the parallelism
        env.setdefault("OMP_NUM_THREADS", "1")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "probrob.exercises.grading.forkserver", *preload],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            env=env, text=True)
        self.preload = tuple(preload)

    def run(self, args: Sequence[str], *, cwd: str | os.PathLike, env: Mapping[str, str] | None = None,
            timeout_s: float | None = None, output_limit: int = OUTPUT_LIMIT) -> PytestRun:
        """One pytest session in a forked child (``output`` holds its first ``output_limit`` bytes).

        Raises
        ------
        ValueError
            If ``timeout_s`` is not a positive number or None.
        RuntimeError
            If the server has died.
        """
        check_timeout(timeout_s)
        request = {"args": [str(a) for a in args], "cwd": str(cwd), "env": dict(env or {}),
                   "timeout_s": timeout_s, "output_limit": int(output_limit)}
        try:
            self._proc.stdin.write(json.dumps(request) + "\n")
            self._proc.stdin.flush()
            line = self._proc.stdout.readline()
        except (BrokenPipeError, OSError):
            line = ""
        if not line:
            raise RuntimeError("the grading fork server ended unexpectedly")
        answer: dict[str, Any] = json.loads(line)
        return PytestRun(int(answer["exit_code"]), bool(answer["timed_out"]),
                         float(answer["elapsed_s"]), answer["output"], int(answer["output_bytes"]),
                         float(answer["cpu_s"]))

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.stdin.close()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()


_LOCAL = threading.local()
_ALL: list[ForkServer] = []
_ALL_LOCK = threading.Lock()


def server_for_thread(preload: Sequence[str]) -> ForkServer:
    """This thread's server (started on first use, restarted if it died)."""
    server = getattr(_LOCAL, "server", None)
    if server is None or not server.alive or server.preload != tuple(preload):
        if server is not None:
            server.close()
        server = ForkServer(preload)
        _LOCAL.server = server
        with _ALL_LOCK:
            _ALL.append(server)
    return server


def close_all() -> None:
    """Stop every server this process started (also at exit: a Dask worker's threads)."""
    with _ALL_LOCK:
        servers, _ALL[:] = list(_ALL), []
    for server in servers:
        server.close()


atexit.register(close_all)


if __name__ == "__main__":                                 # pragma: no cover - the server
    serve(sys.argv[1:])
