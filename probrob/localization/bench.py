"""Benchmarks of the localization hot paths, for ``probrob bench localization``.

Each function measures one hot path and its baseline in the same run and returns a
:class:`BenchResult`; the functions print nothing and assert nothing about time.

* :func:`bench_belief_step` -- one POMDP step (predict + update) on a synthetic
  100 x 100-cell map (80,000 states), sparse kernels against a per-state Python loop of the
  same update, ``B'(s') = O(s') sum_s T(s'|s,a) B(s)`` state by state as pomdp-py's
  ``update_histogram_belief`` does it, timed on a sample of states and scaled to all of
  them. pomdp-py's loop visits every pair (s', s), O(n^2); this baseline visits only each
  state's predecessors (the sparse structure), so its ratio understates the gap to pomdp-py.
* :func:`bench_projection` -- projecting one image pair into the eigenspace and computing
  the distances, against normalising and ``sklearn.decomposition.PCA.transform``.
* :func:`bench_estimator_step` -- the whole :class:`POMDPLocalizer` step on 80,000 states
  (image in, estimate out), against the fused kernel alone.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp
from sklearn.decomposition import PCA

from probrob.core.benchmarking import NamedBenchResult as BenchResult
from probrob.core.benchmarking import interleaved_medians, median_seconds
from probrob.localization.executor import NoisyGridExecutor
from probrob.localization.kernels import (ObservationKernel, belief_predict, belief_step,
                                          belief_step_linear, belief_update,
                                          observation_inverse, observation_likelihood)
from probrob.localization.space_model import EigenspaceModel, normalize_images
from probrob.localization.states import Action, GridStateSpace
from probrob.localization.transitions import TransitionModel


def _median_ms(fn: Callable[[], object], repeat: int, warmup: int = 2) -> float:
    return 1e3 * median_seconds(fn, repeat, warmup)


def synthetic_problem(rows: int = 100, cols: int = 100, seed: int = 0
                      ) -> tuple[GridStateSpace, TransitionModel, np.ndarray, np.ndarray]:
    """An 8 * rows * cols state map, the executor's exact forward T, a belief and a likelihood."""
    space = GridStateSpace(rows, cols)
    executor = NoisyGridExecutor(space)
    model = TransitionModel.from_probabilities(
        space, [executor.true_matrix(a) for a in Action])
    rng = np.random.default_rng(seed)
    log_b = np.log(rng.dirichlet(np.ones(space.n_states)))
    log_o = observation_inverse(rng.uniform(0.2, 1.5, space.n_states))
    return space, model, log_b, log_o


def loop_belief_step(log_b: np.ndarray, T_csr: sp.csr_matrix, log_o: np.ndarray,
                     states: np.ndarray | None = None) -> np.ndarray:
    """The same step, state by state, in Python (the baseline; pomdp-py style).

    ``B'(s) = O(s) * sum_{s'} T(s, s', a) B(s')`` computed for each ``s`` in ``states`` from
    the column ``s`` of ``T`` (given as CSR of ``T^T``, so row ``s`` lists its
    predecessors), unnormalised; all states if ``states`` is None.
    """
    b = np.exp(log_b - log_b.max()).tolist()
    o = np.exp(log_o - log_o.max()).tolist()
    indptr, indices, data = T_csr.indptr.tolist(), T_csr.indices.tolist(), T_csr.data.tolist()
    todo = range(len(b)) if states is None else states.tolist()
    out = []
    for s in todo:
        acc = 0.0
        for k in range(indptr[s], indptr[s + 1]):
            acc += data[k] * b[indices[k]]
        out.append(acc * o[s])
    return np.array(out)


def bench_belief_step(rows: int = 100, cols: int = 100, repeat: int = 30,
                      loop_states: int = 8000, seed: int = 0) -> list[BenchResult]:
    """Sparse predict + update on ``8 * rows * cols`` states against the per-state loop.

    Returns four results: the linear-space :func:`belief_step_linear` (what the estimators
    run; target 1 ms on 80,000 states), the log-space :func:`belief_step`, the two-kernel
    :func:`belief_predict` + :func:`belief_update`, and the matrix-vector product alone;
    each with the loop as baseline (timed on ``loop_states`` states and scaled).
    """
    space, model, log_b, log_o = synthetic_problem(rows, cols, seed)
    T = model.matrix(Action.FORWARD)
    TT = model.predict_matrix(Action.FORWARD)
    n = space.n_states
    sample = np.random.default_rng(seed).choice(n, size=min(loop_states, n), replace=False)
    loop_ms = _median_ms(lambda: loop_belief_step(log_b, TT, log_o, sample), 3, 1) * n / sample.size
    b = np.exp(log_b - log_b.max())
    o = np.exp(log_o - log_o.max())
    fast = model.fast_matrix(Action.FORWARD)            # what the estimators multiply by
    cases = {
        "belief_step_linear": lambda: belief_step_linear(b, fast, o),
        "belief_step_fused": lambda: belief_step(log_b, T, log_o),
        "belief_predict_update": lambda: belief_update(belief_predict(log_b, T), log_o),
        "sparse_matvec_only": lambda: TT @ b,
    }
    info = {"n_states": n, "nnz": int(T.nnz), "loop_states_timed": int(sample.size)}
    out = []
    for name, fn in cases.items():
        ms = _median_ms(fn, repeat)
        out.append(BenchResult(name, ms, "ms", loop_ms, "python_loop_per_state", loop_ms / ms, info))
    return out


def bench_projection(image_shape: tuple[int, int] = (48, 64), n_components: int = 30,
                     n_states: int = 144, repeat: int = 200, seed: int = 0) -> list[BenchResult]:
    """Projecting one image pair (forward + side) into the eigenspace, and its distances."""
    rng = np.random.default_rng(seed)
    db = rng.random((2 * n_states, *image_shape)).astype(np.float32)
    model = EigenspaceModel.fit(db, np.tile(np.arange(n_states), 2), n_states, n_components)
    pair = (rng.integers(0, 256, image_shape, dtype=np.uint8),
            rng.integers(0, 256, image_shape, dtype=np.uint8))
    # baseline: what one writes with scikit-learn directly (normalise, PCA.transform)
    pca = PCA(n_components=n_components, svd_solver="full").fit(
        normalize_images(db.reshape(db.shape[0], -1)))

    def sklearn_pair() -> None:
        for im in pair:
            pca.transform(normalize_images(im.reshape(1, -1).astype(np.float32)))

    base = _median_ms(sklearn_pair, repeat)
    proj = _median_ms(lambda: [model.project(im) for im in pair], repeat)
    dist = _median_ms(lambda: [model.distances(im) for im in pair], repeat)
    info = {"image_shape": list(image_shape), "n_components": n_components, "n_states": n_states}
    return [BenchResult("project_image_pair", proj, "ms", base, "sklearn_pca_transform",
                        base / proj, info),
            BenchResult("distances_image_pair", dist, "ms", base, "sklearn_pca_transform",
                        base / dist, info)]


def bench_estimator_step(rows: int = 100, cols: int = 100, n_components: int = 30,
                         image_shape: tuple[int, int] = (48, 64), repeat: int = 10,
                         seed: int = 0) -> list[BenchResult]:
    """The whole :class:`POMDPLocalizer` step (validate, project, distances, predict, update,
    beliefs, estimate) on ``8 * rows * cols`` states with one database vector per state,
    against the kernel it runs, :func:`belief_step_linear`, alone (the ratio is the overhead
    factor). Target: 3 ms on 80,000 states."""
    from probrob.localization.pomdp import POMDPLocalizer

    space, model, log_b, log_o = synthetic_problem(rows, cols, seed)
    rng = np.random.default_rng(seed)
    n_pix = image_shape[0] * image_shape[1]
    V = np.linalg.qr(rng.standard_normal((n_pix, n_components)))[0].T
    space_model = EigenspaceModel(image_shape, np.zeros(n_pix), V,
                                  0.3 * rng.standard_normal((space.n_states, n_components)),
                                  np.arange(space.n_states), space.n_states)
    image = rng.integers(0, 256, image_shape, dtype=np.uint8)
    est = POMDPLocalizer(space, model, space_model).reset()
    T = model.matrix(Action.FORWARD)
    b = np.exp(log_b - log_b.max())
    o = observation_likelihood(space_model.distances(image), ObservationKernel.INVERSE)
    fast = model.fast_matrix(Action.FORWARD)
    kernel = _median_ms(lambda: belief_step_linear(b, fast, o), repeat)
    step = _median_ms(lambda: est.step(Action.FORWARD, image), repeat)
    log_step = _log_space_step(space, model, space_model)
    ab = interleaved_medians(lambda: est.step(Action.FORWARD, image), lambda: log_step(image),
                             repeat)
    info = {"n_states": space.n_states, "n_components": n_components,
            "image_shape": list(image_shape)}
    return [BenchResult("pomdp_estimator_step", step, "ms", kernel, "belief_step_kernel",
                        kernel / step, info),
            BenchResult("pomdp_estimator_step_vs_log_space", 1e3 * ab["wall"], "ms",
                        1e3 * ab["baseline_wall"], "log_space_numpy_step",
                        ab["baseline_wall"] / ab["wall"],
                        dict(info, cpu_ms=1e3 * ab["cpu"], baseline_cpu_ms=1e3 * ab["baseline_cpu"]))]


def _log_space_step(space, model, space_model) -> Callable[[np.ndarray], tuple]:
    """The same step with the belief in log space and numpy passes (the estimators' form
    before the linear-space kernels): log-space predict and update, the (n, k) difference
    array for the distances, the normalising belief constructor and the covariance."""
    from probrob.localization.beliefs import PoseGridBelief

    T = model.matrix(Action.FORWARD)
    volume = space.cell_size ** 2 * 2 * np.pi / space.n_orientations
    state = [np.full(space.n_states, -np.log(space.n_states))]

    def step(image: np.ndarray) -> tuple:
        """(centre of the most probable state, covariance about it, its probability)."""
        prior = PoseGridBelief(belief_predict(state[0], T), space.centers, volume)
        diff = space_model.weights - space_model.project(image)
        d = np.sqrt(np.einsum("ij,ij->i", diff, diff)).astype(np.float64)
        post = PoseGridBelief(belief_update(prior.log_p, observation_inverse(d)),
                              space.centers, volume)
        state[0] = post.log_p
        i = post.map_index()
        c = space.centers - space.centers[i]
        c[:, 2] = (c[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return space.centers[i], (post.p[:, None] * c).T @ c, float(np.exp(post.log_p[i]))

    return step


def run_all() -> list[BenchResult]:
    """Every localization benchmark with its defaults."""
    return bench_belief_step() + bench_projection() + bench_estimator_step()


if __name__ == "__main__":  # python -m probrob.localization.bench
    for r in run_all():
        print(f"{r.name:24s} {r.value:9.3f} {r.unit}   baseline {r.baseline_name} "
              f"{r.baseline:10.3f} {r.unit}   ratio {r.ratio:8.1f}   {r.info}")
