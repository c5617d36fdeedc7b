"""``probrob bench arm``: LM IK of the IRB 120 against scipy's MINPACK LM, and the RGB-D SLAM
front end's tracking rate at 640x480 against the frame-to-frame VO baseline.

The benchmark functions live in :mod:`probrob.arm.bench` (they return
:class:`probrob.core.benchmarking.BenchmarkResult`); this module only registers them.
"""

from __future__ import annotations

from probrob.arm.bench import BENCHMARKS as IK_BENCHMARKS
from probrob.arm.slam.bench import BENCHMARKS as SLAM_BENCHMARKS
from probrob.bench.runner import register_benchmark

for _name, _fn in {**IK_BENCHMARKS, **SLAM_BENCHMARKS}.items():
    register_benchmark("arm", _name, _fn)


def _ik_vs_pybullet(quick: bool):
    """Warm-started MatrixErrorLM against pybullet's calculateInverseKinematics on the same URDF."""
    import os
    import statistics
    import time

    import numpy as np
    import pybullet as p

    from probrob.arm.ik import MatrixErrorLM
    from probrob.arm.trajectories import smooth_random_path
    from probrob.core.benchmarking import BenchmarkResult
    from probrob.core.se3 import as_rotation
    from probrob.geometry.dh import IRB120, forward_kinematics
    from probrob.sim.paths import worlds_dir

    q_path, targets = smooth_random_path(60 if quick else 300)
    solver = MatrixErrorLM(IRB120)
    client = p.connect(p.DIRECT)
    try:
        robot = p.loadURDF(str(worlds_dir() / "assets" / "irb120.urdf"), useFixedBase=True,
                           physicsClientId=client)
        joints = [j for j in range(p.getNumJoints(robot, physicsClientId=client))
                  if p.getJointInfo(robot, j, physicsClientId=client)[2] == p.JOINT_REVOLUTE]
        flange = p.getNumJoints(robot, physicsClientId=client) - 1
        poses = [(T[:3, 3].tolist(), as_rotation(T[:3, :3]).as_quat().tolist()) for T in targets]

        def pybullet_track():
            out = []
            for j, q in zip(joints, q_path[0]):
                p.resetJointState(robot, j, q, physicsClientId=client)
            for pos, quat in poses:
                q = p.calculateInverseKinematics(robot, flange, pos, quat, maxNumIterations=100,
                                                 residualThreshold=1e-9, physicsClientId=client)
                for j, qj in zip(joints, q):
                    p.resetJointState(robot, j, qj, physicsClientId=client)
                out.append(q)
            return np.array(out)

        def ours():
            return solver.solve_trajectory(targets, q_path[0])

        best, wall, cpu = {}, {"ours": [], "pybullet": []}, {"ours": [], "pybullet": []}
        load = os.getloadavg()[0]
        ours()                                                           # warm-up (numba's cache)
        for _ in range(1 if quick else 5):                               # interleaved, medians
            for name, fn in (("ours", ours), ("pybullet", pybullet_track)):
                t0, c0 = time.perf_counter(), time.process_time()
                res = fn()
                wall[name].append(time.perf_counter() - t0)
                cpu[name].append(time.process_time() - c0)
                best[name] = (1e3 * statistics.median(wall[name]) / len(targets), res)
        cpu_ms = {k: 1e3 * statistics.median(v) / len(targets) for k, v in cpu.items()}
        q_pb = best["pybullet"][1]
        err_pb = max(np.linalg.norm(forward_kinematics(IRB120, q)[:3, 3] - T[:3, 3])
                     for q, T in zip(q_pb, targets))
        err_ours = max(np.linalg.norm(forward_kinematics(IRB120, r.q)[:3, 3] - T[:3, 3])
                       for r, T in zip(best["ours"][1], targets))
    finally:
        p.disconnect(client)
    return BenchmarkResult(
        best["ours"][0], "ms", "pybullet.calculateInverseKinematics (100 iterations max), warm-started",
        best["pybullet"][0],
        f"warm-started MatrixErrorLM vs pybullet on the IRB 120 URDF, {len(targets)} targets, medians "
        f"of interleaved runs; CPU {cpu_ms['ours']:.3f} ms against {cpu_ms['pybullet']:.3f} ms; max "
        f"position error ours {1e3 * err_ours:.2g} mm, pybullet {1e3 * err_pb:.2g} mm; load average "
        f"{load:.1f} at the start")


register_benchmark("arm", "ik_warm_vs_pybullet", _ik_vs_pybullet)
