"""A signal to ``probrob compare`` ends every process it started, with one line and no traceback.

Python's default SIGTERM and SIGHUP end the main process at once, which left joblib's loky
workers (about 230 MB each) and loky's resource tracker running for ever. Each test starts a
real comparison in a subprocess, waits until it is mid-way (its first run saved, its worker
processes started), records its process tree, signals the main pid only (not the group,
as a service manager or ``kill PID`` would) and then requires every recorded process to be
gone within 10 s.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[2]
#: Enough runs that the comparison is still going when it is signalled (about 0.4 s per run).
RUNS = 300
GONE_WITHIN_S = 10.0


def _start(out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    cmd = [sys.executable, "-m", "probrob", "compare", "corridor", "--fast", "--runs", str(RUNS),
           "--out", str(out), "--no-figures", *extra]
    # a session of its own, so that a failing test can still clean up the whole group; SIGINT
    # as a terminal gives it (a pytest-xdist worker ignores SIGINT, and an ignored SIGINT is
    # inherited and kept by Python: the comparison would rightly not react to it)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _tree(proc: psutil.Process) -> set[psutil.Process]:
    try:
        return set(proc.children(recursive=True))
    except psutil.NoSuchProcess:
        return set()


def _mid_way(popen: subprocess.Popen, out: Path, n_workers: int, timeout_s: float = 90.0) -> set:
    """Wait until a run is saved and ``n_workers`` descendants exist; every descendant seen."""
    main = psutil.Process(popen.pid)
    seen: set[psutil.Process] = set()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert popen.poll() is None, popen.communicate()
        seen |= _tree(main)
        alive = [p for p in seen if p.is_running()]
        if len(alive) >= n_workers and any((out / "runs").glob("run-*.json")):
            time.sleep(0.5)                      # let the workers be busy with their next runs
            return seen | _tree(main)
        time.sleep(0.1)
    raise AssertionError(f"the comparison was not mid-way after {timeout_s} s")


def _still_alive(procs: set[psutil.Process]) -> list[str]:
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(f"{p.pid} {' '.join(p.cmdline())[:120]}")
        except psutil.NoSuchProcess:
            pass
    return out


def _signal_and_check(popen: subprocess.Popen, seen: set, signum: int) -> tuple[float, str]:
    start = time.monotonic()
    os.kill(popen.pid, signum)
    try:
        _, err = popen.communicate(timeout=GONE_WITHIN_S)
        deadline = start + GONE_WITHIN_S
        while _still_alive(seen) and time.monotonic() < deadline:
            time.sleep(0.05)
        elapsed = time.monotonic() - start
        left = _still_alive(seen)
        assert not left, f"still running {GONE_WITHIN_S} s after {signal.Signals(signum).name}: {left}"
    finally:
        if popen.poll() is None or _still_alive(seen):
            os.killpg(popen.pid, signal.SIGKILL)
            for p in _still_alive(seen):
                psutil.Process(int(p.split()[0])).kill()
            popen.wait()
    assert popen.returncode == 128 + signum, (popen.returncode, err)
    # pybullet's C library prints its build time on import, in every worker (not ours to silence)
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert lines == [f"probrob: error: interrupted by {signal.Signals(signum).name}"], err
    return elapsed, err


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP],
                         ids=["SIGTERM", "SIGINT", "SIGHUP"])
def test_a_signal_ends_every_process_the_comparison_started(tmp_path, signum, jobs):
    popen = _start(tmp_path / "report", "--jobs", str(jobs))
    # jobs=2: two loky workers (and loky's resource tracker); jobs=1: no child at all
    seen = _mid_way(popen, tmp_path / "report", n_workers=2 if jobs == 2 else 0)
    if jobs == 2:
        assert len(seen) >= 2
    _signal_and_check(popen, seen, signum)
    saved = list((tmp_path / "report" / "runs").glob("run-*.json"))
    assert 0 < len(saved) < RUNS                       # stopped mid-way, what finished is kept
    assert not list((tmp_path / "report" / "runs").glob(".*"))   # no half-written run file
    assert not (tmp_path / "report" / "results.json").exists()


def test_a_signal_ends_a_comparison_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        popen = _start(tmp_path / "report", "--dask-scheduler", cluster.scheduler_address)
        seen = _mid_way(popen, tmp_path / "report", n_workers=0)
        _signal_and_check(popen, seen, signal.SIGTERM)
        # the cluster is the user's: it is still there and still runs work
        with distributed.Client(cluster.scheduler_address, timeout="20s") as client:
            assert client.submit(sum, [1, 2]).result(timeout=20) == 3


# -- the mechanism, in this process ----------------------------------------------------------
def test_inside_the_block_a_signal_raises_once_and_the_handlers_come_back():
    from probrob.experiments.interrupts import Interrupted, signals_interrupt

    before = signal.signal(signal.SIGTERM, signal.SIG_DFL)     # a test runner may have its own
    try:
        with pytest.raises(Interrupted) as caught:
            with signals_interrupt():
                try:
                    os.kill(os.getpid(), signal.SIGTERM)
                    time.sleep(5)                              # the handler raises first
                finally:
                    os.kill(os.getpid(), signal.SIGTERM)       # during the clean-up: ignored
                    time.sleep(0.05)
        assert caught.value.signum == signal.SIGTERM and str(caught.value) == "interrupted by SIGTERM"
        assert isinstance(caught.value, KeyboardInterrupt)     # `except Exception` does not swallow it
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_handler_of_the_program_is_left_alone():
    from probrob.experiments.interrupts import signals_interrupt

    got = []

    def mine(signum, frame):
        got.append(signum)

    previous = signal.signal(signal.SIGHUP, mine)
    try:
        with signals_interrupt():
            assert signal.getsignal(signal.SIGHUP) is mine
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.05)
        assert got == [signal.SIGHUP]
    finally:
        signal.signal(signal.SIGHUP, previous)
