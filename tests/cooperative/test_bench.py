"""The benchmark runs and reports what it promises (no timed assertions)."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.cooperative.bench import bench_icp


def test_bench_icp_reports_alignment_and_iteration_against_kdtree():
    results = {r.name: r for r in bench_icp(repeat=2, width=160, height=120)}
    assert set(results) == {"icp_alignment", "icp_alignment_with_frames", "icp_iteration"}
    a, f = results["icp_alignment"], results["icp_alignment_with_frames"]
    it = results["icp_iteration"]
    assert a.unit == f.unit == "Hz" and it.unit == "ms"
    assert np.isfinite(a.value) and a.value > f.value > 0
    assert it.value > 0 and it.baseline > 0 and it.ratio == it.baseline / it.value
    assert a.info["converged"] and a.info["translation_error_mm"] < 5.0
    assert it.info["kdtree_build_ms_per_alignment"] > 0


def test_convergence_basin_records():
    from probrob.cooperative.bench import convergence_basin
    recs = convergence_basin(magnitudes=((0.03, 2.0),), n_trials=2, width=160, height=120)
    assert [r["method"] for r in recs] == ["BidirectionalICP", "ForwardICP", "PointToPointICP"]
    for r in recs:
        assert sum(r["reasons"].values()) == r["trials"] == 2
        assert 0 <= r["within_5mm_0.2deg"] <= 2
    assert recs[0]["within_5mm_0.2deg"] == 2


def test_cooperative_imports_neither_pybullet_nor_matplotlib():
    import json
    import subprocess
    import sys
    code = ("import sys, json, probrob.cooperative, probrob.cooperative.bench, "
            "probrob.cooperative.synthetic; "
            "print(json.dumps([m for m in ('pybullet', 'matplotlib') if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_team_comparison_orders_the_methods():
    from probrob.cooperative.bench import team_comparison
    out = team_comparison(seeds=[0])
    assert set(out) == {"BidirectionalICP", "ForwardICP", "PointToPointICP", "RANSAC only"}
    for rec in out.values():
        assert rec["n"] == 3 and rec["disconnected"] == [(4,)]
    assert out["BidirectionalICP"]["translation_error_mm_max"] < 5.0
    assert out["RANSAC only"]["translation_error_mm_mean"] > \
        3 * out["BidirectionalICP"]["translation_error_mm_mean"]


def test_compiled_kernels_bench_runs_against_the_same_numpy_frames():
    from probrob.cooperative.bench import _numpy_frame, bench_compiled_kernels, synthetic_pair
    from probrob.cooperative.frames import DepthFrame

    view, _, _, _ = synthetic_pair(80, 60)
    fast, slow = DepthFrame.from_depth(view.depth, view.K), _numpy_frame(view.depth, view.K)
    for f in ("vertices", "normals", "valid"):
        assert np.array_equal(getattr(fast, f), getattr(slow, f), equal_nan=True)
    results = bench_compiled_kernels(repeat=1, width=80, height=60)
    assert [r.name for r in results] == ["frame_pair_preparation", "icp_iteration_vs_numpy"]
    assert all(r.value > 0 and r.baseline > 0 for r in results)


def test_open3d_baseline_aligns_the_same_clouds():
    pytest.importorskip("open3d")
    from probrob.cooperative.bench import bench_open3d

    r = bench_open3d(repeat=1, width=80, height=60)
    assert r.name == "icp_alignment_vs_open3d" and r.value > 0 and r.baseline > 0
    assert r.info["open3d_translation_error_mm"] < 50


def test_open3d_benchmark_is_skipped_with_a_reason_where_missing(monkeypatch):
    import sys

    from probrob.bench.cooperative import _open3d
    from probrob.bench.runner import BenchmarkSkipped

    monkeypatch.setitem(sys.modules, "open3d", None)           # import open3d fails
    with pytest.raises(BenchmarkSkipped, match="open3d is not installed"):
        _open3d(True)


def test_interleaved_medians_alternate_and_report_wall_and_cpu():
    import time

    from probrob.core.benchmarking import interleaved_medians

    calls = []
    t = interleaved_medians(lambda: calls.append("a"),
                            lambda: (calls.append("b"), time.sleep(0.002)), repeat=3, warmup=1)
    assert calls == ["a", "b"] * 4                           # alternating, warm-up included
    assert set(t) == {"wall", "cpu", "baseline_wall", "baseline_cpu"}
    assert t["baseline_wall"] >= 0.002 > t["wall"] and t["baseline_cpu"] < 0.002
