"""Benchmarks of the multi-view RBPF, for ``probrob bench tracking`` (registered from
:data:`BENCHMARKS`, each ``fn(quick) -> BenchmarkResult``).

One filter step (predict + update + estimate) with M = 100 particles on the full
191,808-rotation codebook (5 degree grid, d = 64 PCA embedding, 32 x 32 crops), beside the
machine's own float32 matrix product for the same scoring (100 x 64 by 64 x 191,808 per
camera), measured interleaved in the same run. Targets on a 2-core x86 machine without
AVX-512: >= 25 steps/s with the robot camera alone, >= 10 with all three cameras.

* ``rbpf_step_single_view`` / ``rbpf_step_multi_view`` / ``rbpf_step_three_views`` -- the
  step (robot camera only / robot + one external camera / robot + both external cameras,
  the comparison's set-up) against the scoring matmul (x1 / x2 / x3); the description gives
  steps/s, the matmul's GFLOP/s, the load average, the breakdown and the CPU's vector
  extensions (:func:`vector_extensions`).
* ``rbpf_stage_<stage>`` -- the breakdown of the single-view step (median over the timed
  steps, from :attr:`MultiViewRBPF.timings_`): ``resample``, ``blur`` (orientation motion
  noise), ``crop_encode``, ``lookup`` (the source bins of the codebook rows each camera
  sees, looked up by the calling thread while the pool's thread scores), ``scoring`` (the
  rest: gather of those rows, matmul and best similarities, by blocks in cache), ``update`` (likelihood + Bayes + normalise), ``expectation``
  (marginal, orientation expectation, temporal fusion), ``estimate`` (``estimate()``),
  each against the whole step (ratio = step / stage).
* ``rbpf_step_vs_reference`` -- the step on the default in-cache kernel path against the
  whole-array reference path (:class:`~probrob.tracking.rbpf.KernelPath`), same state.
* ``histogram_blur`` -- the compiled (numba) blur of 100 histograms against the three
  ``scipy.ndimage.correlate1d`` passes (:class:`~probrob.tracking.kernels.BlurMethod`);
  ``histogram_blur_vs_opencv`` -- the same against the two-pass ``cv2.sepFilter2D`` blur.
* ``codebook_build`` -- rendering the 2,664 viewpoint crops of the test object and encoding
  all 191,808 rotated crops (target <= 60 s per object), against encoding the same number of
  crops without the rotation; ``codebook_memory`` -- MB of one object's codebook (float32
  n_rotations x d) against one (M, n_rotations) float32 histogram array.

``quick`` (for CI, seconds): the 15 degree grid (7,488 rotations) and 20 particles, so the
numbers are not the target's. Neither prints nor asserts on time.
"""

from __future__ import annotations

import os
import time
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.core.benchmarking import BenchmarkResult, time_call, time_pair
from probrob.core.se3 import make_transform
from probrob.tracking import kernels as K
from probrob.tracking.codebook import Codebook, build_codebook, inplane_crops
from probrob.tracking.encoder import PCAEncoder
from probrob.tracking.observations import CameraMotion, TranslationPrior
from probrob.tracking.rbpf import KernelPath, MultiViewRBPF
from probrob.tracking.rotations import COARSE_GRID, FULL_GRID, RotationGrid
from probrob.tracking.synthetic import approach_sequence, codebook_crops, molecule

__all__ = ["BENCHMARKS", "STAGES", "EXTERNAL_EYES", "vector_extensions",
           "bench_step_single_view", "bench_step_multi_view", "bench_step_three_views",
           "bench_step_vs_reference", "bench_histogram_blur", "bench_histogram_blur_vs_opencv",
           "bench_codebook_build",
           "bench_codebook_memory", "codebook_memory_mb", "measure_step"]

N_PARTICLES = 100
QUICK_PARTICLES = 20
EMBEDDING_DIM = 64
CROP = (32, 32)
CROP_SIZE_M = 0.25
#: The stages of :attr:`MultiViewRBPF.timings_` (plus ``estimate``), in step order.
STAGES = ("resample", "blur", "crop_encode", "lookup", "scoring", "update", "expectation",
          "estimate")
#: Where the external cameras of the synthetic approach stand (both watch the object at the
#: origin, from two sides, as the tracking table's two external cameras do).
EXTERNAL_EYES = ((0.5, 0.4, 0.3), (0.3, -0.5, 0.35))


@lru_cache(maxsize=1)
def _encoder() -> PCAEncoder:
    grid = COARSE_GRID
    crops = codebook_crops(molecule(), grid, CROP, crop_size_m=CROP_SIZE_M)
    train = inplane_crops(crops, grid)[::3]
    return PCAEncoder(EMBEDDING_DIM).fit(train, rng=0)


def _grid(quick: bool) -> RotationGrid:
    return COARSE_GRID if quick else FULL_GRID


@lru_cache(maxsize=2)
def _codebook(quick: bool) -> Codebook:
    """The test object's codebook on the benchmark grid (the full grid: about 6-10 s)."""
    grid = _grid(quick)
    crops = codebook_crops(molecule(), grid, CROP, crop_size_m=CROP_SIZE_M)
    return build_codebook(crops, grid, _encoder(), "molecule")


def codebook_memory_mb(grid: RotationGrid = FULL_GRID, embedding_dim: int = EMBEDDING_DIM) -> float:
    """Memory of one object's codebook, MB (float32 ``n_rotations x d``)."""
    return grid.n_rotations * embedding_dim * 4 / 1e6


def _filters(quick: bool, cameras, paths=(KernelPath.IN_CACHE,), n_external: int = 1):
    """Filters on the benchmark codebook, two steps into a synthetic approach watched by
    ``n_external`` external cameras, and the control and observation of the timed step."""
    seq = approach_sequence(molecule(), 3, rng=0, external_eyes=EXTERNAL_EYES[:n_external])
    prior = TranslationPrior.from_detections([seq.truths[0][:3, 3]], [0.01], ("robot",))
    out = []
    for path in paths:
        f = MultiViewRBPF(_codebook(quick), _encoder(), cameras=cameras, crop_size_m=CROP_SIZE_M,
                          n_particles=QUICK_PARTICLES if quick else N_PARTICLES,
                          kernel_path=path)
        f.reset(prior, rng=0)
        for k in range(2):
            f.step(seq.controls[k], seq.observations[k])
        out.append(f)
    return out, seq.controls[2], seq.observations[2]


def _stepper(f: MultiViewRBPF, control, observation, record: list | None = None):
    """``f.step`` with distinct small camera rotations (so that no lookup is cached, as on a
    moving robot); appends the stage times to ``record``."""
    rng = np.random.default_rng(3)
    controls = [CameraMotion(control.robot_motion @ make_transform(
        Rotation.from_rotvec(rng.normal(0, 0.03, 3)))) for _ in range(64)]
    counter = iter(range(10**9))

    def step():
        t0, c0 = time.perf_counter(), time.process_time()
        f.predict(controls[next(counter) % len(controls)]).update(observation)
        t1 = time.perf_counter()
        f.estimate()
        t2, c2 = time.perf_counter(), time.process_time()
        if record is not None:
            record.append({**f.timings_, "estimate_ms": 1e3 * (t2 - t1),
                           "step_ms": 1e3 * (t2 - t0), "cpu_ms": 1e3 * (c2 - c0)})

    return step


@lru_cache(maxsize=6)
def measure_step(quick: bool = False, n_cameras: int = 1) -> dict:
    """Time one filter step with ``n_cameras`` cameras (1: the robot camera; 2, 3: and one or
    both external cameras) against the scoring matmul for as many cameras (interleaved,
    best of the repeats).

    Returns
    -------
    dict
        ``step_ms``, ``matmul_ms`` (best), ``step_median_ms``, ``cpu_median_ms`` (process
        CPU time of a step, all threads: less sensitive to other load), ``stages_ms`` (median per
        stage of :data:`STAGES`), ``n_particles``, ``n_rotations``, ``n_views``,
        ``load_average`` (1 minute, at the end).
    """
    if n_cameras not in (1, 2, 3):
        raise ValueError(f"n_cameras: expected 1, 2 or 3, got {n_cameras!r}")
    cameras = ("robot",) if n_cameras == 1 else None
    (f,), control, observation = _filters(quick, cameras, n_external=max(n_cameras - 1, 1))
    n_views = n_cameras
    book = f.codebook.embeddings
    codes = K.normalize_rows(np.random.default_rng(1).normal(size=(f.n_particles, book.shape[1])))
    out = np.empty((f.n_particles, book.shape[0]), dtype=np.float32)

    def scoring():
        for _ in range(n_views):
            np.matmul(codes, book.T, out=out)

    record: list = []
    step = _stepper(f, control, observation, record)
    step_ms, matmul_ms = time_pair(step, scoring, quick=quick, repeat=3 if quick else 7,
                                   settle=0.0 if quick else 0.25)   # BLAS threads idle again
    stages = {s: float(np.median([r.get(f"{s}_ms", 0.0) for r in record])) for s in STAGES}
    totals = [r["step_ms"] for r in record]
    return {"step_ms": step_ms, "matmul_ms": matmul_ms, "step_median_ms": float(np.median(totals)),
            "cpu_median_ms": float(np.median([r["cpu_ms"] for r in record])),
            "stages_ms": stages, "n_particles": f.n_particles, "n_rotations": book.shape[0],
            "embedding_dim": book.shape[1], "n_views": n_views,
            "load_average": os.getloadavg()[0]}


def vector_extensions() -> str:
    """The CPU's vector extensions as numpy reports them (``"X86_V3 (AVX2, FMA3), no
    AVX-512"``), for the bench's descriptions: the kernels' speed depends on them."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:                                       # pragma: no cover
        return "vector extensions unknown"
    on = [k for k in ("X86_V4", "X86_V3", "X86_V2") if features.get(k)]
    simd = [k for k in ("AVX2", "FMA3", "AVX512F") if features.get(k)]
    level = f"{on[0]} ({', '.join(simd)})" if on else ", ".join(simd) or "no AVX"
    return level if features.get("AVX512F") else f"{level}, no AVX-512"


def _step_result(quick: bool, n_cameras: int) -> BenchmarkResult:
    m = measure_step(quick, n_cameras)
    M, N, d, c = m["n_particles"], m["n_rotations"], m["embedding_dim"], m["n_views"]
    gflops = 2.0 * M * d * N * c / (m["matmul_ms"] * 1e6)
    stages = ", ".join(f"{s} {v:.1f}" for s, v in m["stages_ms"].items())
    label = {1: "robot camera only", 2: "robot + 1 external camera",
             3: "robot + 2 external cameras"}[n_cameras]
    target = 25 if n_cameras == 1 else 10
    return BenchmarkResult(
        m["step_ms"], "ms", f"float32 matmul {M} x {d} by {d} x {N} (x{c}, the scoring alone)",
        m["matmul_ms"],
        f"one MultiViewRBPF step ({label}), M = {M}, {N} rotations, d = {d}: "
        f"{1e3 / m['step_ms']:.1f} steps/s best, {1e3 / m['step_median_ms']:.1f} median "
        f"(target >= {target} on the full grid), CPU {m['cpu_median_ms']:.0f} ms a step (all "
        f"threads); matmul {1e3 / m['matmul_ms']:.1f}/s = "
        f"{gflops:.1f} GFLOP/s; breakdown (median ms): {stages}; load average "
        f"{m['load_average']:.2f}; CPU {vector_extensions()}")


def bench_step_single_view(quick: bool = False) -> BenchmarkResult:
    return _step_result(quick, 1)


def bench_step_multi_view(quick: bool = False) -> BenchmarkResult:
    return _step_result(quick, 2)


def bench_step_three_views(quick: bool = False) -> BenchmarkResult:
    """The comparison's set-up: the robot camera and both external cameras."""
    return _step_result(quick, 3)


def _stage_bench(stage: str):
    def bench(quick: bool = False) -> BenchmarkResult:
        m = measure_step(quick, 1)
        return BenchmarkResult(m["stages_ms"][stage], "ms", "the whole single-view step (median)",
                               m["step_median_ms"],
                               f"stage {stage!r} of one single-view step (median ms), "
                               f"M = {m['n_particles']}, {m['n_rotations']} rotations")
    bench.__name__ = f"bench_stage_{stage}"
    return bench


def bench_step_vs_reference(quick: bool = False) -> BenchmarkResult:
    """The in-cache kernel path against the whole-array reference, same state and steps."""
    (fast, ref), control, observation = _filters(quick, ("robot",),
                                                 (KernelPath.IN_CACHE, KernelPath.WHOLE_ARRAY))
    ours, theirs = time_pair(_stepper(fast, control, observation),
                             _stepper(ref, control, observation), quick=quick,
                             repeat=3 if quick else 5)
    return BenchmarkResult(ours, "ms", "KernelPath.WHOLE_ARRAY (ndimage blur, whole-row "
                           "likelihood and Bayes update)", theirs,
                           f"one single-view step, KernelPath.IN_CACHE, M = {fast.n_particles}, "
                           f"{fast.codebook.n_rotations} rotations")


def bench_histogram_blur(quick: bool = False) -> BenchmarkResult:
    grid = _grid(quick)
    h = np.random.default_rng(2).dirichlet(np.ones(16), size=(N_PARTICLES,))
    h = np.tile(h.astype(np.float32), (1, grid.n_rotations // 16))
    h /= h.sum(axis=1, keepdims=True)
    k = K.gaussian_kernel(0.7)
    out, scratch = np.empty_like(h), np.empty_like(h)
    ours, theirs = time_pair(
        lambda: K.blur_histograms(h, k, grid.shape, out=out, floor=1e-3),
        lambda: K.blur_histograms(h, k, grid.shape, out=out, scratch=scratch, floor=1e-3,
                                  method=K.BlurMethod.NDIMAGE), quick=quick, repeat=3)
    return BenchmarkResult(ours, "ms", "BlurMethod.NDIMAGE (three scipy.ndimage.correlate1d "
                           "passes over all rows)", theirs,
                           f"BlurMethod.NUMBA (default) blur of {N_PARTICLES} histograms over "
                           f"{grid.n_rotations} rotations, kernel of {k.size} taps, one thread")


def bench_histogram_blur_vs_opencv(quick: bool = False) -> BenchmarkResult:
    """The compiled plane-by-plane blur against the two-pass OpenCV one (the default until
    numba came in), same histograms, one thread."""
    grid = _grid(quick)
    h = np.random.default_rng(2).dirichlet(np.ones(16), size=(N_PARTICLES,))
    h = np.tile(h.astype(np.float32), (1, grid.n_rotations // 16))
    h /= h.sum(axis=1, keepdims=True)
    k = K.gaussian_kernel(0.7)
    out = np.empty_like(h)
    ours, theirs = time_pair(
        lambda: K.blur_histograms(h, k, grid.shape, out=out, floor=1e-3),
        lambda: K.blur_histograms(h, k, grid.shape, out=out, floor=1e-3,
                                  method=K.BlurMethod.OPENCV), quick=quick, repeat=3)
    return BenchmarkResult(ours, "ms", "BlurMethod.OPENCV (cv2.sepFilter2D, two passes)", theirs,
                           f"BlurMethod.NUMBA blur of {N_PARTICLES} histograms over "
                           f"{grid.n_rotations} rotations, one thread")


def bench_codebook_build(quick: bool = False) -> BenchmarkResult:
    grid = _grid(quick)
    encoder = _encoder()
    t0 = time.perf_counter()
    crops = codebook_crops(molecule(), grid, CROP, crop_size_m=CROP_SIZE_M)
    render_ms = 1e3 * (time.perf_counter() - t0)
    flat = np.repeat(crops, grid.n_inplane, axis=0)

    def encode_only():
        for start in range(0, flat.shape[0], 256 * grid.n_inplane):
            encoder.encode(flat[start:start + 256 * grid.n_inplane])

    build_ms = time_call(lambda: build_codebook(crops, grid, encoder, "molecule"), quick=True,
                         repeat=1)
    encode_ms = time_call(encode_only, quick=True, repeat=1)
    return BenchmarkResult(render_ms + build_ms, "ms",
                           "encoding the same number of crops, no rotation", encode_ms,
                           f"codebook of {grid.n_rotations} rotations ({grid.key}, d = "
                           f"{EMBEDDING_DIM}): rendering {grid.n_views} viewpoint crops "
                           f"{render_ms / 1e3:.1f} s + rotating and encoding {build_ms / 1e3:.1f} s; "
                           f"{codebook_memory_mb(grid):.1f} MB (target <= 60 s on the 5 deg grid)")


def bench_codebook_memory(quick: bool = False) -> BenchmarkResult:
    grid = _grid(quick)
    return BenchmarkResult(codebook_memory_mb(grid), "MB",
                           f"one ({N_PARTICLES}, n_rotations) float32 histogram array",
                           N_PARTICLES * grid.n_rotations * 4 / 1e6,
                           f"one object's codebook, float32 {grid.n_rotations} x {EMBEDDING_DIM}")


BENCHMARKS = {
    "rbpf_step_single_view": bench_step_single_view,
    "rbpf_step_multi_view": bench_step_multi_view,
    "rbpf_step_three_views": bench_step_three_views,
    **{f"rbpf_stage_{s}": _stage_bench(s) for s in STAGES},
    "rbpf_step_vs_reference": bench_step_vs_reference,
    "histogram_blur": bench_histogram_blur,
    "histogram_blur_vs_opencv": bench_histogram_blur_vs_opencv,
    "codebook_build": bench_codebook_build,
    "codebook_memory": bench_codebook_memory,
}
