"""``probrob bench recovery``: one image through recognition, localisation and the fault
indicators, against the same pipeline with the general kernels.

The benchmark functions live in :mod:`probrob.recovery.bench` (they return
:class:`probrob.core.benchmarking.BenchmarkResult`); this module only registers them.
"""

from __future__ import annotations

from probrob.bench.runner import register_benchmark
from probrob.recovery.bench import BENCHMARKS

for _name, _fn in BENCHMARKS.items():
    register_benchmark("recovery", _name, _fn)
