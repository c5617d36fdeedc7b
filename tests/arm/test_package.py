"""The pure layer's contract: no pybullet or matplotlib; the bench functions run."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from probrob.arm.bench import BENCHMARKS
from probrob.arm.trajectories import smooth_random_path
from probrob.geometry.dh import IRB120, within_limits
from probrob.geometry.jacobian import geometric_jacobian


def test_importing_probrob_arm_imports_neither_pybullet_nor_matplotlib():
    code = ("import sys, probrob.arm, probrob.arm.bench; "
            "bad = [m for m in ('pybullet', 'matplotlib') if m in sys.modules]; "
            "print(*bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr or proc.stdout


def test_bench_trajectory_stays_inside_the_limits_and_clear_of_singularities():
    q, targets = smooth_random_path(300)
    assert targets.shape == (300, 4, 4) and np.all(within_limits(IRB120, q))
    sigma_min = np.linalg.svd(geometric_jacobian(IRB120, q), compute_uv=False)[:, -1]
    assert sigma_min.min() > 0.02
    np.testing.assert_array_equal(smooth_random_path(300)[0], q)          # seeded


def test_quick_benchmarks_return_results():
    for name, fn in BENCHMARKS.items():
        result = fn(True)
        assert result.value > 0 and result.baseline_value > 0 and result.unit == "ms", name
        assert "success 100%" in result.description, result.description
