"""The eye-in-hand arm scenario: the arm (the IRB 120, or an xArm 6 or KUKA iiwa from
``pybullet_data``) follows one of the paper's test motions and the flange camera renders
an RGB-D frame at every step.

The world file's ``[arm_cell]`` table (``worlds/arm_cell.toml``) names the robot, its DH
table (``dh``: a key of :data:`probrob.geometry.dh.DH_TABLES`, ``"irb120"`` by default; the
URDF's flange link ``flange_link`` must be that table's flange frame and the world's base
frame its frame 0; ``worlds/arm_cell_xarm6.toml``, ``worlds/arm_cell_iiwa.toml``), the
flange camera, the ChArUco board body and its layout, the start joints and the sample
rate. The episode::

    scenario = ArmCellScenario("arm_cell", trajectory="move_lin", n_steps=60, stride=3)
    frame, info = scenario.reset(seed=0)           # RGBDFrame (rgb, depth, K)
    for t in range(scenario.n_steps):
        dt, frame, info = scenario.step()          # control: the time step dt (s)
    info["truth"]                                   # the encoders' joints, shape (n_joints,)
    info["T_base_camera"]                           # the true camera pose, shape (4, 4)

* Joints are set kinematically (``resetJointState``) along the
  :mod:`probrob.arm.trajectories` motion, one sample every ``stride`` samples.
* **control** is the time step dt = stride / rate_hz (s): what
  :class:`~probrob.arm.kalman.JointKalmanFilter` predicts with. No commanded joint
  velocities are given: in this simulation they would equal the encoders' truth.
* **observation** is a :class:`probrob.arm.slam.RGBDFrame`: camera noise (pixel and depth)
  from the camera's own stream, seeded by ``reset(seed)``; same seed, same frames.
* ``info["truth"]`` (joints) and ``info["T_base_camera"]``, ``info["T_base_flange"]``
  (true poses) are the ground truth; the runner keeps ``info`` from the estimators.

A realistic camera (``[cameras.sensor]``, ``worlds/arm_cell_realistic.toml``) renders
through the Kinect v2 model of :mod:`probrob.sim.rgbd_sensor`, and each ``reset(seed)``
draws the run's calibration errors: the K and the T_flange_camera the estimators are
told carry its intrinsics and hand-eye errors, and T_base_board a board-pose error (the
manually measured marker pose of the paper's sec. V-C) with ``board_pose_std_m`` per axis
and ``board_pose_std_deg`` per rotation axis of ``[arm_cell]``. The renders use the truth.

What an estimator may know (calibration, not truth): :attr:`ArmCellScenario.board`,
:attr:`T_base_board`, :attr:`T_flange_camera`, :attr:`K`, :attr:`dh` and
:attr:`q_ik_seed` (the world file's ``q_ik_seed``: a nominal posture for the first IK solve,
None for the middle of the joint ranges; a 7-joint arm's elbow angle is not in the camera
pose, so the first solve must be told which of the self-motion's postures to start from).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from probrob.arm.charuco import CharucoSpec
from probrob.arm.slam.rgbd import RGBDFrame
from probrob.arm.trajectories import Trajectory, move_j, move_lin, move_rnd, move_rot
from probrob.geometry.dh import DH_TABLES, forward_kinematics
from probrob.sim.scenario import ScenarioBase, check_count, setting, table_errors
from probrob.sim.rgbd_sensor import offset_transform
from probrob.sim.schema import world_error
from probrob.sim.transforms import invert_pose

__all__ = ["ArmCellScenario", "ArmCellConfig", "TRAJECTORIES"]

@dataclass(frozen=True, kw_only=True)
class ArmCellConfig:
    """The checked ``[arm_cell]`` table (keys as the fields; see the module docstring)."""

    robot: str = setting("str", "irb120")
    dh: str = setting("str", "irb120", choices=tuple(DH_TABLES))
    flange_link: str = setting("str", "flange")
    camera: str = setting("str", "flange_rgbd")
    board_body: str = setting("str", "charuco_board")
    board_squares: tuple[float, float] = setting("vector", (7, 5), length=2)
    board_square_length_m: float = setting("float", 0.04, minimum=0.0)
    board_marker_length_m: float = setting("float", 0.03, minimum=0.0)
    board_dictionary: str = setting("str", "DICT_5X5_100")
    q_start: tuple[float, ...] | None = setting("vector", None, length=(6, 7))
    q_ik_seed: tuple[float, ...] | None = setting("vector", None, length=(6, 7))
    rate_hz: float = setting("float", 30.0, minimum=1e-3)
    board_pose_std_m: float = setting("float", 0.0, minimum=0.0)
    board_pose_std_deg: float = setting("float", 0.0, minimum=0.0)


#: The paper's four motions by keyword.
TRAJECTORIES = ("move_lin", "move_rot", "move_j", "move_rnd")


class ArmCellScenario(ScenarioBase):
    """Episodes of the eye-in-hand cell rendered in PyBullet.

    Parameters
    ----------
    world : str or path-like, default "arm_cell"
        A world name or a world file with an ``[arm_cell]`` table.
    trajectory : {"move_lin", "move_rot", "move_j", "move_rnd"}
        The paper's test motion (:mod:`probrob.arm.trajectories`).
    n_steps : int, optional
        Steps per episode after the reset frame (default: the whole motion).
    stride : int
        Use every ``stride``-th sample of the motion (rate_hz / stride frames per second).
    camera : str, optional
        Another camera of the world (``"flange_rgbd_vga"``: 640 x 480).
    duration_s : float
        Length of Move_rnd (s).
    trajectory_seed : int
        Seed of Move_rnd's random path (the motion, not the episode's noise).
    rnd_scale : float
        Move_rnd is :func:`probrob.arm.trajectories.move_rnd`'s path moved to start at
        ``q_start`` (head-down: the board in view) with its excursions scaled by this.
    gui : bool

    Attributes
    ----------
    name : str
        ``"arm_cell"``.
    trajectory : Trajectory
    dh : DHTable
    board : CharucoSpec
    T_base_board, T_flange_camera : ndarray of shape (4, 4)
        Calibrations: the board in the base frame, the camera on the flange.
    K : ndarray of shape (3, 3)
    dt : float
        Time between steps (s).
    config : ArmCellConfig
        The checked ``[arm_cell]`` table.
    world : World
    """

    name = table = "arm_cell"
    config_class = ArmCellConfig

    def __init__(self, world: str | os.PathLike = "arm_cell", trajectory: str = "move_lin",
                 n_steps: int | None = None, *, stride: int = 1, camera: str | None = None,
                 duration_s: float = 20.0, trajectory_seed: int = 0, rnd_scale: float = 0.5,
                 gui: bool = False) -> None:
        if trajectory not in TRAJECTORIES:
            raise ValueError(f"trajectory: expected one of {TRAJECTORIES}, got {trajectory!r}")
        stride = check_count("stride", stride, 1)
        n_steps = check_count("n_steps", n_steps, 0, optional=True)
        spec = self._load(world)
        cfg, path = self.config, spec.path
        self.dh = DH_TABLES[cfg.dh]
        self.flange_link = cfg.flange_link
        self.rate_hz = cfg.rate_hz
        self.stride = stride
        self.dt = self.stride / self.rate_hz
        with table_errors(path, "arm_cell"):
            sx, sy = (int(v) for v in cfg.board_squares)
            self.board = CharucoSpec(sx, sy, cfg.board_square_length_m,
                                     cfg.board_marker_length_m, cfg.board_dictionary)
        if cfg.q_start is None and cfg.dh != "irb120":
            raise world_error(path, "arm_cell.q_start", f"expected the start joints of "
                                                        f"{self.dh.name} (the board in view)")
        q_start = cfg.q_start if cfg.q_start is not None else \
            (0.0, 0.2, 0.2, 0.0, np.pi / 2 - 0.4, 0.0)
        if len(q_start) != self.dh.n_joints:
            raise world_error(path, "arm_cell.q_start", f"expected {self.dh.n_joints} joints "
                                                        f"for {self.dh.name}, got {len(q_start)}")
        self.q_start = np.array(q_start, dtype=np.float64)
        # the IK's first guess (a redundant arm's elbow angle is invisible to the camera)
        seed_q = cfg.q_ik_seed
        if seed_q is not None and len(seed_q) != self.dh.n_joints:
            raise world_error(path, "arm_cell.q_ik_seed", f"expected {self.dh.n_joints} "
                                                          f"joints, got {len(seed_q)}")
        self.q_ik_seed = None if seed_q is None else np.array(seed_q, dtype=np.float64)
        if not (np.isfinite(rnd_scale) and 0 < rnd_scale <= 1):
            raise ValueError(f"rnd_scale: expected a number in (0, 1], got {rnd_scale!r}")
        self.rnd_scale = float(rnd_scale)
        self.trajectory = self._trajectory(trajectory, duration_s, trajectory_seed)
        n_available = (len(self.trajectory) - 1) // self.stride
        self.n_steps = n_available if n_steps is None else n_steps
        if self.n_steps > n_available:
            raise ValueError(f"n_steps: expected at most {n_available} steps of {trajectory} "
                             f"at stride {self.stride}, got {n_steps}")
        self._open_world(spec, gui=gui, setup=lambda: self._setup(cfg, path, camera))

    def _trajectory(self, name: str, duration_s: float, seed: int) -> Trajectory:
        if name == "move_lin":
            return move_lin(self.q_start, self.dh, rate_hz=self.rate_hz)
        if name == "move_rot":
            return move_rot(self.q_start, self.dh, rate_hz=self.rate_hz)
        if name == "move_j":
            return move_j(self.q_start, self.dh, rate_hz=self.rate_hz)
        # Move_rnd about the head-down start (the board must be in view at the start): the
        # seeded random path of probrob.arm.trajectories.move_rnd, shifted to start at
        # q_start and scaled by rnd_scale, q_k = q_start + s (q_rnd,k - q_rnd,0)
        rnd = move_rnd(duration_s, self.dh, rate_hz=self.rate_hz, seed=seed)
        q = self.q_start + self.rnd_scale * (rnd.q - rnd.q[0])
        if not np.all((q >= self.dh.lower) & (q <= self.dh.upper)):
            raise ValueError("trajectory_seed: this Move_rnd path leaves the joint limits from "
                             "q_start; try another seed or a smaller rnd_scale")
        return Trajectory("Move_rnd", rnd.t, q, forward_kinematics(self.dh, q), rnd.segment,
                          rnd.active)

    def _setup(self, cfg: ArmCellConfig, path: os.PathLike, camera: str | None) -> None:
        world = self.world
        if cfg.robot not in world.robots:
            raise world_error(path, "arm_cell.robot", f"no robot named {cfg.robot!r}")
        cam_name = cfg.camera if camera is None else camera
        if cam_name not in world.cameras:
            raise ValueError(f"camera: expected one of {sorted(world.cameras)}, got {cam_name!r}")
        if cfg.board_body not in world.bodies:
            raise world_error(path, "arm_cell.board_body", f"no body named {cfg.board_body!r}")
        self.robot = world.robots[cfg.robot]
        self.camera = world.cameras[cam_name]
        joints = set(self.robot.link_names)             # link names; joints checked on set
        fl = self.flange_link
        if self.camera.spec.mount != "link" or self.camera.spec.link != fl or fl not in joints:
            raise world_error(path, "arm_cell.camera", f"expected a camera mounted on the "
                                                       f"robot's {fl!r} link (flange_link)")
        self.robot.set_joint_positions(dict(zip(self.dh.names, self.q_start)))
        T_world_base = self.robot.base_pose
        self._T_base_world = invert_pose(T_world_base)
        board = next(b for b in world.spec.bodies if b.name == cfg.board_body)
        self._T_base_board_true = self._T_base_world @ board.pose
        self._calibrate(None)

    def _calibrate(self, board_seed: np.random.SeedSequence | None) -> None:
        """The calibrations an estimator is told: the camera's (its run's errors, if it has a
        sensor model) and the board pose, off by a drawn error when ``board_seed`` is given."""
        self.T_flange_camera = self.camera.mount_from_camera_calibrated
        self.K = self.camera.K_calibrated
        self.T_base_board = self._T_base_board_true.copy()
        cfg = self.config
        if board_seed is not None and (cfg.board_pose_std_m > 0 or cfg.board_pose_std_deg > 0):
            self.T_base_board = self.T_base_board @ offset_transform(
                cfg.board_pose_std_m, cfg.board_pose_std_deg, np.random.default_rng(board_seed))

    # -- episode ------------------------------------------------------------------------
    def _observe(self) -> tuple[RGBDFrame, dict[str, Any]]:
        i = self._t * self.stride
        q = self.trajectory.q[i]
        self.robot.set_joint_positions(dict(zip(self.dh.names, q)))
        frame = self.camera.render()
        obs = RGBDFrame(frame.rgb, frame.depth, self.K)
        T_bc = self._T_base_world @ self.camera.pose
        T_bf = self._T_base_world @ self.robot.link_pose(self.flange_link)
        info = {"truth": q.copy(), "T_base_camera": T_bc, "T_base_flange": T_bf,
                "t": float(self.trajectory.t[i]), "step": self._t,
                "segment": int(self.trajectory.segment[i]),
                "active": float(self.trajectory.active[i])}
        return obs, info

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> tuple[RGBDFrame, dict]:
        """Start an episode at the motion's first sample.

        Returns
        -------
        observation : RGBDFrame
        info : dict
            ``"truth"`` (joints, (n_joints,)), ``"T_base_camera"``, ``"T_base_flange"`` ((4, 4)),
            ``"t"`` (s), ``"step"``, ``"segment"`` and ``"active"`` (of the trajectory).
        """
        camera_seed, board_seed = self._begin_episode(seed, 2)
        self.camera.reset(camera_seed)
        self._calibrate(board_seed)
        return self._observe()

    def step(self) -> tuple[float, RGBDFrame, dict]:
        """Advance ``stride`` samples of the motion and render.

        Returns
        -------
        control : float
            The time step dt (s).
        observation : RGBDFrame
        info : dict
            As for :meth:`reset`.
        """
        self._advance()
        obs, info = self._observe()
        return self.dt, obs, info

    def _repr_fields(self) -> dict[str, Any]:
        return {"trajectory": self.trajectory.name, "n_steps": self.n_steps, "stride": self.stride}
