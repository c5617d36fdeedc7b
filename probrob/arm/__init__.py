"""probrob.arm: eye-in-hand arm estimation (*Eye-In-Hand Pose Estimation of Industrial Robots*), the pure layer.

* The paper's Levenberg-Marquardt IK (:mod:`~probrob.arm.kernels`, :mod:`~probrob.arm.ik`);
  the kinematics it solves (DH tables, Jacobians, the closed-form IK that checks it, the
  URDF of a table) are shared with the other lectures in :mod:`probrob.geometry`.
* ChArUco anchoring (:mod:`~probrob.arm.charuco`) and the board / camera / flange frame
  chain (:mod:`~probrob.arm.frames`).
* The paper's four test motions (:mod:`~probrob.arm.trajectories`) and the measures of its
  Table I and sec. IV-C (:mod:`~probrob.arm.metrics`, :mod:`~probrob.arm.evaluation`).
* Two estimators, on camera poses and on IK joints (:mod:`~probrob.arm.estimator`,
  :mod:`~probrob.arm.kalman`).

numpy, scipy, filterpy and OpenCV only: no pybullet, no matplotlib.
"""

from probrob.arm.charuco import BoardPose, CharucoSpec, board_image, estimate_board_pose, render_board_view
from probrob.arm.estimator import CameraIKEstimator
from probrob.arm.evaluation import ScenarioReport, evaluate_scenario
from probrob.arm.frames import anchor_camera_pose, camera_from_flange, camera_in_base, flange_from_camera
from probrob.arm.ik import IKReason, IKResult, JointLimits, LMSolver, MatrixErrorLM, TwistErrorLM
from probrob.arm.kalman import JointKalmanFilter
from probrob.arm.kernels import lm_step, matrix_error, matrix_error_jacobian, twist_error
from probrob.arm.metrics import (ScenarioMetrics, TableOne, coupling_slopes, crosstalk, error_split,
                                 interference_percent, scenario_metrics, table_one)
from probrob.arm.trajectories import (HEAD_DOWN_IRB120, Trajectory, move_j, move_lin, move_rnd, move_rot,
                                     paper_scenarios)

__all__ = [
    "lm_step", "matrix_error", "matrix_error_jacobian", "twist_error",
    "IKReason", "IKResult", "JointLimits", "LMSolver", "MatrixErrorLM", "TwistErrorLM",
    "CharucoSpec", "BoardPose", "board_image", "render_board_view", "estimate_board_pose",
    "anchor_camera_pose", "camera_in_base", "flange_from_camera", "camera_from_flange",
    "Trajectory", "HEAD_DOWN_IRB120", "move_lin", "move_rot", "move_j", "move_rnd", "paper_scenarios",
    "CameraIKEstimator", "JointKalmanFilter",
    "ScenarioReport", "evaluate_scenario",
    "ScenarioMetrics", "TableOne", "scenario_metrics", "table_one", "error_split",
    "coupling_slopes", "crosstalk", "interference_percent",
]
