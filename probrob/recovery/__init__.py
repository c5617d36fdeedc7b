"""probrob.recovery: vision fault detection and recovery (Blessing, Lanser & Zierl, *Vision-based handling with a mobile robot*), pure layer.

* Calibration: internal parameters from K views of a circle grid
  (:mod:`~probrob.recovery.calibration`), the camera on the flange from known manipulator
  moves, five OpenCV methods (:mod:`~probrob.recovery.handeye`).
* Object models: polyhedral workpieces (:mod:`~probrob.recovery.models`), 320 normalised
  views on the twice-subdivided icosahedron with hidden lines (:mod:`~probrob.recovery.views`),
  a z-buffer renderer and image faults for synthetic tests (:mod:`~probrob.recovery.render`).
* Recognition: image lines (:mod:`~probrob.recovery.lines`), associations and ranked
  hypotheses (:mod:`~probrob.recovery.recognition`), weighted least-squares 6-DoF pose and
  motion stereo (:mod:`~probrob.recovery.pose`), the whole pipeline with verification
  (:mod:`~probrob.recovery.localisation`).
* Error handling: image checks (:mod:`~probrob.recovery.images`), fault indicators
  (:mod:`~probrob.recovery.indicators`), decision and recovery planning
  (:mod:`~probrob.recovery.planner`); the state as an Estimator (workpiece pose and the
  suspected faults, :mod:`~probrob.recovery.estimator`) updated with the images a
  :class:`~probrob.recovery.observations.Perception` takes, the three levels of error
  handling as policies (:mod:`~probrob.recovery.policies`) and the bounded closed loop of
  the two (:mod:`~probrob.recovery.loop`).
* Experiments without a simulator: a fault-injecting synthetic perception
  (:mod:`~probrob.recovery.synthetic`), episodes under the three levels of error handling
  and their summary (:mod:`~probrob.recovery.episodes`), the calibration chain and
  recognition trials (:mod:`~probrob.recovery.evaluation`).

numpy, scipy and OpenCV only: no pybullet, no matplotlib.
"""

from probrob.recovery.calibration import (CircleGrid, IntrinsicsResult, IntrinsicsScore, calibrate_intrinsics,
                                          find_grid, render_grid_view, score_intrinsics)
from probrob.recovery.handeye import (HandEyeData, HandEyeMethod, HandEyeScore, calibrate_hand_eye,
                                      compare_hand_eye_methods, hand_eye_residual, score_hand_eye,
                                      synthetic_hand_eye_data)
from probrob.recovery.images import ImageCheck, ImageProblem, check_image
from probrob.recovery.indicators import (BlurMeasure, FaultKind, IndicatorContext, IndicatorResult, Thresholds,
                                         run_indicators)
from probrob.recovery.lines import LineDetector, Preprocessing, extract_lines
from probrob.recovery.localisation import Localisation, LocalisationStatus, localise
from probrob.recovery.models import WORKPIECES, PolyhedralModel, box, hex_prism, l_block, plate, wedge
from probrob.recovery.planner import (CameraSettings, Decision, ErrorHandling, Observation, PerceptionRequest,
                                      RecoveryAction, RecoveryLimits, RecoveryOperator, RecoveryOutcome, StopReason,
                                      decide, plan_recovery)
from probrob.recovery.observations import ImageObservation, Perception, localise_observation, observe
from probrob.recovery.estimator import ExecutedAction, RecoveryBelief, RecoveryEstimator
from probrob.recovery.policies import AcceptUnchecked, RecoveryPlanner, ReportFaults, Stop, policy_for
from probrob.recovery.loop import run_closed_loop, run_recovery
from probrob.recovery.pose import PoseError, PoseResult, camera_motion, pose_error, refine_pose
from probrob.recovery.recognition import (Association, Hypothesis, Interpretation, ViewModel, build_view_model,
                                          generate_hypotheses)
from probrob.recovery.episodes import EpisodeRecord, run_episode, run_episodes, run_pair_episode, summarise
from probrob.recovery.evaluation import calibration_chain, recognition_trials
from probrob.recovery.synthetic import InjectedFault, SyntheticPerception, SyntheticScene, make_scene
from probrob.recovery.views import icosphere, model_views, view_directions, view_pose, visible_edges

__all__ = [
    "CircleGrid", "IntrinsicsResult", "IntrinsicsScore", "calibrate_intrinsics", "find_grid", "render_grid_view",
    "score_intrinsics",
    "HandEyeData", "HandEyeMethod", "HandEyeScore", "calibrate_hand_eye", "compare_hand_eye_methods",
    "hand_eye_residual", "score_hand_eye", "synthetic_hand_eye_data",
    "ImageCheck", "ImageProblem", "check_image",
    "BlurMeasure", "FaultKind", "IndicatorContext", "IndicatorResult", "Thresholds", "run_indicators",
    "LineDetector", "Preprocessing", "extract_lines",
    "Localisation", "LocalisationStatus", "localise",
    "WORKPIECES", "PolyhedralModel", "box", "hex_prism", "l_block", "plate", "wedge",
    "CameraSettings", "Decision", "ErrorHandling", "Observation", "Perception", "PerceptionRequest",
    "RecoveryAction", "RecoveryLimits", "RecoveryOperator", "RecoveryOutcome", "StopReason", "decide",
    "plan_recovery", "run_recovery", "run_closed_loop",
    "ImageObservation", "localise_observation", "observe",
    "ExecutedAction", "RecoveryBelief", "RecoveryEstimator",
    "AcceptUnchecked", "ReportFaults", "RecoveryPlanner", "Stop", "policy_for",
    "PoseError", "PoseResult", "camera_motion", "pose_error", "refine_pose",
    "Association", "Hypothesis", "Interpretation", "ViewModel", "build_view_model", "generate_hypotheses",
    "icosphere", "model_views", "view_directions", "view_pose", "visible_edges",
    "EpisodeRecord", "run_episode", "run_episodes", "run_pair_episode", "summarise", "calibration_chain", "recognition_trials",
    "InjectedFault", "SyntheticPerception", "SyntheticScene", "make_scene",
]
