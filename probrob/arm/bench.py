"""Benchmarks of the arm's pure hot paths, for ``probrob bench arm`` (not registered yet).

Each function has the registry's signature ``fn(quick) -> BenchmarkResult`` and measures
probrob's path and a baseline in the same run; nothing prints or asserts on time. The
integrator registers them from :data:`BENCHMARKS`::

    for name, fn in BENCHMARKS.items():
        register_benchmark("arm", name, fn)

* ``ik_warm_matrix_lm`` / ``ik_warm_twist_lm`` -- one warm-started IK solve of the IRB 120
  while tracking a smooth random joint trajectory sampled at 30 Hz (each solve starts from
  the previous solution, as the eye-in-hand estimator does;
  :func:`probrob.arm.trajectories.smooth_random_path`), against
  ``scipy.optimize.least_squares(method="lm")`` (MINPACK) on the same residual and analytic
  Jacobian from the same warm start. The target of the issue is <= 0.5 ms per solve; the
  PyBullet ``calculateInverseKinematics`` baseline belongs in the simulation layer.
* ``ik_cold_matrix_lm`` -- a cold solve (from the middle of the joint ranges, restarts
  allowed) against the same scipy solver given the same restart budget.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from probrob.arm.ik import LMSolver, MatrixErrorLM, TwistErrorLM
from probrob.arm.trajectories import smooth_random_path
from probrob.core.benchmarking import BenchmarkResult
from probrob.geometry.dh import IRB120, _link_frames, forward_kinematics

__all__ = ["bench_ik_warm_matrix", "bench_ik_warm_twist",
           "bench_ik_cold_matrix", "BENCHMARKS"]


def _scipy_solve(solver: LMSolver, target: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """scipy's MINPACK LM on the solver's own residual and Jacobian (no limits)."""
    frames_cache: dict = {}

    def frames(q):
        key = q.tobytes()
        if key not in frames_cache:
            frames_cache.clear()
            frames_cache[key] = _link_frames(solver.dh, q)
        return frames_cache[key]

    res = least_squares(lambda q: solver.residual(target, frames(q)), q0,
                        jac=lambda q: solver.jacobian(target, frames(q)), method="lm",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12)
    return res.x


def _per_solve_ms(fn: Callable[[], object], n_solves: int, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best / n_solves


def _bench_warm(solver: LMSolver, quick: bool) -> BenchmarkResult:
    q_path, targets = smooth_random_path(60 if quick else 300)
    repeat = 1 if quick else 5
    results = solver.solve_trajectory(targets, q_path[0])            # warm-up and accuracy

    def scipy_track():
        q = q_path[0]
        out = []
        for T in targets:
            q = _scipy_solve(solver, T, q)
            out.append(q)
        return out

    ms = _per_solve_ms(lambda: solver.solve_trajectory(targets, q_path[0]), len(targets), repeat)
    base = _per_solve_ms(scipy_track, len(targets), repeat)
    q_est = np.array([r.q for r in results])
    q_scipy = np.array(scipy_track())
    iters = np.mean([r.iterations for r in results])
    return BenchmarkResult(
        ms, "ms", "scipy.optimize.least_squares(method='lm'), same residual, warm-started", base,
        f"warm-started {type(solver).__name__} solve, IRB 120, smooth 30 Hz joint trajectory "
        f"({len(targets)} targets; success {np.mean([r.success for r in results]):.0%}, "
        f"{iters:.2f} iterations/solve, max joint error {np.abs(q_est - q_path).max():.1e} rad; "
        f"scipy {np.abs(q_scipy - q_path).max():.1e} rad)")


def bench_ik_warm_matrix(quick: bool = False) -> BenchmarkResult:
    """Warm-started solve time of the paper's form (eqs. 1-2) against scipy's LM."""
    return _bench_warm(MatrixErrorLM(IRB120), quick)


def bench_ik_warm_twist(quick: bool = False) -> BenchmarkResult:
    """Warm-started solve time of the twist-error form against scipy's LM."""
    return _bench_warm(TwistErrorLM(IRB120), quick)


def bench_ik_cold_matrix(quick: bool = False) -> BenchmarkResult:
    """Cold solve time (restarts allowed) of the paper's form against scipy's LM."""
    solver = MatrixErrorLM(IRB120)
    rng = np.random.default_rng(1)
    n = 10 if quick else 40
    q_true = rng.uniform(IRB120.lower, IRB120.upper, size=(n, 6))
    targets = forward_kinematics(IRB120, q_true)
    starts = np.random.default_rng(2).uniform(IRB120.lower, IRB120.upper, size=(solver.restarts, 6))

    def ours():
        return [solver.solve(T, rng=3) for T in targets]

    def scipy_cold():
        ok = []
        for T in targets:
            for q0 in [solver._mid, *starts]:
                q = _scipy_solve(solver, T, q0)
                r = solver.residual(T, _link_frames(IRB120, q))
                if r @ r <= solver.tolerance ** 2 and np.all((q >= IRB120.lower) & (q <= IRB120.upper)):
                    break
            ok.append(r @ r <= solver.tolerance ** 2)
        return ok

    results = ours()
    ms = _per_solve_ms(ours, n, 1)
    t0 = time.perf_counter()
    scipy_ok = scipy_cold()
    base = 1e3 * (time.perf_counter() - t0) / n
    return BenchmarkResult(
        ms, "ms", "scipy.optimize.least_squares(method='lm') with the same restarts", base,
        f"cold MatrixErrorLM solve, IRB 120, {n} random targets within the limits (success "
        f"{np.mean([r.success for r in results]):.0%}, "
        f"{np.mean([r.iterations for r in results]):.1f} iterations/solve; scipy success "
        f"{np.mean(scipy_ok):.0%} with solutions inside the limits)")


#: name -> benchmark, for ``register_benchmark("arm", name, fn)``.
BENCHMARKS: dict[str, Callable[[bool], BenchmarkResult]] = {
    "ik_warm_matrix_lm": bench_ik_warm_matrix,
    "ik_warm_twist_lm": bench_ik_warm_twist,
    "ik_cold_matrix_lm": bench_ik_cold_matrix,
}
