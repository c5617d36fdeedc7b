"""One image through recognition, localisation and the fault indicators, for ``probrob bench recovery``.

``bench_image(quick) -> BenchmarkResult`` (the registry's signature) times
:func:`~probrob.recovery.observations.localise_observation` and
:func:`~probrob.recovery.planner.decide` (the indicators and the decision) on the first
images of synthetic scenes of the box (:mod:`probrob.recovery.synthetic`; no fault, blur,
a reflection, an occluder), against the same pipeline with the general kernels
(:func:`reference_kernels`: every view's confidences by numpy one view at a time, the
refinement's residuals through the general helpers with scipy's own forward-difference
Jacobian), interleaved in the same run. Both give the same hypotheses, poses and
decisions bit for bit; the bench checks it before timing. The median of the
repetitions is reported, with the CPU time per image beside it.

:func:`reference_kernels` is also what the tests hold the fast kernels against.
"""

from __future__ import annotations

import os
import statistics
import time
from contextlib import contextmanager
from typing import Callable

import numpy as np
from scipy.optimize._numdiff import approx_derivative

from probrob.core.benchmarking import BenchmarkResult
from probrob.recovery import pose as _pose
from probrob.recovery import recognition as _recognition
from probrob.recovery.indicators import Thresholds
from probrob.recovery.models import box
from probrob.recovery.observations import localise_observation
from probrob.recovery.planner import decide, Observation
from probrob.recovery.recognition import build_view_model
from probrob.recovery.synthetic import InjectedFault, SyntheticPerception, make_scene

__all__ = ["bench_image", "reference_kernels", "BENCHMARKS"]


def _no_first_pass(n_views, *args):
    """Leaves every view's first pass to :func:`probrob.recovery.recognition._match_view`
    (numpy, one view at a time), as before the compiled pass."""
    return [None] * n_views


class _GeneralResiduals:
    """``pose._residuals`` with scipy's "2-point" Jacobian: the refinement before its fast path."""

    def __init__(self, edge_points, K, views, points=None):
        self.args = (_MODEL[0], K, views, points)

    def __call__(self, x):
        return _pose._residuals(x, *self.args)

    def jacobian(self, x):
        return approx_derivative(self, x, method="2-point", f0=self(x))


_MODEL: list = [None]


@contextmanager
def reference_kernels(model):
    """Within the block, :mod:`probrob.recovery` uses the general kernels (module docstring)
    for ``model``'s refinement; not thread-safe (it rebinds two module attributes)."""
    saved = _recognition._first_pass, _pose.LineResiduals, _MODEL[0]
    _recognition._first_pass = _no_first_pass
    _pose.LineResiduals = _GeneralResiduals
    _MODEL[0] = model
    try:
        yield
    finally:
        _recognition._first_pass, _pose.LineResiduals, _MODEL[0] = saved


def _images(view_model, n_scenes: int):
    out = []
    for seed in range(n_scenes):
        for faults in ((), (InjectedFault.BLUR,), (InjectedFault.REFLECTION,), (InjectedFault.OCCLUSION,)):
            scene = make_scene(view_model, faults, rng=seed)
            out.append(SyntheticPerception(scene).capture(scene.initial_request()))
    return out


def _signature(loc, decision):
    T = None if loc.pose is None else loc.pose.T_camera_object.tobytes()
    return loc.status, loc.chosen, T, decision.reliable, decision.faults


def bench_image(quick: bool = False) -> BenchmarkResult:
    """Median time of one image through recognition and the indicators (module docstring)."""
    vm = build_view_model(box())
    images = _images(vm, 1 if quick else 2)
    thresholds = Thresholds()

    def one(o):
        loc = localise_observation(o, vm)
        return _signature(loc, decide(Observation(o.image, loc, o.context), thresholds))

    fast = [one(o) for o in images]                                     # warm-up (numba's cache)
    with reference_kernels(vm.model):
        ref = [one(o) for o in images]
    if fast != ref:
        raise AssertionError("recovery bench: the fast kernels changed a localisation or a decision")
    wall: dict[str, list[float]] = {"fast": [], "reference": []}
    cpu: dict[str, list[float]] = {"fast": [], "reference": []}
    load = os.getloadavg()[0]
    for _ in range(1 if quick else 5):                                  # interleaved A B A B
        for name in ("fast", "reference"):
            for o in images:
                w0, c0 = time.perf_counter(), time.process_time()
                if name == "fast":
                    one(o)
                else:
                    with reference_kernels(vm.model):
                        one(o)
                wall[name].append(time.perf_counter() - w0)
                cpu[name].append(time.process_time() - c0)
    med = {k: 1e3 * statistics.median(v) for k, v in wall.items()}
    med_cpu = {k: 1e3 * statistics.median(v) for k, v in cpu.items()}
    return BenchmarkResult(
        med["fast"], "ms", "the same pipeline with the general kernels (per-view numpy confidences, "
        "scipy's 2-point Jacobian through the general residuals)", med["reference"],
        f"one image (synthetic box scenes: none, blur, reflection, occlusion; {len(images)} images) through "
        f"recognition, localisation and the indicators; median per image, CPU {med_cpu['fast']:.0f} ms "
        f"against {med_cpu['reference']:.0f} ms; same decisions and poses bit for bit; load average "
        f"{load:.1f} at the start; target <= 250 ms")


#: name -> benchmark, for ``register_benchmark("recovery", name, fn)``.
BENCHMARKS: dict[str, Callable[[bool], BenchmarkResult]] = {"image_recognition_indicators": bench_image}
