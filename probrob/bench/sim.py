"""``probrob bench sim``: soak runs of the simulator, resident memory early and at the end.

Not timings: a long run of one operation (a camera render, a world opened and closed) must
not grow the process. Each entry reports the resident set size (``psutil``, after a garbage
collection) once the first tenth of the run is done (the baseline: caches filled,
allocator warmed up) and at its end; the ratio early / final is 1 for a flat run, and the
description gives the growth against the limit of 5 %. The full run is 10,000 renders of the
corridor's camera and 1,000 openings of the corridor world; ``--quick`` does 100 and 10.
"""

from __future__ import annotations

import gc
import time
from typing import Callable

from probrob.bench.runner import BenchmarkResult, register_benchmark

#: Largest growth of resident memory, in percent of the early sample, still called flat.
FLAT_PERCENT = 5.0
WORLD = "corridor"


def _rss_mb() -> float:
    import psutil

    gc.collect()
    return psutil.Process().memory_info().rss / 2**20


def soak(step: Callable[[], object], n: int) -> tuple[float, float, float]:
    """Call ``step`` ``n`` times; resident memory (MB) after the first tenth and at the end,
    and the seconds the run took."""
    if n < 1:
        raise ValueError(f"n: expected a positive number of steps, got {n!r}")
    early_at = max(1, n // 10)
    early = 0.0
    start = time.perf_counter()
    for i in range(n):
        step()
        if i + 1 == early_at:
            early = _rss_mb()
    return early, _rss_mb(), time.perf_counter() - start


def _result(what: str, n: int, early: float, final: float, seconds: float) -> BenchmarkResult:
    growth = 100.0 * (final - early) / early
    verdict = "flat" if growth <= FLAT_PERCENT else "GROWING"
    return BenchmarkResult(
        final, "MB", f"resident memory after the first {max(1, n // 10)} {what}", early,
        f"{n} {what}: resident memory {early:.1f} -> {final:.1f} MB ({growth:+.2f} %, "
        f"{verdict}: limit +{FLAT_PERCENT:g} %), {seconds:.1f} s")


def _renders(quick: bool) -> BenchmarkResult:
    from probrob.sim import load_world

    n = 100 if quick else 10_000
    with load_world(WORLD) as world:
        world.reset_cameras(0)
        camera = next(iter(world.cameras.values()))
        early, final, seconds = soak(camera.render, n)
    return _result(f"renders of the {WORLD} camera", n, early, final, seconds)


def _open_close(quick: bool) -> BenchmarkResult:
    from probrob.sim import load_world

    n = 10 if quick else 1_000
    early, final, seconds = soak(lambda: load_world(WORLD).close(), n)
    return _result(f"openings and closings of the {WORLD} world", n, early, final, seconds)


register_benchmark("sim", "soak_renders", _renders)
register_benchmark("sim", "soak_world_open_close", _open_close)
