"""The paper's four test motions as pure trajectories (joints and flange poses over time).

Sec. IV of *Eye-In-Hand Pose Estimation of Industrial Robots*, all
from the head-down configuration (the camera facing the base plate):

* **Move_lin** -- translation along each axis of the end-effector frame in turn, range
  +-0.1 m, 10 mm/s for the first 10 s, then 25 mm/s: 0 -> +0.1 m (10 s) -> -0.1 m (8 s)
  -> 0 (4 s) per axis, orientation fixed.
* **Move_rot** -- rotation of the end effector about the base frame's x, y and z axes in
  turn (through the TCP, which stays put), range +-314 mrad. The paper gives no speed;
  ``speed`` defaults to 0.1 rad/s.
* **Move_J** -- each joint in turn +-0.5 rad about the start (0 -> +0.5 -> -0.5 -> 0),
  at ``speed`` (default 0.1 rad/s; unspecified in the paper).
* **Move_rnd** -- random joint motion: a smooth seeded random path within the limits,
  clear of singularities (:func:`smooth_random_path`).

Cartesian motions are turned into joints by the warm-started IK, so the joint path is the
one a controller would follow; a target the IK cannot reach raises ``ValueError``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.arm.ik import LMSolver, MatrixErrorLM
from probrob.geometry.dh import IRB120, DHTable, forward_kinematics
from probrob.geometry.jacobian import geometric_jacobian

__all__ = ["Trajectory", "HEAD_DOWN_IRB120", "move_lin", "move_rot", "move_j", "move_rnd",
           "paper_scenarios", "smooth_random_path"]

#: IRB 120 head-down start: flange z (the camera's optical axis if mounted along it)
#: pointing straight down at (0.359, 0, 0.429) m, clear of the limits and singularities.
HEAD_DOWN_IRB120 = np.array([0.0, 0.2, 0.2, 0.0, np.pi / 2 - 0.4, 0.0])


@dataclass(frozen=True)
class Trajectory:
    """A test motion sampled at a fixed rate.

    Attributes
    ----------
    name : str
        ``"Move_lin"``, ``"Move_rot"``, ``"Move_J"`` or ``"Move_rnd"``.
    t : ndarray of shape (n,)
        Time (s).
    q : ndarray of shape (n, n_joints)
        Joints (rad), the encoders' ground truth.
    T_flange : ndarray of shape (n, 4, 4)
        Flange poses in the base frame (FK of ``q``).
    segment : ndarray of shape (n,), int
        Which axis is active: 0, 1, 2 for x, y, z (Move_lin: end-effector axes, Move_rot:
        base axes), the joint index for Move_J, -1 for Move_rnd.
    active : ndarray of shape (n,)
        Commanded motion of the active axis from the start of its segment (m for Move_lin,
        rad otherwise; 0 for Move_rnd): the ``active`` argument of
        :func:`probrob.arm.metrics.coupling_slopes`.
    """

    name: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    T_flange: NDArray[np.float64]
    segment: NDArray[np.int64]
    active: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.t.size)


def _profile(legs: list[tuple[float, float]], rate_hz: float) -> NDArray[np.float64]:
    """Piecewise-linear profile from 0 through the leg targets at the legs' speeds."""
    out, x = [np.zeros(1)], 0.0
    for target, speed in legs:
        n = max(1, int(round(abs(target - x) / speed * rate_hz)))
        out.append(np.linspace(x, target, n + 1)[1:])
        x = target
    return np.concatenate(out)


def _check(q_start, dh: DHTable, rate_hz: float) -> NDArray[np.float64]:
    q = dh.check_q(q_start, "q_start")
    if q.ndim != 1:
        raise ValueError(f"q_start: expected shape ({dh.n_joints},), got {q.shape}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz: expected a positive rate, got {rate_hz!r}")
    return q


def _from_poses(name, poses, segment, active, q_start, dh, solver, rate_hz) -> Trajectory:
    solver = MatrixErrorLM(dh) if solver is None else solver
    q = np.empty((len(poses), dh.n_joints))
    q_prev = q_start
    for k, T in enumerate(poses):                       # warm-started, stop at a failure
        res = solver.solve(T, q_prev, rng=k)
        if not res.success:
            raise ValueError(f"q_start: the {name} path leaves the reachable workspace "
                             f"(first unreachable sample {k}: {res.reason.value})")
        q[k] = q_prev = res.q
    return Trajectory(name, np.arange(len(q)) / rate_hz, q, forward_kinematics(dh, q),
                      np.asarray(segment, dtype=np.int64), np.asarray(active, dtype=np.float64))


def move_lin(q_start: ArrayLike = HEAD_DOWN_IRB120, dh: DHTable = IRB120, *,
             distance: float = 0.1, slow: float = 0.010, fast: float = 0.025,
             rate_hz: float = 30.0, solver: LMSolver | None = None) -> Trajectory:
    """Move_lin: +-``distance`` along the end-effector x, y, z axes in turn.

    Per axis: 0 -> +distance at ``slow`` m/s, -> -distance at ``fast``, -> 0 at ``fast``
    (the paper: 0.1 m, 10 mm/s for 10 s, then 25 mm/s).
    """
    q0 = _check(q_start, dh, rate_hz)
    T0 = forward_kinematics(dh, q0)
    s = _profile([(distance, slow), (-distance, fast), (0.0, fast)], rate_hz)
    poses, segment, active = [], [], []
    for axis in range(3):
        offsets = np.zeros((s.size, 3))
        offsets[:, axis] = s
        T = np.broadcast_to(T0, (s.size, 4, 4)).copy()
        T[:, :3, 3] = T0[:3, 3] + offsets @ T0[:3, :3].T            # along the EE axes
        poses.append(T)
        segment.append(np.full(s.size, axis))
        active.append(s)
    return _from_poses("Move_lin", np.concatenate(poses), np.concatenate(segment),
                       np.concatenate(active), q0, dh, solver, rate_hz)


def move_rot(q_start: ArrayLike = HEAD_DOWN_IRB120, dh: DHTable = IRB120, *,
             angle: float = 0.314, speed: float = 0.1, rate_hz: float = 30.0,
             solver: LMSolver | None = None) -> Trajectory:
    """Move_rot: +-``angle`` about the base x, y, z axes in turn, the TCP fixed."""
    q0 = _check(q_start, dh, rate_hz)
    T0 = forward_kinematics(dh, q0)
    a = _profile([(angle, speed), (-angle, speed), (0.0, speed)], rate_hz)
    poses, segment, active = [], [], []
    for axis in range(3):
        rotvec = np.zeros((a.size, 3))
        rotvec[:, axis] = a
        T = np.broadcast_to(T0, (a.size, 4, 4)).copy()
        T[:, :3, :3] = Rotation.from_rotvec(rotvec).as_matrix() @ T0[:3, :3]   # base axes
        poses.append(T)
        segment.append(np.full(a.size, axis))
        active.append(a)
    return _from_poses("Move_rot", np.concatenate(poses), np.concatenate(segment),
                       np.concatenate(active), q0, dh, solver, rate_hz)


def move_j(q_start: ArrayLike = HEAD_DOWN_IRB120, dh: DHTable = IRB120, *,
           amplitude: float = 0.5, speed: float = 0.1, rate_hz: float = 30.0) -> Trajectory:
    """Move_J: each joint in turn 0 -> +amplitude -> -amplitude -> 0 about ``q_start``."""
    q0 = _check(q_start, dh, rate_hz)
    a = _profile([(amplitude, speed), (-amplitude, speed), (0.0, speed)], rate_hz)
    qs, segment, active = [], [], []
    for j in range(dh.n_joints):
        q = np.broadcast_to(q0, (a.size, dh.n_joints)).copy()
        q[:, j] += a
        qs.append(q)
        segment.append(np.full(a.size, j))
        active.append(a)
    q = np.concatenate(qs)
    if not np.all((q >= dh.lower) & (q <= dh.upper)):
        raise ValueError("q_start: Move_J would leave the joint limits from this start")
    return Trajectory("Move_J", np.arange(len(q)) / rate_hz, q, forward_kinematics(dh, q),
                      np.concatenate(segment).astype(np.int64), np.concatenate(active))


def move_rnd(duration: float = 60.0, dh: DHTable = IRB120, *, rate_hz: float = 30.0,
             seed: int = 0) -> Trajectory:
    """Move_rnd: a smooth random joint path (seeded), within the limits, clear of singularities."""
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: expected a positive duration, got {duration!r}")
    n = max(2, int(round(duration * rate_hz)))
    q, T = smooth_random_path(n, rate_hz, seed, dh)
    return Trajectory("Move_rnd", np.arange(n) / rate_hz, q, T, np.full(n, -1, dtype=np.int64),
                      np.zeros(n))


def smooth_random_path(n_steps: int = 300, rate_hz: float = 30.0, seed: int = 0,
                        dh: DHTable = IRB120, min_singular_value: float = 0.02
                        ) -> tuple[np.ndarray, np.ndarray]:
    """A smooth random joint path within the limits, clear of singularities, and its poses.

    q_k = centre + amplitude * sin(2 pi f t_k + phase) per joint, with frequencies of
    0.05-0.2 Hz and amplitudes up to 0.5 rad (peak joint speeds up to ~0.6 rad/s). Paths
    are drawn again (from the same seeded generator) until the smallest singular value of
    the geometric Jacobian stays above ``min_singular_value`` all along: through a
    singularity (for the IRB 120 the elbow at q3 = -atan(302/70) = -1.343 rad, the wrist at
    q5 = 0, the shoulder with the wrist centre on axis 1) two IK branches meet and a warm
    start may change branch.

    Returns
    -------
    q : ndarray of shape (n_steps, n_joints)
    targets : ndarray of shape (n_steps, 4, 4)
    """
    rng = np.random.default_rng(seed)
    n = dh.n_joints
    lo, hi = np.maximum(dh.lower, -2.0), np.minimum(dh.upper, 2.0)
    amplitude = np.minimum(0.5, 0.45 * (hi - lo))
    t = np.arange(n_steps) / rate_hz
    for _ in range(200):
        centre = rng.uniform(lo + amplitude, hi - amplitude)
        freq = rng.uniform(0.05, 0.2, n)
        phase = rng.uniform(0, 2 * np.pi, n)
        q = centre + amplitude * np.sin(2 * np.pi * np.outer(t, freq) + phase)
        sigma = np.linalg.svd(geometric_jacobian(dh, q), compute_uv=False)[:, -1]
        if sigma.min() > min_singular_value:
            return q, forward_kinematics(dh, q)
    raise ValueError(f"min_singular_value: no path of 200 draws stays above "
                     f"{min_singular_value}")


def paper_scenarios(q_start: ArrayLike = HEAD_DOWN_IRB120, dh: DHTable = IRB120, *,
                    rate_hz: float = 30.0, seed: int = 0) -> dict[str, Trajectory]:
    """The four motions of Table I's columns, in the paper's order."""
    return {"Move_lin": move_lin(q_start, dh, rate_hz=rate_hz),
            "Move_rot": move_rot(q_start, dh, rate_hz=rate_hz),
            "Move_J": move_j(q_start, dh, rate_hz=rate_hz),
            "Move_rnd": move_rnd(dh=dh, rate_hz=rate_hz, seed=seed)}
