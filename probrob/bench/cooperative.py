"""``probrob bench cooperative``: one bidirectional ICP alignment of a 320x240 depth pair.

Wraps :mod:`probrob.cooperative.bench` (which stays free of this layer). The alignment is
reported in ms against its target of 20 Hz (50 ms), the alignment including both frames'
preparation against 50 Hz (20 ms), so the ratio is how many times faster than the target;
one iteration with projective association against the same iteration with a cKDTree
nearest-neighbour association; the frames and the iteration against the numpy kernels the
compiled loops replace; one alignment against Open3D's point-to-plane ICP (where installed).
"""

from __future__ import annotations

from functools import lru_cache

from probrob.bench.runner import BenchmarkResult, BenchmarkSkipped, register_benchmark

TARGET_MS = {"icp_alignment": 50.0, "icp_alignment_with_frames": 20.0}   # 20 Hz, 50 Hz


@lru_cache(maxsize=2)
def _icp_results(quick: bool) -> dict:
    """One run of :func:`bench_icp` per process and size, shared by its three entries."""
    from probrob.cooperative.bench import bench_icp

    size = (160, 120) if quick else (320, 240)
    return {r.name: r for r in bench_icp(repeat=3 if quick else 20, width=size[0], height=size[1])}


def _icp(quick: bool, which: str) -> BenchmarkResult:
    size = (160, 120) if quick else (320, 240)
    r = _icp_results(quick)[which]
    shape = f"{size[0]}x{size[1]} depth pair, {r.info['n_samples_per_image']} samples per image"
    if which == "icp_iteration":
        return BenchmarkResult(r.value, "ms", "cKDTree nearest-neighbour association", r.baseline,
                               f"one ICP iteration, projective association, {shape}")
    ms, target = 1e3 / r.value, TARGET_MS[which]
    return BenchmarkResult(ms, "ms", f"the {1e3 / target:.0f} Hz target ({target:.0f} ms)",
                           target, f"{which}: one bidirectional ICP alignment, {shape}")


for _name in ("icp_alignment", "icp_alignment_with_frames", "icp_iteration"):
    register_benchmark("cooperative", _name, lambda quick, _n=_name: _icp(quick, _n))


@lru_cache(maxsize=2)
def _compiled_results(quick: bool) -> dict:
    """One run of :func:`bench_compiled_kernels` per process and size, shared by its entries."""
    from probrob.cooperative.bench import bench_compiled_kernels

    size = (160, 120) if quick else (320, 240)
    return {r.name: r for r in bench_compiled_kernels(repeat=3 if quick else 15,
                                                      width=size[0], height=size[1])}


def _compiled(quick: bool, which: str) -> BenchmarkResult:
    size = (160, 120) if quick else (320, 240)
    r = _compiled_results(quick)[which]
    what = ("both DepthFrame.from_depth" if which == "frame_pair_preparation"
            else "one ICP iteration")
    return BenchmarkResult(r.value, "ms", "the numpy kernels (same results)", r.baseline,
                           f"{what}, compiled loops, {size[0]}x{size[1]} depth pair")


for _name in ("frame_pair_preparation", "icp_iteration_vs_numpy"):
    register_benchmark("cooperative", _name, lambda quick, _n=_name: _compiled(quick, _n))


def _open3d(quick: bool) -> BenchmarkResult:
    try:
        import open3d  # noqa: F401
    except ImportError:
        raise BenchmarkSkipped("open3d is not installed (pip install open3d: an optional "
                               "baseline, with wheels for some Pythons and platforms only)") from None
    from probrob.cooperative.bench import bench_open3d

    size = (160, 120) if quick else (320, 240)
    r = bench_open3d(repeat=3 if quick else 10, width=size[0], height=size[1])
    return BenchmarkResult(r.value, "ms", f"Open3D {r.info['open3d_version']} point-to-plane ICP "
                           "on every valid point, same start", r.baseline,
                           f"one bidirectional ICP alignment, {size[0]}x{size[1]} depth pair")


register_benchmark("cooperative", "icp_alignment_vs_open3d", _open3d)
