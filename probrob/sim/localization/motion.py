"""The robot's elementary moves executed in PyBullet with actuator noise, and T sampled from them.

Poses are ``(x, y, heading)`` in the map frame of the grid (world ``x, y`` minus
``grid_origin_m``; heading in radians, counter-clockwise from +x).

A forward move goes one cell along the grid heading nearest to the robot's heading
(``forward_m``, or ``forward_diagonal_m`` on a diagonal heading), with the noise of
:class:`~probrob.sim.localization.config.ActuatorNoise`::

    D' = D (1 + e_D)               e_D ~ N(0, forward_std_frac)   (or U(0, slip_max) D on a slip)
    delta ~ N(0, heading_drift)    the rotation during the move
    p' = p + D' u(theta + delta / 2) + e_L u(theta + pi / 2),   e_L ~ N(0, lateral_std_m)
    theta' = theta + delta

The world's collision shapes stop the move: three rays (the base's centre line and its two
sides, 0.18 m to either side, at chassis height) are cast along the displacement with
``rayTestBatch``; the move ends ``clearance_m`` before the first hit (the robot bumps).
Turns happen on the spot (no collision check).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from probrob.core.seeding import RNGLike, as_generator
from probrob.localization import ACTIONS, Action
from probrob.localization.states import nearest_states
from probrob.sim.localization.config import LocalizationConfig, read_localization_config

_RAY_HEIGHT_M = 0.15          # chassis height of the mobile base (its box spans 0.08..0.24 m)
_HALF_WIDTH_M = 0.18          # half the chassis width: the side rays
_PARK = (0.0, 0.0, -100.0)    # where the robot waits while the rays are cast


@dataclass(frozen=True, eq=False)
class PyBulletExecutor:
    """Executes the robot's moves from continuous poses, in the world's collision geometry.

    Build it with :meth:`from_world`. Parameters as the keys of ``[localization]``.
    """

    world: Any
    config: LocalizationConfig

    @classmethod
    def from_world(cls, world: Any) -> "PyBulletExecutor":
        return cls(world, read_localization_config(world.spec))

    @property
    def robot(self) -> Any:
        return self.world.robot(self.config.robot)

    def execute(self, poses: ArrayLike, actions: Any, rng: RNGLike = None) -> NDArray[np.float64]:
        """The poses after executing ``actions[i]`` from ``poses[i]``.

        Parameters
        ----------
        poses : array_like of shape (n, 3) or (3,)
            ``(x, y, heading)`` in the map frame.
        actions : Action, str, or sequence of them, or ndarray of int (indices into ACTIONS)
        rng : seed or Generator
            Actuator noise.

        Returns
        -------
        ndarray of shape (n, 3) (or (3,) for a single pose); headings wrapped to [0, 2 pi).
        The robot is left where it was.
        """
        P = np.asarray(poses, dtype=np.float64)
        single = P.shape == (3,)
        P = np.atleast_2d(P)
        if P.ndim != 2 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
            raise ValueError(f"poses: expected finite poses of shape (n, 3), got {np.shape(poses)}")
        ai = _action_indices(actions, P.shape[0])
        gen = as_generator(rng)
        c, n = self.config, self.config.actuator_noise
        m = P.shape[0]
        e = gen.standard_normal((m, 4))          # distance, heading drift, lateral, turn
        u = gen.random((m, 3))                   # slip?, slip amount, under/over turn
        out = P.copy()
        theta = P[:, 2]
        # forward
        k = np.round(theta / (np.pi / 4)).astype(np.int64) % 8
        D = np.where(k % 2 == 0, c.forward_m, c.forward_diagonal_m)
        slip = u[:, 0] < n.slip_probability
        D = np.where(slip, D * n.slip_max_fraction * u[:, 1], D * (1 + n.forward_std_frac * e[:, 0]))
        D = np.maximum(D, 0.0)
        delta = np.deg2rad(n.heading_drift_std_deg) * e[:, 1]
        along = theta + delta / 2
        disp = D[:, None] * np.c_[np.cos(along), np.sin(along)] \
            + (n.lateral_std_m * e[:, 2])[:, None] * np.c_[-np.sin(theta), np.cos(theta)]
        fwd = ai == ACTIONS.index(Action.FORWARD)
        if np.any(fwd):
            disp_f = self._stop_at_obstacles(P[fwd, :2], disp[fwd])
            out[fwd, :2] = P[fwd, :2] + disp_f
            out[fwd, 2] = theta[fwd] + delta[fwd]
        # turns
        turn = ~fwd
        sign = np.where(ai == ACTIONS.index(Action.TURN_LEFT), 1.0, -1.0)
        factor = np.where(u[:, 2] < n.under_turn_probability, 0.0,
                          np.where(u[:, 2] < n.under_turn_probability + n.over_turn_probability, 2.0, 1.0))
        angle = sign * (factor * np.deg2rad(c.turn_deg) * (1 + n.turn_std_frac * e[:, 3])
                        + (factor > 0) * np.deg2rad(n.turn_std_deg) * gen.standard_normal(m))
        out[turn, 2] = theta[turn] + angle[turn]
        out[:, 2] = np.mod(out[:, 2], 2 * np.pi)
        return out[0] if single else out

    def _stop_at_obstacles(self, start: NDArray, disp: NDArray) -> NDArray:
        """Shorten each displacement so that the base stops ``clearance_m`` before a hit."""
        c = self.config
        length = np.linalg.norm(disp, axis=1)
        u = np.divide(disp, length[:, None], out=np.zeros_like(disp), where=length[:, None] > 0)
        normal = np.c_[-u[:, 1], u[:, 0]]
        origin = np.asarray(c.grid_origin_m)
        ray_len = length + c.clearance_m
        froms, tos = [], []
        for side in (-1.0, 0.0, 1.0):
            a = start + origin + side * _HALF_WIDTH_M * normal
            b = a + ray_len[:, None] * u
            froms.append(a)
            tos.append(b)
        z = np.full((3 * len(start), 1), _RAY_HEIGHT_M)
        froms = np.hstack([np.vstack(froms), z])
        tos = np.hstack([np.vstack(tos), z])
        robot = self.robot
        saved = robot.base_pose
        robot.set_base_pose(np.array([[1, 0, 0, _PARK[0]], [0, 1, 0, _PARK[1]],
                                      [0, 0, 1, _PARK[2]], [0, 0, 0, 1.0]]))
        try:
            fractions = np.ones(len(froms))
            for i in range(0, len(froms), p.MAX_RAY_INTERSECTION_BATCH_SIZE):
                hits = p.rayTestBatch(froms[i:i + p.MAX_RAY_INTERSECTION_BATCH_SIZE].tolist(),
                                      tos[i:i + p.MAX_RAY_INTERSECTION_BATCH_SIZE].tolist(),
                                      physicsClientId=self.world.client)
                fractions[i:i + len(hits)] = [h[2] if h[0] >= 0 else 1.0 for h in hits]
        finally:
            robot.set_base_pose(saved)
        f = fractions.reshape(3, -1).min(axis=0)
        travel = np.clip(f * ray_len - c.clearance_m, 0.0, length)
        return u * travel[:, None]


def _action_indices(actions: Any, n: int) -> NDArray[np.int64]:
    if isinstance(actions, (Action, str)):
        return np.full(n, ACTIONS.index(Action.parse(actions, "actions")), dtype=np.int64)
    arr = np.asarray(actions)
    if arr.dtype.kind in "iu":
        ai = arr.astype(np.int64).reshape(-1)
        if ai.size and (ai.min() < 0 or ai.max() >= len(ACTIONS)):
            raise ValueError(f"actions: expected indices into ACTIONS in [0, {len(ACTIONS)})")
    else:
        ai = np.array([ACTIONS.index(Action.parse(a, "actions")) for a in arr.reshape(-1)],
                      dtype=np.int64)
    if ai.shape != (n,):
        raise ValueError(f"actions: expected {n} actions, got {ai.shape[0]}")
    return ai


def sample_transitions(world: Any, n_per_state_action: int, rng: RNGLike = None
                       ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Executed moves ``(s, a, s_next)`` from every state and action, for T.

    Each execution starts at the state's centre plus a test-base offset (where the scenario
    puts the robot), is executed by :class:`PyBulletExecutor` and discretised to the nearest
    state. Pass the result to :func:`probrob.localization.estimate_transitions`.

    Parameters
    ----------
    world : World or LocalizationScenario
        A world with a ``[localization]`` table (or a scenario, whose world is used).
    n_per_state_action : int
    rng : seed or Generator

    Returns
    -------
    s, a, s_next : ndarray of int of shape (n_states * n_actions * n_per_state_action,)
        ``a`` indexes :data:`probrob.localization.ACTIONS`.
    """
    world = getattr(world, "world", world)
    if isinstance(n_per_state_action, bool) or not isinstance(n_per_state_action, (int, np.integer)) \
            or n_per_state_action < 1:
        raise ValueError(f"n_per_state_action: expected a positive integer, got {n_per_state_action!r}")
    gen = as_generator(rng)
    executor = PyBulletExecutor.from_world(world)
    space = executor.config.state_space()
    action_ids = np.array([ACTIONS.index(a) for a in executor.config.actions], dtype=np.int64)
    n = space.n_states
    s = np.tile(np.repeat(np.arange(n), n_per_state_action), action_ids.size)
    a = np.repeat(action_ids, n * n_per_state_action)
    start = space.centers[s] + executor.config.test_base.draw(s.size, gen)
    end = executor.execute(start, a, gen)
    return s, a, nearest_states(space, end)
