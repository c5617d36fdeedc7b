"""Tracking rate of the SLAM front end at 640 x 480, for ``probrob bench arm``.

``bench_tracking(quick) -> BenchmarkResult`` (the registry's signature) runs
:class:`~probrob.arm.slam.tracker.RGBDSlam` over a synthetic 640 x 480 RGB-D sequence
(:class:`~probrob.arm.slam.synthetic.PlanarScene`: a textured plane with the ChArUco board,
Kinect v2-like intrinsics scaled to VGA, fx = 456.25, 2 mm per frame at 0.45 m) and reports
the time per frame of the whole front end, single-threaded: ORB, local-map matching,
PnP-RANSAC, RGB-D pose refinement, keyframes and local BA (ORB-SLAM runs the last two in
a separate thread; the description gives the rate without them too). The baseline is the
frame-to-frame VO (:class:`~probrob.arm.slam.vo.FrameToFrameVO`) on the same frames, in
the same run; ORB detection alone is in the description. The issue's target is >= 30 Hz
(<= 33.3 ms per frame) on the 2-core machine. The frames are synthetic so that the
capability layer needs no PyBullet; ``frames`` takes rendered ones instead (for example
from ``ArmCellScenario(camera="flange_rgbd_vga")``).
"""

from __future__ import annotations

import os
import time
from typing import Callable, Sequence

import numpy as np

from probrob.arm.charuco import CharucoSpec
from probrob.arm.slam.features import OrbExtractor
from probrob.arm.slam.rgbd import RGBDFrame
from probrob.arm.slam.synthetic import PlanarScene, look_down_path
from probrob.arm.slam.tracker import RGBDSlam
from probrob.arm.slam.vo import FrameToFrameVO
from probrob.core.benchmarking import BenchmarkResult
from probrob.core.se3 import invert

__all__ = ["bench_tracking", "vga_sequence", "BENCHMARKS"]

#: Kinect v2 depth intrinsics (512 x 424, fx = fy = 365) scaled by 1.25 to 640 x 480.
K_VGA = np.array([[456.25, 0.0, 319.5], [0.0, 456.25, 239.5], [0.0, 0.0, 1.0]])


def vga_sequence(n_frames: int, seed: int = 0) -> tuple[list[RGBDFrame], np.ndarray, np.ndarray]:
    """(frames, true T_world_camera (n, 4, 4), T_world_board) of the synthetic VGA sequence."""
    spec = CharucoSpec()
    scene = PlanarScene(spec, seed=seed)
    poses = look_down_path(n_frames)
    frames = [scene.render(T, K_VGA, (640, 480), rng=seed * 100003 + i) for i, T in enumerate(poses)]
    return frames, poses, scene.T_world_board


def bench_tracking(quick: bool = False, frames: Sequence[RGBDFrame] | None = None,
                   T_base_board: np.ndarray | None = None, board: CharucoSpec | None = None,
                   truth: np.ndarray | None = None) -> BenchmarkResult:
    """Time per 640 x 480 frame of RGBDSlam (whole front end) against the VO baseline.

    Parameters
    ----------
    quick : bool
        20 frames and one pass (else 60 frames, best of 3 passes).
    frames, T_base_board, board, truth : optional
        Rendered frames, the board's pose and layout and the true camera poses (for the
        error in the description) instead of the synthetic sequence.
    """
    if frames is None:
        frames, truth, T_base_board = vga_sequence(20 if quick else 60)
        board = CharucoSpec()
    if T_base_board is None or board is None:
        raise ValueError("T_base_board, board: expected both with frames")
    repeat = 1 if quick else 3
    orb = OrbExtractor(1000)

    cpu: dict[str, float] = {}

    def run(make: Callable[[], object], name: str) -> tuple[float, object]:
        best, tracker = np.inf, None
        for _ in range(repeat):
            tracker = make()
            t0, c0 = time.perf_counter(), time.process_time()
            for f in frames:
                tracker.track(f)
            best = min(best, time.perf_counter() - t0)
            cpu[name] = min(cpu.get(name, np.inf), time.process_time() - c0)
        return 1e3 * best / len(frames), tracker

    load = os.getloadavg()[0]
    slam_ms, slam = run(lambda: RGBDSlam(board, T_base_board), "slam")
    vo_ms, _ = run(lambda: FrameToFrameVO(board, T_base_board), "vo")
    greys = [f.gray for f in frames]
    t0 = time.perf_counter()
    for g in greys:
        orb(g)
    orb_ms = 1e3 * (time.perf_counter() - t0) / len(frames)
    mapping_ms = 1e3 * slam.mapping_s_ / len(frames)
    ok = np.mean([r.ok for r in slam.trajectory_])
    err = ""
    if truth is not None:
        E = invert(np.asarray(truth)) @ slam.trajectory()
        err = f", max position error {1e3 * np.nanmax(np.linalg.norm(E[:, :3, 3], axis=1)):.1f} mm"
    return BenchmarkResult(
        slam_ms, "ms", "frame-to-frame RGB-D VO (no map), same frames", vo_ms,
        f"RGBDSlam per 640x480 frame, whole front end single-threaded = "
        f"{1e3 / slam_ms:.0f} Hz (target >= 30 Hz); without keyframes/local BA "
        f"{slam_ms - mapping_ms:.1f} ms = {1e3 / (slam_ms - mapping_ms):.0f} Hz; ORB alone "
        f"{orb_ms:.1f} ms; {len(frames)} frames, {len(slam.map_.keyframes)} keyframes, "
        f"{ok:.0%} tracked{err}; CPU time (all threads) {1e3 * cpu['slam'] / len(frames):.1f} ms per frame, "
        f"VO {1e3 * cpu['vo'] / len(frames):.1f} ms; load average {load:.1f} at the start")


#: name -> benchmark, for ``register_benchmark("arm", name, fn)``.
BENCHMARKS: dict[str, Callable[[bool], BenchmarkResult]] = {"slam_tracking_vga": bench_tracking}
