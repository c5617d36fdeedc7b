"""The benchmark registry and the ``probrob bench`` document.

A benchmark times one hot path against a baseline measured in the same run (a per-element
Python loop, another library, a dense form) and reports the ratio, never an absolute time
alone: absolute times depend on the machine, ratios much less.

Capabilities register their benchmarks when their bench module is imported; the modules
are listed in :data:`BENCHMARK_MODULES` (the integrator adds one line per capability)::

    from probrob.bench import BenchmarkResult, register_benchmark, time_call

    def _rbpf_scoring(quick: bool) -> BenchmarkResult:
        ...
    register_benchmark("tracking", "rbpf_scoring_vs_matmul", _rbpf_scoring)
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
from typing import Callable

from probrob.core.benchmarking import BenchmarkResult, time_call, time_pair  # noqa: F401 (re-exported)

#: capability -> module whose import registers its benchmarks.
BENCHMARK_MODULES: dict[str, str] = {
    "core": "probrob.bench.core",
    "localization": "probrob.bench.localization",
    "cooperative": "probrob.bench.cooperative",
    "arm": "probrob.bench.arm",
    "tracking": "probrob.bench.tracking",
    "sim": "probrob.bench.sim",
    "exercises": "probrob.bench.exercises",
    "recovery": "probrob.bench.recovery",
}

_REGISTRY: dict[str, dict[str, Callable[[bool], "BenchmarkResult"]]] = {}
_IMPORT_ERRORS: dict[str, str] = {}


class BenchmarkSkipped(Exception):
    """Raised by a benchmark whose code is not available (the document records why)."""


def register_benchmark(capability: str, name: str, fn: Callable[[bool], BenchmarkResult]) -> None:
    """Register ``fn(quick) -> BenchmarkResult`` as ``probrob bench CAPABILITY``'s ``name``."""
    if not capability or not name or not callable(fn):
        raise ValueError("register_benchmark: expected a capability, a name and a callable")
    _REGISTRY.setdefault(capability, {})[name] = fn


def _load(capability: str) -> None:
    module = BENCHMARK_MODULES.get(capability)
    if module is not None:
        importlib.import_module(module)


def list_benchmarks() -> dict[str, list[str]]:
    """Capability -> benchmark names (importing every module of :data:`BENCHMARK_MODULES`)."""
    for cap in BENCHMARK_MODULES:
        try:
            _load(cap)
        except ImportError as exc:
            _IMPORT_ERRORS[cap] = str(exc)
    return {cap: list(names) for cap, names in _REGISTRY.items()}


def machine_info() -> dict:
    """What the numbers came from: platform, processor, CPU count."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(), "cpu_count": os.cpu_count(),
            "cpus_usable": usable}


def run_benchmarks(capability: str | None = None, *, quick: bool = False,
                   progress: bool = False) -> dict:
    """Run the benchmarks of ``capability`` (all capabilities if ``None``).

    Returns
    -------
    dict
        ``{"capability", "quick", "benchmarks": {"<capability>.<name>": {"value", "unit",
        "baseline", "baseline_value", "ratio", "description"}}, "skipped": {name: reason},
        "machine": {...}, "versions": {...}}``.

    Raises
    ------
    ValueError
        If ``capability`` is not known.
    """
    from probrob.experiments.runner import versions

    known = list_benchmarks()
    if capability is not None and capability not in known:
        if capability in _IMPORT_ERRORS:
            raise ValueError(f"capability: the benchmarks of {capability!r} cannot be imported "
                             f"({_IMPORT_ERRORS[capability]})")
        raise ValueError(f"capability: unknown benchmark capability {capability!r}; "
                         f"known: {', '.join(known) or '(none)'}")
    caps = [capability] if capability is not None else list(known)
    todo = [(cap, name) for cap in caps for name in known[cap]]
    from tqdm.auto import tqdm

    doc = {"capability": capability, "quick": bool(quick), "benchmarks": {}, "skipped": {},
           "machine": machine_info(), "versions": versions()}
    for cap, name in tqdm(todo, desc="bench", unit="benchmark", disable=not progress,
                    file=sys.stderr, leave=False):
        key = f"{cap}.{name}"
        try:
            result = _REGISTRY[cap][name](quick)
        except (BenchmarkSkipped, ImportError) as exc:
            doc["skipped"][key] = str(exc)
            continue
        doc["benchmarks"][key] = result.as_dict()
    return doc


def bench_table(doc: dict) -> str:
    """Markdown table of a bench document: value, baseline and ratio per benchmark."""
    rows = ["| benchmark | probrob | baseline | baseline value | ratio |",
            "| --- | ---: | --- | ---: | ---: |"]
    for name, b in doc["benchmarks"].items():
        rows.append(f"| {name} | {b['value']:.4g} {b['unit']} | {b['baseline']} | "
                    f"{b['baseline_value']:.4g} {b['unit']} | {b['ratio']:.3g}x |")
    for name, why in doc.get("skipped", {}).items():
        rows.append(f"| {name} | skipped | {why} | | |")
    return "\n".join(rows) + "\n"
