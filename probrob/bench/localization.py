"""``probrob bench localization``: the grid POMDP belief step and the eigenspace projection.

Wraps :mod:`probrob.localization.bench` (which stays free of this layer): the sparse belief
step on a synthetic 80,000-state map (8 headings x 100 x 100 cells) against a per-state
Python loop of the same update, and projecting one image pair into the eigenspace against
scikit-learn's ``PCA.transform``. Targets on a 2-core machine without AVX-512: the kernel
the estimators run (``belief_step_linear``) on 80,000 states in at most 1 ms, the whole
POMDP estimator step (image in, estimate out) in at most 3 ms, one image pair in at most
0.2 ms.
"""

from __future__ import annotations

from functools import lru_cache

from probrob.bench.runner import BenchmarkResult, register_benchmark

_BASELINES = {
    "python_loop_per_state": "per-state Python loop of the same update (scaled from a sample of states)",
    "sklearn_pca_transform": "sklearn PCA.transform of the normalised images",
    "belief_step_kernel": "the belief_step_linear kernel alone (ratio < 1 is the estimator's overhead)",
    "log_space_numpy_step": "the same step in log space with numpy passes (the estimator before)",
}


def _convert(result, size: str) -> BenchmarkResult:
    return BenchmarkResult(result.value, result.unit, _BASELINES.get(result.baseline_name, result.baseline_name),
                           result.baseline, f"{result.name}, {size}")


@lru_cache(maxsize=2)
def _belief_step_results(quick: bool) -> tuple:
    """One run of the belief-step benchmarks per process and size, shared by its entries."""
    from probrob.localization.bench import bench_belief_step

    rows = 10 if quick else 100
    return tuple(bench_belief_step(rows=rows, cols=rows, repeat=3 if quick else 30,
                                   loop_states=200 if quick else 8000))


def _belief_step(quick: bool, which: str) -> BenchmarkResult:
    rows = 10 if quick else 100
    (res,) = [r for r in _belief_step_results(quick) if r.name == which]
    return _convert(res, f"{8 * rows * rows} states")


@lru_cache(maxsize=2)
def _projection_results(quick: bool) -> tuple:
    """One run of the projection benchmarks per process and size, shared by its entries."""
    from probrob.localization.bench import bench_projection

    return tuple(bench_projection(repeat=5 if quick else 200))


def _projection(quick: bool, which: str) -> BenchmarkResult:
    (res,) = [r for r in _projection_results(quick) if r.name == which]
    return _convert(res, "48x64 images, 30 components, 144 states")


@lru_cache(maxsize=2)
def _estimator_results(quick: bool) -> tuple:
    """One run of the estimator-step benchmarks per process and size, shared by its entries."""
    from probrob.localization.bench import bench_estimator_step

    rows = 10 if quick else 100
    return tuple(bench_estimator_step(rows=rows, cols=rows, repeat=3 if quick else 15))


def _estimator_step(quick: bool, which: str) -> BenchmarkResult:
    rows = 10 if quick else 100
    (res,) = [r for r in _estimator_results(quick) if r.name == which]
    return _convert(res, f"{8 * rows * rows} states")


for _name in ("belief_step_linear", "belief_step_fused", "belief_predict_update",
              "sparse_matvec_only"):
    register_benchmark("localization", _name, lambda quick, _n=_name: _belief_step(quick, _n))
for _name in ("project_image_pair", "distances_image_pair"):
    register_benchmark("localization", _name, lambda quick, _n=_name: _projection(quick, _n))
for _name in ("pomdp_estimator_step", "pomdp_estimator_step_vs_log_space"):
    register_benchmark("localization", _name, lambda quick, _n=_name: _estimator_step(quick, _n))


def _office_step(quick: bool) -> BenchmarkResult:
    """The fused belief step with the office world's own estimated T (PyBullet executions)."""
    import numpy as np

    from probrob.localization.bench import _median_ms, loop_belief_step
    from probrob.localization.kernels import belief_step
    from probrob.localization.states import Action
    from probrob.sim.localization import LocalizationScenario

    with LocalizationScenario("pca_office") as scenario:
        model = scenario.transition_model()             # cached on disk after the first build
        n = scenario.state_space.n_states
    rng = np.random.default_rng(0)
    log_b = np.log(rng.dirichlet(np.ones(n)))
    log_o = -np.log(rng.uniform(0.1, 1.0, n))
    T, TT = model.matrix(Action.FORWARD), model.predict_matrix(Action.FORWARD)
    every = np.arange(n)
    loop = _median_ms(lambda: loop_belief_step(log_b, TT, log_o, every), 1 if quick else 5, 1)
    value = _median_ms(lambda: belief_step(log_b, T, log_o), 3 if quick else 50)
    return BenchmarkResult(value, "ms", "per-state Python loop of the same update (every state)", loop,
                           f"belief_step_fused on the pca_office world, {n} states, T estimated "
                           "from PyBullet executions")


register_benchmark("localization", "belief_step_office", _office_step)
