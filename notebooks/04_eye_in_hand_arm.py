# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lecture 4: eye-in-hand pose estimation of an industrial arm
#
# An ABB IRB 120 carries an RGB-D camera on its flange. Can the camera alone tell the arm's
# joint angles? *Eye-In-Hand Pose Estimation of Industrial Robots* (seed paper 002) answers
# with a pipeline of four steps, which this notebook runs one by one in the PyBullet cell:
#
# 1. a **ChArUco board** on the base plate anchors the first camera pose;
# 2. **RGB-D SLAM** tracks the camera from then on (ORB features, a map of keyframes);
# 3. the known **camera-to-flange** transform gives the flange pose;
# 4. a **Levenberg-Marquardt inverse kinematics** (eqs. 1-2) turns the flange pose into joints.
#
# The encoders are the ground truth. The equations and the full results (Table I beside the
# paper's real robot, and the calibration-error bias analysis) are in the docs chapter
# `docs/arm.md`. Everything below uses probrob's public API (`probrob.arm`,
# `probrob.sim.arm`). Set `PROBROB_FAST=1` for a short run (the test suite does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from probrob.arm.charuco import estimate_board_pose
from probrob.arm.evaluation import evaluate_scenario
from probrob.arm.ik import MatrixErrorLM
from probrob.arm.kernels import lm_step, matrix_error, matrix_error_jacobian
from probrob.arm.slam.pipeline import VisualJointEstimator
from probrob.arm.trajectories import Trajectory
from probrob.core.se3 import invert
from probrob.geometry.dh import IRB120, forward_kinematics, link_frames
from probrob.geometry.jacobian import geometric_jacobian, numerical_jacobian
from probrob.viz.notebook import have_sim

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SIM = have_sim()   # PyBullet installed (probrob[sim])? Without it: the shipped recording
SEED = 0
STRIDE = 6                          # every 6th sample of the 30 Hz motion: 5 frames per second
N_STEPS = 12 if FAST else 80        # frames after the first (the whole Move_lin is 330)
print(f"FAST={FAST}: {N_STEPS} steps of Move_lin at stride {STRIDE}")

# %% [markdown]
# ## 1. The cell and the flange camera
#
# `ArmCellScenario` loads `worlds/arm_cell.toml`: the IRB 120, a 7 x 5 ChArUco board on the
# base plate, crates and textured walls, and a Kinect-like camera on the flange (320 x 240,
# pixel and depth noise). The scenario gives the estimator only calibrations -- the board's
# pose in the base frame `T_base_board`, the camera on the flange `T_flange_camera`, the
# intrinsics `K` and the DH table -- never the truth, which goes to `info`.
#
# The first step of the pipeline: find the board in the image and solve for its pose
# (`estimate_board_pose`: OpenCV's ChArUco detector, then PnP). Composed with the board's known
# pose, it gives the camera pose: $T_{bc} = T_{bB}\, T_{cB}^{-1}$.

# %%
if SIM:
    from probrob.sim.arm import ArmCellScenario

    scenario = ArmCellScenario("arm_cell", "move_lin", n_steps=N_STEPS, stride=STRIDE)
    frame, info = scenario.reset(seed=SEED)
    DT = scenario.dt
else:   # the episode of the shipped recording of `probrob compare arm --fast` (Move_lin, stride 6)
    from probrob.recordings import EpisodePlayback, shipped

    def true_poses(q, t):   # what the simulator's info reports beside the joints
        T_base_flange = forward_kinematics(IRB120, q)
        return {"T_base_flange": T_base_flange, "T_base_camera": T_base_flange @ T_flange_camera}

    scenario = EpisodePlayback(shipped("arm"), info=true_poses)
    T_flange_camera = scenario.T_flange_camera
    frame, info = scenario.reset()
    DT = scenario.describe["dt_s"]
    print("PyBullet is not installed: the frames come from the recording shipped with probrob")
print(scenario, "\nK =\n", frame.K)

board_pose = estimate_board_pose(frame.rgb[..., ::-1], scenario.board, frame.K)  # OpenCV wants BGR
assert board_pose is not None, "the head-down camera must see the board"
T_base_camera = scenario.T_base_board @ invert(board_pose.T_camera_board)
T_true = info["T_base_camera"]
anchor_mm = 1e3 * np.linalg.norm(T_base_camera[:3, 3] - T_true[:3, 3])
print(f"{board_pose.n_corners} corners, reprojection RMS {board_pose.reprojection_rms_px:.3f} px; "
      f"anchor position error {anchor_mm:.2f} mm")

# the detected corners, reprojected with the estimated board pose
P = scenario.board.corner_points()[board_pose.corner_ids]
Pc = P @ board_pose.T_camera_board[:3, :3].T + board_pose.T_camera_board[:3, 3]
uv = Pc @ frame.K.T
uv = uv[:, :2] / uv[:, 2:]
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
ax0.imshow(frame.rgb)
ax0.plot(uv[:, 0], uv[:, 1], "r+", ms=8, label="ChArUco corners (reprojected)")
ax0.set_title("flange camera, colour"); ax0.legend(loc="lower right", fontsize=8)
im = ax1.imshow(frame.depth, cmap="viridis")
ax1.set_title("flange camera, depth (m)"); fig.colorbar(im, ax=ax1)
for ax in (ax0, ax1):
    ax.set_xticks([]); ax.set_yticks([])
plt.show()
assert anchor_mm < 10.0

# %% [markdown]
# ## 2. Forward kinematics and the geometric Jacobian
#
# The IRB 120 in standard DH parameters: $T_{0n}(q) = A_1(q_1) \cdots A_6(q_6)$ with
# $A_i = R_z(\theta_i) T_z(d_i) T_x(a_i) R_x(\alpha_i)$. `link_frames` returns all seven frames
# $T_{00} = I, T_{01}, \dots, T_{06}$; the flange is the last. The geometric Jacobian has
# one column per joint, $J_i = [z_{i-1} \times (p_6 - p_{i-1});\ z_{i-1}]$: how fast the flange
# moves and turns per unit rate of joint $i$. We check it against central differences and see
# it lose rank at the wrist singularity ($q_5 = 0$: joints 4 and 6 turn about one axis).

# %%
q = info["truth"]
frames = link_frames(IRB120, q)
J = geometric_jacobian(IRB120, q)
print("flange position (m):", np.round(forward_kinematics(IRB120, q)[:3, 3], 4),
      " simulator:", np.round(info["T_base_flange"][:3, 3], 4))
print("max |J - central differences| =", np.abs(J - numerical_jacobian(IRB120, q)).max())
q_sing = q.copy(); q_sing[4] = 0.0
print("singular values at q:      ", np.round(np.linalg.svd(J, compute_uv=False), 4))
print("singular values at q5 = 0: ", np.round(np.linalg.svd(geometric_jacobian(IRB120, q_sing),
                                                          compute_uv=False), 4))

fig, ax = plt.subplots(figsize=(5, 4))
p = frames[:, :3, 3]
ax.plot(p[:, 0], p[:, 2], "o-", lw=3, color="tab:orange", label="DH frame origins")
ax.plot(*T_true[[0, 2], 3], "ks", label="camera")
ax.set_xlabel("x (m)"); ax.set_ylabel("z (m)"); ax.set_aspect("equal"); ax.legend()
ax.set_title("the IRB 120 head-down (side view)")
plt.show()

# %% [markdown]
# ## 3. LM inverse kinematics on one target
#
# Given a desired flange pose $T_D$ and the current joints $q_C$, the paper's error vector is
# $\Delta_e = \operatorname{vec}(T_D^{-1} T_C(q_C) - I)$ (12 entries, eq. 2), its Jacobian $J$
# comes from the geometric Jacobian (`matrix_error_jacobian`), and the LM step (eq. 1) is
#
# $$\Delta_q = (J^\top J + \lambda I)^{-1} J^\top \Delta_e, \qquad q_C \leftarrow q_C - \Delta_q .$$
#
# Below: a few steps by hand from a start 0.1 rad off in every joint, then the library's
# solver `MatrixErrorLM` (adaptive $\lambda$, joint limits, restarts) on the same target.

# %%
rng = np.random.default_rng(SEED)
T_D = info["T_base_flange"]                 # the target: the true flange pose
q_C = q + rng.normal(0.0, 0.1, 6)
norms = []
for _ in range(6):
    T_C = forward_kinematics(IRB120, q_C)
    e = matrix_error(T_D, T_C)
    norms.append(np.linalg.norm(e))
    J_e = matrix_error_jacobian(T_D, T_C, geometric_jacobian(IRB120, q_C))
    q_C = q_C - lm_step(J_e, e, 1e-3)
print("|Delta_e| per step:", " ".join(f"{v:.1e}" for v in norms))
result = MatrixErrorLM(IRB120).solve(T_D, q + rng.normal(0.0, 0.1, 6))
print(result.reason.value, f"after {result.iterations} iterations;",
      f"joint error {1e3 * np.abs(result.q - q).max():.2e} mrad")
assert result.success and norms[-1] < 1e-6


# %% [markdown]
# ## 4. SLAM against frame-to-frame VO on a short Move_lin
#
# `VisualJointEstimator` is the whole pipeline behind probrob's `Estimator` interface:
# `tracker="slam"` (`RGBDSlam`: a map of keyframes, tracking against it, local bundle
# adjustment) or `tracker="vo"` (`FrameToFrameVO`: each frame against the previous one only,
# so its errors add up). Both start from the board. We run both on the first frames of
# Move_lin (the flange moves along its x axis at 10 mm/s) and compare the camera positions
# with the truth.

# %%
def run(tracker):
    est = VisualJointEstimator(scenario.board, scenario.T_base_board, scenario.T_flange_camera,
                               scenario.dh, tracker=tracker)
    frame, info = scenario.reset(seed=SEED)
    est.reset()
    est.update(frame)
    cams, truth, joints = [est.last_track_.T_world_camera], [info["T_base_camera"]], [est.estimate().state]
    for _ in range(scenario.n_steps):
        dt, frame, info = scenario.step()
        est.step(dt, frame)
        cams.append(est.last_track_.T_world_camera)
        truth.append(info["T_base_camera"])
        joints.append(est.estimate().state)
    return np.array(cams), np.array(truth), np.array(joints)


runs = {tracker: run(tracker) for tracker in ("slam", "vo")}
t = np.arange(scenario.n_steps + 1) * DT
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 3.8))
cams, truth, _ = runs["slam"]
ax0.plot(truth[:, 0, 3], truth[:, 1, 3], "k-", lw=3, alpha=0.4, label="truth")
for tracker, (cams, truth, _) in runs.items():
    ax0.plot(cams[:, 0, 3], cams[:, 1, 3], ".-", label=tracker)
    ax1.plot(t, 1e3 * np.linalg.norm(cams[:, :3, 3] - truth[:, :3, 3], axis=1), label=tracker)
ax0.set_xlabel("x (m)"); ax0.set_ylabel("y (m)"); ax0.set_title("camera position, top view")
ax0.legend(); ax0.axis("equal")
ax1.set_xlabel("t (s)"); ax1.set_ylabel("camera position error (mm)"); ax1.legend()
plt.show()


# %% [markdown]
# ## 5. Table I's columns for this run
#
# `evaluate_scenario` computes the paper's Table I column for one run: the RMS error of each
# joint and over the joints (eq. 3), of the flange position per axis and combined (TR), and of
# the orientation (angles between the estimated and true flange axes), plus the split of each
# RMS error into bias and standard deviation (eqs. 5-6) and the crosstalk between the active
# translation and the orientation (mrad per m). The flange poses are the forward kinematics of
# the estimated joints. The paper's real-robot Move_lin column is beside ours. These few
# frames are only a taste: `probrob compare arm` runs the whole motion (docs/arm.md has the
# numbers).

# %%
if SIM:
    tr = scenario.trajectory
    i = np.arange(scenario.n_steps + 1) * scenario.stride        # the samples the episode rendered
    episode = Trajectory(tr.name, tr.t[i], tr.q[i], tr.T_flange[i], tr.segment[i], tr.active[i])
else:
    episode = scenario.context[0]     # the same samples, as the recording keeps them for the metrics
reports = {tracker: evaluate_scenario(episode, joints, forward_kinematics(IRB120, joints))
           for tracker, (_, _, joints) in runs.items()}

PAPER_MOVE_LIN = [7.27, 13.78, 21.34, 3.41, 20.11, 7.00, 13.90, 2.60, 2.23, 2.90, 2.59,
                  11.88, 1.23, 12.60]
ROWS = [f"Joint_{j} (mrad)" for j in range(1, 7)] + ["Joints (mrad)", "X (mm)", "Y (mm)",
        "Z (mm)", "TR (mm)", "Phi (mrad)", "Psi (mrad)", "Theta (mrad)"]
columns = {tracker: r.metrics.column() for tracker, r in reports.items()}
lines = ["| | slam_ik | vo_ik | paper, Move_lin (whole motion) |", "|---|---:|---:|---:|"]
for k, row in enumerate(ROWS):
    lines.append(f"| {row} | {columns['slam'][k]:.2f} | {columns['vo'][k]:.2f} | {PAPER_MOVE_LIN[k]:.2f} |")
split = {tracker: f"{np.mean(np.abs(r.joints_split.bias)):.2f} / {np.mean(r.joints_split.std):.2f}"
         for tracker, r in reports.items()}
lines.append(f"| joint bias / std (mrad, mean over joints) | {split['slam']} | {split['vo']} | 16 / 13.6 (all moves) |")
display(Markdown("\n".join(lines)))
print({tracker: None if r.crosstalk is None else round(r.crosstalk, 1) for tracker, r in reports.items()},
      "crosstalk (mrad/m)")
assert reports["slam"].metrics.joints_mrad < 20.0, "SLAM + IK should stay well under the paper's 23 mrad here"


# %% [markdown]
# ## 5b. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare arm` also writes `report.html` (one offline page: the sortable table,
# the errors and spreads over time, the belief with a step slider and a play button, the
# world in 3-D); `probrob report results.json` rebuilds it from the results document.
# `show_report` shows the same figures here (zoom, hover, click the legend to toggle an
# estimator). The panel below reruns a short episode with the values you pick.

# %%
import ipywidgets as widgets

from probrob.experiments import compare
from probrob.report.notebook import rerun_panel


def short_arm(motion: str, seed: int) -> dict:
    """One fast eye-in-hand episode of the chosen motion (the world's cameras and the flange paths)."""
    return compare(motion, runs=1, seed=seed, profile="fast")


panel = rerun_panel(
    short_arm,
    motion=widgets.Dropdown(options=["arm", "arm_move_rot", "arm_move_j", "arm_move_rnd"], value="arm",
                            description="motion"),
    seed=widgets.IntSlider(value=0, min=0, max=20, description="seed"))
display(panel)
if SIM:   # the panel renders new episodes: PyBullet
    short = panel.rerun()
    assert short["scene"]["trajectories"]["truth"], "the flange path is in the document"
else:
    print("the panel reruns rendered episodes: it needs PyBullet (pip install 'probrob[sim]')")

# %% [markdown]
# ## 6. Where to go next
#
# * Write the kernels yourself: `probrob exercise start lm_step mywork/` (eq. 1),
#   `probrob exercise start error_split mywork/` (eqs. 3-6) and
#   `probrob exercise start geometric_jacobian mywork/`; `probrob exercise check <id> mywork/`
#   grades them. Rerun section 3 with your `lm_step`.
# * Break a calibration: pass `offset_pose(scenario.T_flange_camera, (0, 0.002, 0.001, 0.004, 0, 0))`
#   (`probrob.geometry.frames.offset_pose`) to `VisualJointEstimator` and watch the error move into
#   the bias; `probrob compare arm -e slam_ik,slam_ik_board_offset,slam_ik_handeye_offset`
#   does it for the whole motion.
# * The other motions: `ArmCellScenario("arm_cell", "move_rot")`, `"move_j"`, `"move_rnd"`,
#   and `probrob compare arm_move_rot` etc.
# * Timing: `probrob bench arm` (SLAM at 640 x 480, IK against PyBullet's).
