"""``probrob bench exercises``: the class grader's cost per (student, exercise).

The grader's overhead is its wall time per (student, exercise) beyond the time of the tests
themselves (pytest's own durations of setup, call and teardown): the fork of a warm server,
pytest's configuration and collection, the scratch folder, the log. Both are measured on
the ``bayes_update`` exercise with a correct solution, warm (forked from a server that has
imported pytest and numpy) and cold (a fresh ``python -m pytest``, the way ``check`` runs).

* ``grade_overhead_warm``: the warm overhead against the tests' own time;
* ``grade_overhead_cold``: the warm overhead against the cold one.

The description estimates a class of 100 students x 14 exercises on two workers from the
warm overhead and the tests' time.
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from probrob.bench.runner import BenchmarkResult, register_benchmark

_SOLUTION = '''
import numpy as np
from scipy.special import logsumexp


def discrete_bayes_update(log_prior, log_likelihood):
    lp, ll = np.asarray(log_prior, dtype=float), np.asarray(log_likelihood, dtype=float)
    if lp.ndim != 1 or lp.size == 0 or ll.shape != lp.shape:
        raise ValueError("log_prior, log_likelihood: expected 1-D arrays of one shape")
    if np.isnan(lp).any() or np.isnan(ll).any() or (lp == np.inf).any() or (ll == np.inf).any():
        raise ValueError("log_prior, log_likelihood: expected no NaN or +inf")
    post = lp + ll
    norm = logsumexp(post)
    if not np.isfinite(norm):
        raise ValueError("log_likelihood: zero likelihood everywhere")
    return post - norm
'''


def measure_overhead(repeat: int, warm: bool) -> tuple[float, float, float]:
    """Median (wall overhead, tests' own time, CPU overhead) in seconds over ``repeat`` runs.

    The CPU overhead (the child's CPU time beyond the CPU time of its tests; NaN when cold)
    does not grow with the load of a shared machine the way the wall time does.
    """
    from probrob.exercises.catalog import exercises_with
    from probrob.exercises.grading import sandbox
    from probrob.exercises.grading.forkserver import close_all
    from probrob.exercises.grading.grader import reference_info

    exercise = next(ex for ex in exercises_with() if ex.id == "bayes_update")
    preload = sandbox.preload_modules([exercise]) if warm else ()
    overheads, own, cpu = [], [], []
    with tempfile.TemporaryDirectory(prefix="probrob-bench-grade-") as tmp:
        folder = Path(tmp) / "student"
        folder.mkdir()
        (folder / exercise.student_filename).write_text(_SOLUTION, encoding="utf-8")
        try:
            info = reference_info(exercise, preload=preload, warm=warm)   # starts the server
            task = sandbox.GradeTask("bench", exercise, folder, info.tests, info.digest,
                                     warm=warm, preload=preload, scratch_root=Path(tmp))
            for _ in range(repeat):
                outcome = sandbox.grade_one(task)
                if outcome.status != "passed":
                    raise RuntimeError(f"bench: the correct solution graded {outcome.status}")
                overheads.append(outcome.elapsed_s - outcome.tests_s)
                own.append(outcome.tests_s)
                cpu.append(outcome.meta.get("cpu_s", float("nan"))
                           - outcome.meta.get("tests_cpu_s", float("nan")))
        finally:
            close_all()
    return statistics.median(overheads), statistics.median(own), statistics.median(cpu)


def _class_estimate(overhead_s: float, tests_s: float) -> str:
    runs, workers = 100 * 14, 2
    minutes = runs * (overhead_s + tests_s) / workers / 60
    return (f"estimate for 100 students x 14 exercises on {workers} workers, at this "
            f"exercise's test time: {minutes:.1f} min")


def _warm(quick: bool) -> BenchmarkResult:
    overhead, own, cpu = measure_overhead(3 if quick else 10, warm=True)
    return BenchmarkResult(1e3 * overhead, "ms", "the tests' own time (pytest durations)", 1e3 * own,
                           "grader wall time per (student, exercise) beyond its tests, warm fork "
                           f"(bayes_update, 18 tests; CPU time beyond the tests' CPU time {1e3 * cpu:.0f} ms); "
                           f"{_class_estimate(overhead, own)}")


def _cold(quick: bool) -> BenchmarkResult:
    warm = measure_overhead(2 if quick else 5, warm=True)[0]
    cold = measure_overhead(2 if quick else 5, warm=False)[0]
    return BenchmarkResult(1e3 * warm, "ms", "a fresh python -m pytest per run (cold)", 1e3 * cold,
                           "grader overhead per (student, exercise): warm fork against cold start")


register_benchmark("exercises", "grade_overhead_warm", _warm)
register_benchmark("exercises", "grade_overhead_cold", _cold)
