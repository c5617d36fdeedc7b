"""The tracking benchmarks are registered and return BenchmarkResults (no timed assertions)."""

import numpy as np
import pytest

from probrob.core.benchmarking import BenchmarkResult
from probrob.tracking.bench import (BENCHMARKS, STAGES, bench_codebook_build,
                                    bench_codebook_memory, codebook_memory_mb, measure_step)
from probrob.tracking.rotations import COARSE_GRID, FULL_GRID


def test_benchmarks_are_listed():
    assert {"rbpf_step_single_view", "rbpf_step_multi_view", "rbpf_step_three_views",
            "rbpf_step_vs_reference",
            "histogram_blur", "codebook_build", "codebook_memory"} <= set(BENCHMARKS)
    assert {f"rbpf_stage_{s}" for s in STAGES} <= set(BENCHMARKS)
    assert all(callable(fn) for fn in BENCHMARKS.values())


def test_codebook_memory():
    assert codebook_memory_mb(FULL_GRID, 64) == pytest.approx(191_808 * 64 * 4 / 1e6)
    r = bench_codebook_memory(quick=True)
    assert r.unit == "MB" and r.value == pytest.approx(codebook_memory_mb(COARSE_GRID, 64))


def test_quick_codebook_build_returns_a_result():
    r = bench_codebook_build(quick=True)
    assert isinstance(r, BenchmarkResult) and r.unit == "ms"
    assert r.value > 0 and r.baseline_value > 0 and "7488 rotations" in r.description


@pytest.mark.parametrize("n_cameras", [2, 3])
def test_quick_step_measurement_has_every_stage(n_cameras):
    m = measure_step(quick=True, n_cameras=n_cameras)
    assert m["n_views"] == n_cameras and m["n_rotations"] == COARSE_GRID.n_rotations
    assert set(m["stages_ms"]) == set(STAGES)
    assert all(v >= 0 for v in m["stages_ms"].values()) and m["stages_ms"]["blur"] > 0
    assert m["step_ms"] > 0 and m["matmul_ms"] > 0 and np.isfinite(m["load_average"])


def test_three_camera_bench_uses_three_views():
    """The comparison's set-up: the robot camera and both external cameras see the object,
    so every step's update fuses three cameras."""
    from probrob.tracking.bench import _filters

    (f,), _, observation = _filters(True, None, n_external=2)
    assert [v.name for v in observation.views] == ["robot", "external_1", "external_2"]
    f.update(observation)
    assert f.estimate().info["cameras_used"] == ("robot", "external_1", "external_2")
    with pytest.raises(ValueError, match="n_cameras"):
        measure_step(quick=True, n_cameras=4)


def test_time_pair_settle_sleeps_outside_the_timed_batches():
    """settle: the sleep between batches keeps OpenBLAS's spinning workers off the other side,
    and is not counted in either side's time."""
    import time

    from probrob.core.benchmarking import time_pair
    calls = []
    t0 = time.perf_counter()
    ours, theirs = time_pair(lambda: calls.append("a"), lambda: calls.append("b"), quick=True,
                             settle=0.05)
    elapsed = time.perf_counter() - t0
    assert calls == ["a", "b"] * 3                        # quick: 3 interleaved repetitions
    assert elapsed >= 6 * 0.05                            # a sleep before each of 6 batches
    assert ours < 10 and theirs < 10                      # ms: the sleeps are not timed


def test_step_description_names_the_vector_extensions():
    from probrob.tracking.bench import bench_step_three_views, vector_extensions
    ext = vector_extensions()
    assert ext and ("AVX" in ext or "X86" in ext or ext.startswith("vector"))
    r = bench_step_three_views(quick=True)
    assert "robot + 2 external cameras" in r.description and ext in r.description
