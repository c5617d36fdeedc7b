"""``probrob compare arm``: the eye-in-hand arm estimators on the paper's test motions.

The scenarios (:class:`probrob.sim.arm.scenario.ArmCellScenario`, world ``arm_cell``):

Other arms: ``--world worlds/arm_cell_xarm6.toml`` (UFactory xArm 6) or
``--world worlds/arm_cell_iiwa.toml`` (KUKA iiwa, 7 joints) with any of them; the world
file's ``[arm_cell] dh`` names the DH table the estimators and metrics use.

* ``arm`` -- Move_lin, the first scenario of the paper's Table I (every 6th sample of the
  30 Hz motion: 5 frames per second, 2 / 5 mm per frame at 10 / 25 mm/s);
* ``arm_move_rot`` -- Move_rot, ``arm_move_j`` -- Move_J (every 6th sample), ``arm_move_rnd``
  -- Move_rnd (20 s about the head-down start, half of move_rnd's excursions).

Estimators (:class:`probrob.arm.slam.pipeline.VisualJointEstimator` on the RGB-D frames,
the ChArUco anchor on the first frame, the scenario's calibrations T_base_board and
T_flange_camera):

* ``slam_ik`` -- RGB-D SLAM -> flange pose -> the paper's LM IK (eqs. 1-2);
* ``vo_ik`` -- frame-to-frame VO instead of SLAM (no map);
* ``slam_ik_kalman`` -- ``slam_ik`` fused with a constant-velocity joint Kalman filter;
* ``slam_ik_board_offset``, ``slam_ik_handeye_offset`` (not run by default) -- ``slam_ik``
  told a wrong board pose or camera-to-flange transform (:data:`BOARD_OFFSET`,
  :data:`HANDEYE_OFFSET`, via :func:`probrob.geometry.frames.offset_pose`): the paper's bias
  analysis, the error moving from the standard deviation into the bias columns;
* ``slam_ik_intrinsics_offset`` (not run by default) -- ``slam_ik`` told a wrong camera
  matrix (fx, fy +2 %, cx +3 px, :data:`INTRINSICS_OFFSET`) while the renders use the true K.

Metrics per run: Table I's column (:func:`probrob.arm.evaluation.evaluate_scenario`, the
flange poses as FK of the estimated joints): ``joint_rms_mrad_1`` .. ``_6``,
``joints_rms_mrad``, ``tcp_rms_mm_x`` / ``_y`` / ``_z``, ``tr_rms_mm``,
``orientation_rms_mrad_phi`` / ``_psi`` / ``_theta``, the bias / standard-deviation split
(``joints_bias_mrad``, ``joints_std_mrad``, ``tcp_bias_mm``, ``tcp_std_mm``: RMS over the
joints / axes), and ``crosstalk`` (mrad/m for Move_lin, mm/rad for Move_rot) and
``interference_percent`` where the motion has them. The paper's real-robot bar: 23.05 mrad
joint RMS, 7.62 mm TCP RMS overall.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import NoOptions, StepsProfile
from probrob.experiments.registry import ScenarioSpec, register_scenario

__all__ = ["make_arm", "arm_metrics", "arm_context", "ESTIMATORS", "DEFAULT_ESTIMATORS",
           "BOARD_OFFSET", "HANDEYE_OFFSET", "INTRINSICS_OFFSET", "wrong_intrinsics", "ARM_PROFILES"]

STRIDE = 6
#: The runs of every motion: all of its samples (every 6th), or the first 12 of them.
ARM_PROFILES = {"full": StepsProfile(), "fast": StepsProfile(n_steps=12)}


def make_arm(trajectory: str = "move_lin", **kwargs: Any):
    """``make_scenario(world, options, profile)`` for one of the paper's motions."""

    def make(world: str | None, options: NoOptions, profile: StepsProfile) -> Any:
        from probrob.sim.arm import ArmCellScenario

        return ArmCellScenario(world or "arm_cell", trajectory, profile.n_steps, stride=STRIDE,
                               **kwargs)

    return make


#: Calibration errors of the bias analysis (sec. IV-C4): a twist (rho, phi) (m, rad) in the
#: calibrated frame's own axes, given to the estimator while the simulation keeps the truth.
BOARD_OFFSET = (0.002, -0.001, 0.0, 0.0, 0.0, 0.005)       # 2.2 mm, 5 mrad about the board z
HANDEYE_OFFSET = (0.0, 0.002, 0.001, 0.004, 0.0, 0.0)      # 2.2 mm, 4 mrad about the camera x
#: An intrinsics calibration error: (fx, fy relative; cx, cy in px), K' = [[fx (1 + 0.02), 0,
#: cx + 3], [0, fy (1 + 0.02), cy + 0], [0, 0, 1]] given to the estimator, renders use K.
INTRINSICS_OFFSET = (0.02, 0.02, 3.0, 0.0)


def wrong_intrinsics(K, offset=INTRINSICS_OFFSET) -> np.ndarray:
    """The miscalibrated camera matrix K' of :data:`INTRINSICS_OFFSET`, shape (3, 3)."""
    dfx, dfy, dcx, dcy = offset
    K2 = np.array(K, dtype=np.float64, copy=True)
    K2[0, 0] *= 1.0 + dfx
    K2[1, 1] *= 1.0 + dfy
    K2[0, 2] += dcx
    K2[1, 2] += dcy
    return K2


def _visual(tracker: str, kalman: bool, board_offset=None, handeye_offset=None,
            intrinsics_offset=None):
    def factory(scenario: Any) -> Any:
        from probrob.geometry.frames import offset_pose

        if intrinsics_offset is not None:
            return _wrong_k_estimator(scenario, tracker, kalman, intrinsics_offset)

        T_bb, T_fc = scenario.T_base_board, scenario.T_flange_camera
        if board_offset is not None:
            T_bb = offset_pose(T_bb, board_offset)
        if handeye_offset is not None:
            T_fc = offset_pose(T_fc, handeye_offset)
        return _seeded(scenario, T_bb, T_fc, tracker, kalman)
    return factory


@functools.cache
def _seeded_class() -> type:
    """VisualJointEstimator whose first IK solve starts at ``q_ik_seed`` (defined lazily)."""
    from probrob.arm.estimator import CameraIKEstimator
    from probrob.arm.slam.pipeline import VisualJointEstimator
    from probrob.core.beliefs import GaussianBelief

    class SeededVisualJointEstimator(VisualJointEstimator):
        """``q_ik_seed`` (n_joints,) or None: the first IK guess (None: the ranges' middle)."""

        def __init__(self, *args: Any, q_ik_seed=None, **kwargs: Any):
            super().__init__(*args, **kwargs)
            self.q_ik_seed = q_ik_seed

        def _reset(self, prior, rng):
            belief = super()._reset(prior, rng)
            if self.q_ik_seed is None:
                return belief
            q = self.dh.check_q(self.q_ik_seed, "q_ik_seed")
            if q.ndim != 1:
                raise ValueError(f"q_ik_seed: expected shape ({self.dh.n_joints},), got {q.shape}")
            ik = self.ik_
            self.ik_ = CameraIKEstimator(self.dh, ik.T_flange_camera, ik.translation_std,
                                         ik.rotation_std).reset(
                GaussianBelief(q, np.pi ** 2 * np.eye(q.size)))
            return self._joint_belief()

    return SeededVisualJointEstimator


def _seeded(scenario: Any, T_bb, T_fc, tracker: str, kalman: bool, cls=None) -> Any:
    cls = _seeded_class() if cls is None else cls
    return cls(scenario.board, T_bb, T_fc, scenario.dh, tracker=tracker, kalman=kalman,
               q_ik_seed=scenario.q_ik_seed)


def _wrong_k_estimator(scenario: Any, tracker: str, kalman: bool, offset) -> Any:
    """``slam_ik`` whose frames carry the miscalibrated K' (the pixels are rendered with K)."""
    from probrob.arm.slam.rgbd import RGBDFrame

    class WrongIntrinsicsEstimator(_seeded_class()):
        def _update(self, observation):
            if isinstance(observation, RGBDFrame):
                observation = RGBDFrame(observation.rgb, observation.depth,
                                        wrong_intrinsics(observation.K, offset))
            return super()._update(observation)

    return _seeded(scenario, scenario.T_base_board, scenario.T_flange_camera, tracker, kalman,
                   WrongIntrinsicsEstimator)


ESTIMATORS = {"slam_ik": _visual("slam", False), "vo_ik": _visual("vo", False),
              "slam_ik_kalman": _visual("slam", True),
              "slam_ik_board_offset": _visual("slam", False, board_offset=BOARD_OFFSET),
              "slam_ik_handeye_offset": _visual("slam", False, handeye_offset=HANDEYE_OFFSET),
              "slam_ik_intrinsics_offset": _visual("slam", False,
                                                   intrinsics_offset=INTRINSICS_OFFSET)}
DEFAULT_ESTIMATORS = ("slam_ik", "vo_ik", "slam_ik_kalman")


def arm_context(scenario: Any) -> Any:
    """The commanded motion at the episode's samples (a Trajectory: segments and active axis)
    and the scenario's DH table, as a pair ``(trajectory, dh)``."""
    from probrob.arm.trajectories import Trajectory

    tr = scenario.trajectory
    i = np.arange(scenario.n_steps + 1) * scenario.stride
    return (Trajectory(tr.name, tr.t[i], tr.q[i], tr.T_flange[i], tr.segment[i], tr.active[i]),
            scenario.dh)


def _rms(v) -> float:
    return float(np.sqrt(np.mean(np.square(np.atleast_1d(v)))))


def arm_metrics(result: EpisodeResult, trajectory: Any) -> dict[str, float]:
    """Table I's column and the sec. IV-C measures of one run (module docstring).

    ``trajectory`` is :func:`arm_context`'s ``(trajectory, dh)`` or a Trajectory (the IRB 120).
    """
    from probrob.arm.evaluation import evaluate_scenario
    from probrob.geometry.dh import IRB120, forward_kinematics

    trajectory, dh = trajectory if isinstance(trajectory, tuple) else (trajectory, IRB120)
    q = result.states[:, :dh.n_joints]
    report = evaluate_scenario(trajectory, q, forward_kinematics(dh, q))
    m = report.metrics
    out = {f"joint_rms_mrad_{j + 1}": float(v) for j, v in enumerate(m.joint_rms_mrad)}
    out["joints_rms_mrad"] = float(m.joints_mrad)
    out.update({f"tcp_rms_mm_{a}": float(v) for a, v in zip("xyz", m.tcp_rms_mm)})
    out["tr_rms_mm"] = float(m.tr_mm)
    out.update({f"orientation_rms_mrad_{a}": float(v)
                for a, v in zip(("phi", "psi", "theta"), m.orientation_rms_mrad)})
    out["joints_bias_mrad"] = _rms(report.joints_split.bias)
    out["joints_std_mrad"] = _rms(report.joints_split.std)
    out["tcp_bias_mm"] = _rms(report.tcp_split.bias)
    out["tcp_std_mm"] = _rms(report.tcp_split.std)
    if report.crosstalk is not None:
        out["crosstalk"] = float(report.crosstalk)
    if report.interference_percent is not None:
        out["interference_percent"] = float(report.interference_percent)
    return out


def joint_error_mrad(result: EpisodeResult) -> np.ndarray:
    """RMS joint error over the joints at each step (mrad)."""
    n = result.truth.shape[1]
    d = result.states[:, :n] - result.truth[:, :n]
    return 1e3 * np.sqrt(np.mean(d * d, axis=1))


def describe_arm(scenario: Any) -> dict:
    return {"trajectory": scenario.trajectory.name, "stride": scenario.stride,
            "dt_s": scenario.dt, "image_size": [scenario.camera.width, scenario.camera.height]}


def _spec(name: str, trajectory: str, description: str, **kwargs: Any) -> ScenarioSpec:
    return register_scenario(ScenarioSpec(
        name=name, description=description, make_scenario=make_arm(trajectory, **kwargs),
        estimators=ESTIMATORS, default_estimators=DEFAULT_ESTIMATORS, metrics=arm_metrics,
        default_world="arm_cell", default_runs=1, error=joint_error_mrad,
        error_label="joint RMS error (mrad)", describe=describe_arm,
        metrics_context=arm_context, profiles=ARM_PROFILES))


ARM = _spec("arm", "move_lin", "Eye-in-hand IRB 120 (Eye-In-Hand Pose Estimation of Industrial Robots): RGB-D SLAM / VO -> LM IK joints "
            "vs encoders on Move_lin, Table I metrics")
ARM_MOVE_ROT = _spec("arm_move_rot", "move_rot", "Eye-in-hand IRB 120 on Move_rot (+-314 mrad "
                     "about the base axes), Table I metrics")
ARM_MOVE_J = _spec("arm_move_j", "move_j", "Eye-in-hand IRB 120 on Move_J (each joint +-0.5 "
                   "rad in turn), Table I metrics")
ARM_MOVE_RND = _spec("arm_move_rnd", "move_rnd", "Eye-in-hand IRB 120 on Move_rnd (20 s random "
                     "joint motion), Table I metrics", duration_s=20.0)
