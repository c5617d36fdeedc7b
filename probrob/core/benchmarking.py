"""What a benchmark returns, and interleaved timing: shared by ``probrob bench`` and by the
capability packages' own ``bench`` modules (which may not import the CLI layer).

Standard library only; speed targets are checked by ``probrob bench`` as ratios measured in
one run, never by timed assertions in tests.
"""

from __future__ import annotations

import statistics
import time
import timeit
from dataclasses import dataclass, field
from typing import Callable


@dataclass(frozen=True)
class BenchmarkResult:
    """One measured hot path and its baseline.

    Attributes
    ----------
    value : float
        Time (or other cost) of probrob's implementation, in ``unit``.
    unit : str
        Unit of ``value`` and ``baseline_value`` (``"ms"`` per call for timings).
    baseline : str
        What the baseline is (``"per-element Python loop"``, ``"filterpy.monte_carlo"``).
    baseline_value : float
        The baseline's cost, in ``unit``, measured in the same run.
    description : str
        What is measured, with the problem size.
    """

    value: float
    unit: str
    baseline: str
    baseline_value: float
    description: str = ""

    @property
    def ratio(self) -> float:
        """``baseline_value / value``: how many times faster than the baseline (> 1 is faster)."""
        return float(self.baseline_value / self.value) if self.value > 0 else float("inf")

    def as_dict(self) -> dict:
        return {"value": self.value, "unit": self.unit, "baseline": self.baseline,
                "baseline_value": self.baseline_value, "ratio": self.ratio,
                "description": self.description}


def time_call(fn: Callable[[], object], *, quick: bool = False, repeat: int = 5) -> float:
    """Best time of one call of ``fn`` in milliseconds (``timeit``, best of ``repeat``).

    The number of calls per repetition is chosen by ``Timer.autorange`` (about 0.2 s per
    repetition); ``quick`` uses one call and three repetitions.
    """
    timer = timeit.Timer(fn)
    if quick:
        number, repeat = 1, 3
    else:
        number, _ = timer.autorange()
    return 1e3 * min(timer.repeat(repeat=repeat, number=number)) / number


def time_pair(fn: Callable[[], object], baseline: Callable[[], object], *, quick: bool = False,
              repeat: int = 7, settle: float = 0.0) -> tuple[float, float]:
    """Best times (ms per call) of ``fn`` and ``baseline``, measured interleaved.

    The repetitions alternate between the two (A B A B ...), so that a burst of load on a
    shared machine hits both rather than one; each side keeps its best repetition.
    ``settle`` seconds of sleep (untimed) before every batch keep one side's after-effects
    off the other: OpenBLAS's worker threads spin for a while after a multi-threaded call
    (measured: the filter step right after a two-thread matmul took 108-112 ms and 200 ms
    of CPU, after 0.2 s of sleep 67-86 ms and 105-118 ms).
    """
    timers = [timeit.Timer(fn), timeit.Timer(baseline)]
    if quick:
        numbers, repeat = [1, 1], 3
    else:
        numbers = [t.autorange()[0] for t in timers]
    best = [float("inf"), float("inf")]
    for _ in range(repeat):
        for i, (timer, number) in enumerate(zip(timers, numbers)):
            if settle > 0:
                time.sleep(settle)
            best[i] = min(best[i], timer.timeit(number) / number)
    return 1e3 * best[0], 1e3 * best[1]


@dataclass(frozen=True)
class NamedBenchResult:
    """One benchmark of a capability's ``bench`` module, before ``probrob bench`` formats it.

    ``value`` (median, ``unit``) against ``baseline`` measured alongside (NaN where there is
    only a target, named in ``baseline_name``); ``ratio`` is ``baseline / value`` for times.
    """

    name: str
    value: float
    unit: str
    baseline: float
    baseline_name: str
    ratio: float
    info: dict = field(default_factory=dict)


def median_seconds(fn: Callable[[], object], repeat: int, warmup: int = 2) -> float:
    """Median wall time of one call of ``fn`` over ``repeat`` calls, after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(statistics.median(times))


def interleaved_medians(fn: Callable[[], object], baseline: Callable[[], object], repeat: int,
                        warmup: int = 2) -> dict[str, float]:
    """Medians (seconds) of ``fn`` and ``baseline`` called alternately (A B A B ...), so that
    a burst of load on a shared machine hits both: wall time (``perf_counter``) and CPU time
    of the process (``process_time``, far less disturbed by other jobs for single-threaded
    code). Keys ``wall``, ``cpu``, ``baseline_wall``, ``baseline_cpu``."""
    samples: dict[str, list[float]] = {"wall": [], "cpu": [], "baseline_wall": [],
                                       "baseline_cpu": []}
    for k in range(warmup + repeat):
        for f, tag in ((fn, ""), (baseline, "baseline_")):
            t0, c0 = time.perf_counter(), time.process_time()
            f()
            if k >= warmup:
                samples[tag + "wall"].append(time.perf_counter() - t0)
                samples[tag + "cpu"].append(time.process_time() - c0)
    return {key: float(statistics.median(v)) for key, v in samples.items()}
