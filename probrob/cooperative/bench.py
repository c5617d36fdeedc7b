"""Benchmarks of the cooperative ICP, for ``probrob bench cooperative`` (not wired yet).

Each function returns :class:`BenchResult` records and neither prints nor asserts on time.

* :func:`bench_icp` -- one :class:`~probrob.cooperative.icp.BidirectionalICP` alignment of
  a 320 x 240 depth pair of the synthetic room (Kinect-like noise, holes) from a perturbed
  start, in Hz (target >= 20 Hz); the same with the back-projection and normals of both
  images included; and the time of one iteration (association in both directions + the
  Gauss-Newton step) against the same iteration with the correspondences found by a
  ``scipy.spatial.cKDTree`` nearest-neighbour search, measured in the same run.
"""

from __future__ import annotations


import numpy as np
from scipy.spatial import cKDTree

from probrob.core.benchmarking import NamedBenchResult as BenchResult
from probrob.core.benchmarking import interleaved_medians, median_seconds
from probrob.cooperative.frames import DepthFrame
from probrob.cooperative.icp import BidirectionalICP, Correspondences, ForwardICP, ICPResult
from probrob.cooperative.point_to_point import PointToPointICP
from probrob.cooperative.kernels import (bidirectional_weights, depth_mask, depth_to_points,
                                         kdtree_associate, normals_from_vertices,
                                         projective_associate, sample_pixels,
                                         smooth_inverse_depth)
from probrob.geometry.frames import offset_at_magnitude
from probrob.cooperative.synthetic import (TEAM_CAMERAS, add_depth_noise, default_room,
                                           intrinsics, look_at, punch_holes, render)
from probrob.cooperative.team import localize_team
from probrob.core.se3 import exp_se3, invert

__all__ = ["BenchResult", "synthetic_pair", "kdtree_correspondences", "bench_icp",
           "bench_compiled_kernels", "bench_open3d",
           "convergence_basin", "team_comparison"]


def synthetic_pair(width: int = 320, height: int = 240, seed: int = 0, noise: bool = True,
                   perturbation: tuple[float, ...] = (0.03, -0.02, 0.02, 0.02, -0.025, 0.015)):
    """Two views of :func:`~probrob.cooperative.synthetic.default_room`.

    Returns ``(view_a, view_b, M_ab_true, M_ab_init)``; with ``noise`` the depth images
    carry Kinect-like noise and 2 % holes. ``perturbation`` is the twist (m, rad) applied
    to the true pose for the initial guess.
    """
    scene = default_room()
    K = intrinsics(width, height)
    T_wa = look_at([-1.5, -0.5, 1.3], [2.0, 0.2, 0.6])
    T_wb = look_at([-1.0, -1.6, 1.1], [1.8, 0.0, 0.5])
    views = [render(scene, T, K, width, height) for T in (T_wa, T_wb)]
    if noise:
        rng = np.random.default_rng(seed)
        views = [type(v)(v.rgb, punch_holes(add_depth_noise(v.depth, rng), rng, 0.02), v.face,
                         v.T_world_camera, v.K) for v in views]
    M_true = invert(T_wa) @ T_wb
    return views[0], views[1], M_true, exp_se3(np.asarray(perturbation)) @ M_true


def kdtree_correspondences(icp: BidirectionalICP, frame_a: DepthFrame, frame_b: DepthFrame,
                           trees, M: np.ndarray, rng: np.random.Generator) -> Correspondences:
    """The correspondences of :meth:`BidirectionalICP.correspondences`, found by KD-tree search.

    ``trees`` is ``((tree_a, pixels_a), (tree_b, pixels_b))``: cKDTrees on the valid
    vertices of each frame and the flat pixels of their rows.
    """
    parts = []
    for src, dst, (tree, rows), T_ds, from_a in ((frame_a, frame_b, trees[1], invert(M), True),
                                                 (frame_b, frame_a, trees[0], M, False)):
        i = sample_pixels(src.valid, icp.n_samples, rng)
        x = np.take(src.vertices.reshape(-1, 3), i, axis=0) @ T_ds[:3, :3].T + T_ds[:3, 3]
        nx = np.take(src.normals.reshape(-1, 3), i, axis=0) @ T_ds[:3, :3].T
        j, d = kdtree_associate(x, nx, tree, rows, dst.normals, max_distance=icp.max_distance,
                                max_normal_angle_deg=icp.max_normal_angle_deg)
        ok = j >= 0
        s = np.take(src.vertices.reshape(-1, 3), i[ok], axis=0)
        t = np.take(dst.vertices.reshape(-1, 3), j[ok], axis=0)
        if from_a:          # sample p on a, match q on b, plane of b rotated into a
            p, q = s, t
            n = np.take(dst.normals.reshape(-1, 3), j[ok], axis=0) @ M[:3, :3].T
            xj = p
        else:               # sample q on b, match p on a, plane of a
            p, q = t, s
            n = np.take(dst.normals.reshape(-1, 3), j[ok], axis=0)
            xj = q @ M[:3, :3].T + M[:3, 3]
        w = bidirectional_weights(d[ok], p[:, 2], q[:, 2], icp.max_distance)
        parts.append(Correspondences(p, q, n, xj, w, len(i)))
    return Correspondences.concatenate(parts)


def _errors(T: np.ndarray | None, M_true: np.ndarray) -> tuple[float, float]:
    """(translation error in mm, rotation error in degrees) of T against M_true."""
    if T is None:
        return np.nan, np.nan
    E = invert(M_true) @ T
    c = np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)
    return 1e3 * float(np.linalg.norm(E[:3, 3])), float(np.degrees(np.arccos(c)))


def bench_icp(repeat: int = 20, seed: int = 0, width: int = 320, height: int = 240,
              icp: BidirectionalICP | None = None) -> list[BenchResult]:
    """Time the alignment of one depth pair and one iteration against a KD-tree baseline.

    Returns three results: ``icp_alignment`` (Hz, frames prepared; target 20 Hz),
    ``icp_alignment_with_frames`` (Hz, including :meth:`DepthFrame.from_depth` of both
    images; target 50 Hz) and ``icp_iteration`` (ms, projective association against KD-tree
    association, both followed by the same Gauss-Newton step; the KD-tree build, once per
    alignment, is in ``info``).
    """
    icp = BidirectionalICP() if icp is None else icp
    view_a, view_b, M_true, M0 = synthetic_pair(width, height, seed)
    K = view_a.K
    frames = [DepthFrame.from_depth(v.depth, K) for v in (view_a, view_b)]
    fa, fb = frames
    results: list[ICPResult] = []

    def align():
        results.append(icp.align(fa, fb, M0, rng=seed + len(results)))

    t_align = median_seconds(align, repeat)
    t_frames = median_seconds(lambda: [DepthFrame.from_depth(v.depth, K) for v in (view_a, view_b)],
                         repeat)
    last = results[-1]
    err_mm, err_deg = _errors(last.T, M_true)
    iters = [r.iterations for r in results]
    gen = np.random.default_rng(seed)

    def projective_iteration():
        c = icp.correspondences(fa, fb, M0, gen, icp.max_distance)
        return icp.update(c, M0)

    def build_trees():
        return tuple((cKDTree(f.vertices.reshape(-1, 3)[f.valid.reshape(-1)]),
                      np.flatnonzero(f.valid)) for f in frames)

    t_build = median_seconds(build_trees, max(3, repeat // 4), warmup=1)
    trees = build_trees()

    def kdtree_iteration():
        c = kdtree_correspondences(icp, fa, fb, trees, M0, gen)
        return icp.update(c, M0)

    per_iteration = t_align / max(float(np.median(iters)), 1.0)
    t_proj = median_seconds(projective_iteration, repeat * 3)
    t_kd = median_seconds(kdtree_iteration, repeat * 3)
    info = {"width": width, "height": height, "n_samples_per_image": icp.n_samples,
            "iterations_median": float(np.median(iters)), "converged": bool(last.converged),
            "translation_error_mm": err_mm, "rotation_error_deg": err_deg,
            "target_hz": 20.0}
    return [
        BenchResult("icp_alignment", 1.0 / t_align, "Hz", np.nan, "target 20 Hz",
                    (1.0 / t_align) / 20.0, dict(info, alignment_ms=1e3 * t_align)),
        BenchResult("icp_alignment_with_frames", 1.0 / (t_align + t_frames), "Hz", np.nan,
                    "target 50 Hz", (1.0 / (t_align + t_frames)) / 50.0,
                    dict(info, frames_ms=1e3 * t_frames)),
        BenchResult("icp_iteration", 1e3 * t_proj, "ms", 1e3 * t_kd,
                    "cKDTree nearest-neighbour association", t_kd / t_proj,
                    dict(info, kdtree_build_ms_per_alignment=1e3 * t_build,
                         alignment_ms_per_iteration=1e3 * per_iteration)),
    ]


def _numpy_frame(depth: np.ndarray, K: np.ndarray) -> DepthFrame:
    """:meth:`DepthFrame.from_depth` with the numpy kernels (the baseline of the compiled
    loops; the same frame bit for bit)."""
    smooth = smooth_inverse_depth(depth, depth_mask(depth, 0.1, 10.0), 5)
    V, has_point = depth_to_points(np.nan_to_num(smooth, nan=0.0), K, 0.1, 10.0)
    n, ok = normals_from_vertices(V, has_point, 0.05, 2)
    return DepthFrame(np.array(depth, dtype=np.float64), np.array(K, dtype=np.float64), V, n, ok)


def bench_compiled_kernels(repeat: int = 20, seed: int = 0, width: int = 320,
                           height: int = 240) -> list[BenchResult]:
    """The compiled loops against the numpy kernels they replace, interleaved in one run.

    Returns ``frame_pair_preparation`` (both :meth:`DepthFrame.from_depth`, ms, against the
    numpy back-projection and normals) and ``icp_iteration_vs_numpy`` (one iteration, ms,
    against the same iteration with
    :func:`~probrob.cooperative.kernels.projective_associate`).
    """
    view_a, view_b, _, M0 = synthetic_pair(width, height, seed)
    views = (view_a, view_b)
    compiled, numpy_icp = BidirectionalICP(), BidirectionalICP(associate=projective_associate)
    frames = [DepthFrame.from_depth(v.depth, v.K) for v in views]
    gens = [np.random.default_rng(seed), np.random.default_rng(seed)]

    def iteration(icp, gen):
        return icp.update(icp.correspondences(*frames, M0, gen, icp.max_distance), M0)

    pairs = {
        "frame_pair_preparation": (lambda: [DepthFrame.from_depth(v.depth, v.K) for v in views],
                                   lambda: [_numpy_frame(v.depth, v.K) for v in views]),
        "icp_iteration_vs_numpy": (lambda: iteration(compiled, gens[0]),
                                   lambda: iteration(numpy_icp, gens[1])),
    }
    info = {"width": width, "height": height, "n_samples_per_image": compiled.n_samples}
    out = []
    for name, (fast, slow) in pairs.items():
        t = interleaved_medians(fast, slow, repeat)
        out.append(BenchResult(name, 1e3 * t["wall"], "ms", 1e3 * t["baseline_wall"],
                               "numpy kernels", t["baseline_wall"] / t["wall"],
                               dict(info, cpu_ms=1e3 * t["cpu"],
                                    baseline_cpu_ms=1e3 * t["baseline_cpu"])))
    return out


def bench_open3d(repeat: int = 10, seed: int = 0, width: int = 320, height: int = 240
                 ) -> BenchResult:
    """:class:`BidirectionalICP` against Open3D's point-to-plane ICP on the same clouds.

    Open3D (``open3d.pipelines.registration.registration_icp`` with
    ``TransformationEstimationPointToPlane``) aligns every valid vertex of frame b to every
    valid vertex of frame a with a's normals, from the same start, the same final
    correspondence distance and at most the same number of iterations; its KD-tree search
    and build are inside its time. Raises ``ImportError`` where Open3D is not installed.
    """
    import open3d as o3d

    icp = BidirectionalICP()
    view_a, view_b, M_true, M0 = synthetic_pair(width, height, seed)
    fa, fb = (DepthFrame.from_depth(v.depth, v.K) for v in (view_a, view_b))

    def cloud(frame: DepthFrame):
        pc = o3d.geometry.PointCloud()
        pc.points = o3d.utility.Vector3dVector(frame.vertices[frame.valid])
        pc.normals = o3d.utility.Vector3dVector(frame.normals[frame.valid])
        return pc

    source, target = cloud(fb), cloud(fa)                       # x_a = M_ab x_b
    reg = o3d.pipelines.registration
    criteria = reg.ICPConvergenceCriteria(max_iteration=icp.max_iterations)
    results = []

    def open3d_icp():
        results.append(reg.registration_icp(source, target, icp.max_distance, M0,
                                            reg.TransformationEstimationPointToPlane(),
                                            criteria))

    t = interleaved_medians(lambda: icp.align(fa, fb, M0, rng=seed), open3d_icp, repeat)
    ours, theirs = t["wall"], t["baseline_wall"]
    own = icp.align(fa, fb, M0, rng=seed)
    err_mm, err_deg = _errors(own.T, M_true)
    o3d_mm, o3d_deg = _errors(np.asarray(results[-1].transformation), M_true)
    info = {"width": width, "height": height, "open3d_version": o3d.__version__,
            "open3d_points": [len(source.points), len(target.points)],
            "translation_error_mm": err_mm, "rotation_error_deg": err_deg,
            "open3d_translation_error_mm": o3d_mm, "open3d_rotation_error_deg": o3d_deg,
            "cpu_ms": 1e3 * t["cpu"], "baseline_cpu_ms": 1e3 * t["baseline_cpu"]}
    return BenchResult("icp_alignment_vs_open3d", 1e3 * ours, "ms", 1e3 * theirs,
                       "open3d point-to-plane ICP", theirs / ours, info)


def convergence_basin(magnitudes=((0.03, 2.0), (0.08, 5.0), (0.15, 10.0)), n_trials: int = 20,
                      seed: int = 0, width: int = 320, height: int = 240,
                      methods=(BidirectionalICP, ForwardICP, PointToPointICP)) -> list[dict]:
    """Success of each ICP variant from starts perturbed by (metres, degrees) ``magnitudes``.

    Each trial perturbs the true M_ab by a random translation of the given length and a
    rotation of the given angle about a random axis (the same starts for every method).
    A trial succeeds when the result has a pose within 5 mm and 0.2 degrees. Returns one
    record per (magnitude, method): successes, reasons, median errors of the runs that
    returned a pose, and median iterations.
    """
    view_a, view_b, M_true, _ = synthetic_pair(width, height, seed)
    fa, fb = (DepthFrame.from_depth(v.depth, v.K) for v in (view_a, view_b))
    rng = np.random.default_rng(seed)
    records = []
    for t_m, r_deg in magnitudes:
        starts = [offset_at_magnitude(M_true, t_m, np.deg2rad(r_deg), rng) for _ in range(n_trials)]
        for method in methods:
            results = [method().align(fa, fb, T0, rng=seed + k) for k, T0 in enumerate(starts)]
            errors = np.array([_errors(r.T, M_true) for r in results if r.T is not None])
            ok = int(np.sum((errors[:, 0] < 5.0) & (errors[:, 1] < 0.2))) if len(errors) else 0
            reasons: dict[str, int] = {}
            for r in results:
                reasons[r.reason.value] = reasons.get(r.reason.value, 0) + 1
            records.append({
                "method": method.__name__, "start_translation_m": t_m, "start_rotation_deg": r_deg,
                "trials": n_trials, "within_5mm_0.2deg": ok, "reasons": reasons,
                "median_translation_error_mm": float(np.median(errors[:, 0])) if len(errors)
                else np.nan,
                "median_rotation_error_deg": float(np.median(errors[:, 1])) if len(errors)
                else np.nan,
                "median_iterations": float(np.median([r.iterations for r in results]))})
    return records


def team_comparison(seeds=range(5), width: int = 320, height: int = 240) -> dict[str, dict]:
    """Errors of the robots' global poses (in robot 0's frame) for each refinement.

    The five-robot team of :data:`~probrob.cooperative.synthetic.TEAM_CAMERAS` (robot 4
    has no overlap), Kinect-like depth noise and 2 % holes drawn per seed. Returns, per
    method ("BidirectionalICP", "ForwardICP", "PointToPointICP", "RANSAC only"), the mean
    and max translation (mm) and rotation (deg) errors over robots and seeds, and the
    disconnected robots of each seed.
    """
    K = intrinsics(width, height)
    views = [render(default_room(), look_at(e, t), K, width, height) for e, t in TEAM_CAMERAS]
    out: dict[str, dict] = {}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        frames = [DepthFrame.from_depth(punch_holes(add_depth_noise(v.depth, rng), rng, 0.02), K)
                  for v in views]
        for icp in (BidirectionalICP(), ForwardICP(), PointToPointICP(), None):
            res = localize_team([v.rgb for v in views], frames, seed, icp=icp)
            rec = out.setdefault("RANSAC only" if icp is None else type(icp).__name__,
                                 {"errors": [], "disconnected": []})
            rec["disconnected"].append(res.poses.disconnected)
            for i, T in res.poses.poses.items():
                if i != 0:
                    E = invert(views[0].T_world_camera) @ views[i].T_world_camera
                    rec["errors"].append(_errors(T, E))
    for rec in out.values():
        e = np.array(rec.pop("errors"))
        rec.update(n=len(e), translation_error_mm_mean=float(e[:, 0].mean()),
                   translation_error_mm_max=float(e[:, 0].max()),
                   rotation_error_deg_mean=float(e[:, 1].mean()),
                   rotation_error_deg_max=float(e[:, 1].max()))
    return out
