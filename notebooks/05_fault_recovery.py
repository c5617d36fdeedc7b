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
# # Lecture 5: vision fault detection and recovery with controlled camera moves
#
# A mobile manipulator has to grasp a workpiece from a toolbox. Its only sensor for the
# workpiece is a camera in the gripper. The pose of the part comes from one image and a CAD
# model, and a lot can spoil that image: a reflection, a blurred image, low light, a part that
# is not where it was expected, an occluder. S. Blessing, S. Lanser and C. Zierl, *Vision-based
# handling with a mobile robot*, add an **error-handling unit** to the
# recognition: fault **indicators** check every image and the localisation result, a
# **decision** says whether the pose is reliable enough to grasp, and a **recovery planner**
# picks recovery **operators** (next hypothesis, other preprocessing or interpretation
# parameters, other exposure or focus, a controlled camera move, or a report to the external
# error handling). The loop repeats until the pose is reliable or nothing is left to try
# (the paper's Figs. 2, 7 and 9).
#
# This notebook walks through the whole system with `probrob.recovery`:
#
# 1. calibration: intrinsics from a circle grid, hand-eye calibration (five OpenCV methods);
# 2. recognition: 320 views on a tessellated Gaussian sphere, hypotheses, a refined 6-DoF pose;
# 3. each fault and its indicator;
# 4. the closed recovery loop on one episode, image by image;
# 5. no error handling, indicators only and full recovery compared on the same episodes.
#
# The images come from the synthetic perception `probrob.recovery.synthetic` (a flat-shaded
# z-buffer renderer with the faults injected), so the truth is exact. The chapter
# `docs/recovery.md` has the equations; the exercises `blur_indicator` and `recovery_decision`
# let you write the blur indicator and the decision yourself. Set `PROBROB_FAST=1` for a short
# run (the test suite does).

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

import probrob.recovery as rc
from probrob.viz.notebook import show_table

FAST = os.environ.get("PROBROB_FAST", "0") == "1"
SEED = 5
N_CALIB_VIEWS = 8 if FAST else 15          # circle-grid views of the calibration
N_TRIALS = 2 if FAST else 20               # recognition trials per workpiece
PARTS = ("wedge", "box") if FAST else tuple(rc.WORKPIECES)
RUNS = 1 if FAST else 10                   # scenes per fault set in the comparison
FAULT_SETS = rc.episodes.DEFAULT_FAULT_SETS          # none, each fault alone, two combinations
if FAST:                                             # none, three faults, one combination
    FAULT_SETS = tuple(fs for fs in FAULT_SETS if [f.name for f in fs] in
                       ([], ["REFLECTION"], ["BLUR"], ["OCCLUSION"], ["REFLECTION", "BLUR"]))
T0 = time.perf_counter()
print(f"FAST={FAST}: {N_CALIB_VIEWS} calibration views, {N_TRIALS} recognition trials on {PARTS}, "
      f"{RUNS} scene(s) per fault set, {len(FAULT_SETS)} fault sets")

# %% [markdown]
# ## 1. Calibration
#
# ### Internal parameters from a circle grid
#
# The paper's camera model is the pinhole with radial distortion (Tsai): focal length, scale
# factors, image centre and a distortion coefficient. OpenCV's model is the same with more
# terms: `K = [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]]` and the distortion
# `(k_1, k_2, p_1, p_2, k_3)`. The **calibration table** carries a grid of dark circular marks;
# the mark centres are found in each image (`cv2.findCirclesGrid`) and one least-squares fit
# over all K views (`cv2.calibrateCamera`) minimises the distance between the projected mark
# centres and the found ones, estimating the table pose of every view on the way: only the
# table itself must be known.
#
# `render_grid_view` draws the table as a distorted camera with noise sees it (every pixel's
# ray is undistorted and meets the table plane); `find_grid` finds the marks.

# %%
from scipy.spatial.transform import Rotation

from probrob.core.se3 import make_transform
from probrob.recovery.evaluation import DEFAULT_DIST, DEFAULT_K, DEFAULT_X

grid = rc.CircleGrid()
centre = grid.object_points.mean(axis=0)
T_camera_table = make_transform(Rotation.from_euler("xyz", [0.35, -0.25, 0.2]), [0.0, 0.0, 0.45]) @ \
    make_transform(None, -centre)
view = rc.render_grid_view(grid, T_camera_table, DEFAULT_K, DEFAULT_DIST, (640, 480), noise_std=2.0, rng=SEED)
marks = rc.find_grid(view, grid)
assert marks is not None, "the grid was not found"

fig, ax = plt.subplots(figsize=(6, 4.5))
ax.imshow(view, cmap="gray", vmin=0, vmax=255)
ax.plot(marks[:, 0], marks[:, 1], "r+", markersize=8)
ax.plot(marks[:grid.cols, 0], marks[:grid.cols, 1], "y-", linewidth=1)      # the first row, in order
ax.set_title(f"{grid.cols} x {grid.rows} circle grid, distorted view, {len(marks)} centres found", fontsize=9)
ax.set_xticks([]); ax.set_yticks([])
plt.show()

# %% [markdown]
# ### The calibration chain: the manipulator moves to the viewpoints itself
#
# The table is mounted on the robot, so the arm can move the camera to K viewpoints on its own
# (`calibration_viewpoints`: positions on a cap above the table, closed-form IK of the
# IRB 120). `calibration_chain` renders the K views, calibrates the intrinsics, and feeds the
# table poses found on the way, with the known flange poses, to the **hand-eye** calibration:
# the camera pose X on the flange solves `A_k X = X B_k` for the relative moves A of the
# flange and B of the camera (the paper minimises the line-of-sight distances of the marks
# instead; OpenCV's `calibrateHandEye` offers five closed-form solvers). Everything is scored
# against the renderer's true K, distortion and X: the **mapping error** is the largest
# pixel distance between the true and the estimated camera's image of the same ray.

# %%
chain = rc.calibration_chain(N_CALIB_VIEWS, rng=SEED)
s = chain.intrinsics
show_table(["views used", "reprojection RMS (px)", "focal error (px)", "principal point error (px)",
            "mapping error mean / max (px)"],
           [[chain.n_views_used, f"{chain.rms_px:.3f}", f"{s.focal_error_px:.3f}",
             f"{s.principal_point_error_px:.3f}", f"{s.mapping_error_px:.3f} / {s.max_mapping_error_px:.3f}"]])
show_table(["hand-eye method", "rotation error (deg)", "translation error (mm)"],
           [[m.name, f"{e.rotation_error_deg:.4f}", f"{e.translation_error_mm:.3f}"] for m, e in chain.hand_eye.items()])

# %% [markdown]
# How do the five solvers cope with worse table poses? `synthetic_hand_eye_data` perturbs the
# camera-to-table poses by a Gaussian error (the error of the external parameters of a
# calibration) and `compare_hand_eye_methods` scores every method on the same views.

# %%
from probrob.recovery.evaluation import DEFAULT_TABLE_CENTRE

T_base_table = make_transform(Rotation.from_euler("x", np.pi), DEFAULT_TABLE_CENTRE)
levels = [(0.0005, 0.05), (0.002, 0.2), (0.005, 0.5)]       # (translation m, rotation deg) 1-sigma
rows = []
for t_std, r_std in levels:
    data = rc.synthetic_hand_eye_data(12, DEFAULT_X, T_base_table, translation_std=t_std,
                                      rotation_std=np.radians(r_std), rng=SEED)
    scores = rc.compare_hand_eye_methods(data)
    rows.append([f"{1e3 * t_std:.1f} mm, {r_std:.2f} deg"] +
                [f"{e.rotation_error_deg:.2f} deg / {e.translation_error_mm:.1f} mm" for e in scores.values()])
show_table(["table pose noise"] + [m.name for m in rc.HandEyeMethod], rows)

# %% [markdown]
# ## 2. Recognition and localisation
#
# ### 320 views on a tessellated Gaussian sphere
#
# Each workpiece is a polyhedron (a CAD-like boundary representation, `probrob.recovery.models`).
# Offline, it is seen from the centre of every triangle of an icosahedron subdivided twice
# (20 x 4^2 = 320 triangles); each view stores the visible edges, hidden lines removed, as 2-D
# lines in normalised image coordinates. A part lying on the table is never seen from below,
# so only the views of the upper hemisphere are kept.

# %%
vertices, faces = rc.icosphere(2)
directions = rc.view_directions(2)
vm = rc.build_view_model(rc.wedge())
print(f"icosphere(2): {len(faces)} triangles, {len(directions)} view directions; "
      f"the wedge's model keeps {len(vm.views)} views of the upper hemisphere")

fig = plt.figure(figsize=(12, 3.2))
ax3 = fig.add_subplot(1, 5, 1, projection="3d")
up = directions[:, 2] > 0
ax3.scatter(*directions[~up].T, s=3, color="lightgray")
ax3.scatter(*directions[up].T, s=3, color="C0")
ax3.set_title("view directions (kept: blue)", fontsize=8)
ax3.set_axis_off()
for k, v in enumerate(vm.views[::max(1, len(vm.views) // 4)][:4]):
    ax = fig.add_subplot(1, 5, k + 2)
    for (x0, y0), (x1, y1) in v.lines:
        ax.plot([x0, x1], [y0, y1], "k-", linewidth=1)
    ax.set_aspect("equal"); ax.invert_yaxis(); ax.set_xticks([]); ax.set_yticks([])
    ax.set_title(f"view {v.index}: {len(v.lines)} edges", fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ### From image lines to a pose
#
# `localise` runs the recognition of the paper's section 2: extract the image lines (LSD, or
# Canny and Hough), build **associations** (image line, model line, view, confidence) by a
# geometric comparison of the normalised lines, rank the view **hypotheses**, and verify them
# in rank order: each is refined to a full 6-DoF pose by weighted least squares on the
# line distances (after Lowe), re-associating the edges after every solve. A hypothesis is
# verified when enough of the visible model edge length is matched with a small RMS distance;
# the pose comes with its covariance.

# %%
from probrob.recovery.render import add_noise, render_model
from probrob.viz.recovery import draw_model_edges

T_true = rc.view_pose(vm.model, [0.6, -0.5, 0.8], 0.55, roll=0.4)
image = add_noise(render_model(vm.model, T_true, DEFAULT_K, (640, 480)), 2.0, SEED)
loc = rc.localise(image, DEFAULT_K, vm)
print(loc.status.name, loc.message, f"- {len(loc.lines)} image lines, {len(loc.hypotheses)} hypotheses")
err = rc.pose_error(loc.T_camera_object, T_true, vm.model)
print(f"pose error: {err.translation_mm:.2f} mm, {err.rotation_deg:.2f} deg (ADD-S {err.adds_mm:.2f} mm); "
      f"matched {loc.pose.matched_fraction:.0%} of the visible edges, RMS {loc.pose.rms_px:.2f} px")

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
axes[0].imshow(image, cmap="gray", vmin=0, vmax=255); axes[0].set_title("image", fontsize=9)
axes[1].imshow(image, cmap="gray", vmin=0, vmax=255, alpha=0.4)
for (u0, v0), (u1, v1) in loc.lines:
    axes[1].plot([u0, u1], [v0, v1], "c-", linewidth=1.5)
axes[1].set_title(f"{len(loc.lines)} extracted lines", fontsize=9)
axes[2].imshow(image, cmap="gray", vmin=0, vmax=255)
draw_model_edges(axes[2], vm.model, loc.T_camera_object, DEFAULT_K, color="lime", linewidth=1)
axes[2].set_title("refined pose, projected", fontsize=9)
for ax in axes:
    ax.set_xticks([]); ax.set_yticks([])
fig.tight_layout()
plt.show()

# %% [markdown]
# `recognition_trials` repeats this from random viewpoints of the upper hemisphere (distance,
# roll and the part's offset from the optical axis drawn at random) and counts the
# localisation statuses; a trial succeeds when ADD-S, the mean closest-vertex distance (fair
# to symmetric parts), is within the gripper's 5 mm.

# %%
rows = []
for name in PARTS:
    t = time.perf_counter()
    model_name = rc.build_view_model(rc.WORKPIECES[name]())
    build_s = time.perf_counter() - t
    trials = rc.recognition_trials(model_name, N_TRIALS, rng=SEED)
    statuses = ", ".join(f"{k} {v}" for k, v in trials.status.items() if v)
    rows.append([name, len(model_name.views), f"{build_s:.2f}", trials.n_trials, statuses,
                 f"{trials.success_rate:.0%}", f"{trials.median_adds_mm:.2f}"])
show_table(["workpiece", "views", "model build (s)", "trials", "statuses", "within 5 mm", "median ADD-S (mm)"], rows)

# %% [markdown]
# ## 3. The faults and their indicators
#
# The synthetic perception injects the faults of the paper's Fig. 6, each tied to the physics
# that clears it (`probrob.recovery.synthetic`): a specular **reflection** on the part (seen
# from the first viewpoint only), **blur** (the focus set 0.2 m off), **low light** (low
# contrast) and **dark** (a black image), the **wrong part** of the image (the part lies
# 15 cm from where it is expected), and an **occluder** in front of half the part.
# `decide` runs every indicator on the first image of each scene and the localisation made
# from it. The thresholds are `Thresholds()`:

# %%
th = rc.Thresholds()
print(th)
FAULT_OF = {f: rc.synthetic.EXPECTED_FAULT[f] for f in rc.InjectedFault}
cases = [None] + list(rc.InjectedFault)
first_obs = {}
for fault in cases:
    scene = rc.make_scene(vm, () if fault is None else (fault,), rng=SEED)
    first_obs[fault] = rc.SyntheticPerception(scene)(scene.initial_request())

fig, axes = plt.subplots(2, 4, figsize=(14, 6))
for ax, fault in zip(axes.flat, cases):
    obs = first_obs[fault]
    d = rc.decide(obs, th)
    ax.imshow(obs.image, cmap="gray", vmin=0, vmax=255)
    x, y, w, h = obs.context.expected_region
    ax.add_patch(plt.Rectangle((x, y), w, h, fill=False, edgecolor="yellow", linewidth=1))
    verdict = "reliable" if d.reliable else ", ".join(f.value for f in d.faults)
    ax.set_title(f"{'none' if fault is None else fault.value}\n-> {verdict}", fontsize=8)
    ax.set_xticks([]); ax.set_yticks([])
for ax in axes.flat[len(cases):]:
    ax.set_axis_off()
fig.tight_layout()
plt.show()

# %% [markdown]
# The indicator that should fire for each injection, its value and threshold on that image
# (the yellow box is the expected region, where the image indicators look):
#
# * reflection: area of the largest saturated blob (px), faulty at or above the threshold;
# * blur: the edge sharpness, median over the strong edge pixels of |grad g| / (local range),
#   faulty below (about 0.5 for a sharp step, 1 / (sigma sqrt(2 pi)) for a blurred one);
# * contrast: p99 - p1 of the grey values (grey levels), faulty below;
# * wrong image part: fraction of the image line length inside the expected region, faulty below;
# * hidden object: fraction of the visible model edge length that the pose matched, faulty below;
# * bad image: the image check (black, saturated, NaN, wrong size) before any indicator.

# %%
rows = []
for fault in rc.InjectedFault:
    d = rc.decide(first_obs[fault], th)
    r = next((r for r in d.indicators if r.fault is FAULT_OF[fault]), d.indicators[0])
    rows.append([fault.value, FAULT_OF[fault].value, f"{r.value:.3g}", f"{r.threshold:.3g}",
                 "yes" if r.faulty else "**no**", ", ".join(f.value for f in d.faults) or "-"])
d_clean = rc.decide(first_obs[None], th)
rows.append(["none", "-", "-", "-", "-", ", ".join(f.value for f in d_clean.faults) or "reliable"])
show_table(["injected", "indicator", "value", "threshold", "fired", "all faults of the decision"], rows)

# %% [markdown]
# The blur indicator has three measures (`BlurMeasure`). The normalised variance of the
# Laplacian and the gradient energy are the classic focus measures; both fall with the blur,
# but they also fall when the part fills less of the region, and the Laplacian levels off at
# the noise floor. The edge sharpness measures the edge width itself. Below, the same view
# defocused by a growing Gaussian (the exercise `blur_indicator` asks you to write all three):

# %%
from probrob.geometry.camera import project_from_pose
from probrob.recovery.render import blur

sigmas = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0]
uv, _ = project_from_pose(T_true, DEFAULT_K, vm.model.vertices)  # the part's box, 40 px margin
lo, hi = uv.min(axis=0) - 40, uv.max(axis=0) + 40
around_part = rc.IndicatorContext((640, 480), (int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1])))
clean_render = render_model(vm.model, T_true, DEFAULT_K, (640, 480))
fig, axes = plt.subplots(1, 3, figsize=(13, 3.2))
for ax, measure in zip(axes, rc.BlurMeasure):
    for std, ctx, style in ((1.5, around_part, "o-"), (4.0, around_part, "s-"), (1.5, None, "^:")):
        vals = [rc.indicators.blur_indicator(add_noise(blur(clean_render, s), std, SEED), ctx, th, measure).value
                for s in sigmas]
        ax.plot(sigmas, vals, style, label=f"noise {std}, " + ("expected region" if ctx else "whole image"))
    thr = rc.indicators.blur_indicator(clean_render, None, th, measure).threshold
    ax.axhline(thr, color="red", linestyle="--", label="threshold")
    ax.set_xlabel("defocus sigma (px)"); ax.set_title(measure.value, fontsize=9); ax.set_yscale("log")
axes[0].legend(fontsize=7)
fig.tight_layout()
plt.show()

# %% [markdown]
# Compare the curves: the normalised measures depend on where you look (the expected region
# or the whole, mostly flat image) and on the noise. Once the edges are gone, the Laplacian
# measures the noise (its floor is about 20 sigma_noise^2 / var g), so with more noise it may
# never fall below a threshold set for less; the edge sharpness measures the edge width and
# changes little with either. That is why it is the library's default, and why a threshold
# belongs to a measure *and* to the region it is computed on.

# %% [markdown]
# ## 4. The closed loop on one episode
#
# `run_recovery(perception, request)` is the paper's Fig. 2 loop: perceive, decide, and if
# the pose is not reliable ask `plan_recovery` for a plan and execute its first action, until
# the pose is reliable, the planner has nothing left but a report to the external error
# handling, or the action budget is spent. Each operator has a finite ladder of settings
# (`RecoveryLimits`: focus offsets, exposure steps, viewpoints, hypotheses), so the loop
# always ends and says how. The planner's table (fault -> operators in order of preference):

# %%
print(rc.planner.__doc__.split("Fault -> operators, in order of preference:")[1])
print(rc.RecoveryLimits())

# %% [markdown]
# A small wrapper around the perception keeps every image the loop takes (it changes
# nothing), so we can look at the images before and after each action. `show_episode` runs
# the loop on one scene, lists every image with its request, decision and the action taken
# next, and draws the images (the pose, in green, once it is reliable).

# %%
from probrob.viz.recovery import episode_figure, episode_table


class Recording:
    # the perception, unchanged; remembers every request and the image it took
    def __init__(self, perception):
        self.perception, self.log = perception, []
        self.view_model = perception.view_model

    def capture(self, request):
        obs = self.perception.capture(request)
        self.log.append((request, obs))
        return obs


def show_episode(faults, seed=SEED):
    scene = rc.make_scene(vm, faults, rng=seed)
    perception = Recording(rc.SyntheticPerception(scene))
    outcome = rc.run_recovery(perception, scene.initial_request(), mode=rc.ErrorHandling.FULL)
    print(outcome.stop.value, "-", outcome.message)
    requests, observations = zip(*perception.log)
    display(Markdown(episode_table(requests, outcome)))
    display(episode_figure(observations, outcome, vm.model, scene.K))
    if outcome.success:
        e = rc.pose_error(outcome.T_camera_object, perception.perception.truth, vm.model)
        print(f"returned pose after {len(outcome.actions)} action(s), {outcome.n_camera_moves} camera move(s): "
              f"{e.translation_mm:.2f} mm, {e.rotation_deg:.2f} deg, ADD-S {e.adds_mm:.2f} mm")
    return scene, outcome


# %% [markdown]
# First a scene with two faults at once: a reflection and a blurred image, both seen from
# the first viewpoint only.

# %%
scene, outcome = show_episode((rc.InjectedFault.REFLECTION, rc.InjectedFault.BLUR))

# %% [markdown]
# Then blur alone: no move is planned for it; the camera sweeps its focus along the ladder
# `RecoveryLimits.focus_offsets` until the edges are sharp enough. The ladder alternates
# around the initial focus (+0.1 m, -0.1 m, +0.2 m, ...): one blurred image does not tell in
# which direction the focus is off.

# %%
_ = show_episode((rc.InjectedFault.BLUR,))

# %% [markdown]
# The same scene under the other two levels of error handling: **NONE** takes the first
# verified pose unchecked (the recognition alone), **INDICATORS** checks the first image and
# reports a fault to the external error handling but does not try to clear it.

# %%
rows = []
for mode in rc.ErrorHandling:
    p = rc.SyntheticPerception(scene)
    out = rc.run_recovery(p, scene.initial_request(), mode=mode)
    e = None if out.T_camera_object is None else rc.pose_error(out.T_camera_object, p.truth, vm.model)
    rows.append([mode.value, out.stop.value, len(out.actions), out.n_camera_moves,
                 "no pose" if e is None else f"{e.adds_mm:.1f}"])
show_table(["error handling", "stop", "actions", "camera moves", "ADD-S of the returned pose (mm)"], rows)

# %% [markdown]
# The loop only sees the `Perception` protocol: a request in, the image and how it was taken
# (settings, camera pose, the expected region and distance) out; the recovery estimator
# recognises the workpiece in it and runs the indicators, and the level's policy decides.
# The PyBullet world of the simulation layer
# (`probrob.sim.recovery.perception`: the IRB 120 on its mobile platform, the calibration
# table on the robot, a toolbox, a lamp with specular highlights, occluders) implements the
# same protocol, so the same loop runs there unchanged. It is not run here: it calibrates
# the camera in the world first and renders each image with defocus and highlights, which
# takes far longer than the fast mode allows. To try it:
#
# ```python
# from probrob.sim.recovery.perception import SimPerceptionFactory
#
# with SimPerceptionFactory() as factory:             # builds the world and calibrates it
#     vm_world = rc.build_view_model(rc.WORKPIECES[factory.workpiece]())
#     perception, request = factory(vm_world, [rc.InjectedFault.REFLECTION], 0)
#     outcome = rc.run_recovery(perception, request, mode=rc.ErrorHandling.FULL)
# ```

# %% [markdown]
# ## 5. The three levels compared
#
# `run_episodes` runs every fault set (none, each fault alone, two combinations; in fast mode
# only five of them) on the same scenes under the three levels, and `summarise` gives the metrics: **detection rate**
# (the first decision flags a fault) on faulty episodes and **false alarms** on clean ones,
# **success** (a pose returned and within 5 mm ADD-S of the truth), actions and camera moves.
# The targets: at least 95 % of injected faults detected, at least 90 % of faulty
# episodes recovered, at most 5 % false alarms. In fast mode there is one scene per fault set,
# so the rates below are single episodes, not estimates.

# %%
t = time.perf_counter()
records = rc.run_episodes(vm, FAULT_SETS, runs=RUNS, rng=SEED)
summary = rc.summarise(records)
elapsed = time.perf_counter() - t
rows = []
for name, by_mode in summary["faults"].items():
    ind, full, none = by_mode["indicators"], by_mode["full"], by_mode["none"]
    rows.append([name, by_mode["full"]["episodes"], f"{ind['detection_rate']:.0%}", f"{ind['identification_rate']:.0%}",
                 f"{none['success_rate']:.0%}", f"{full['success_rate']:.0%}", f"{full['mean_actions']:.1f}",
                 f"{full['mean_camera_moves']:.1f}", f"{full['mean_adds_mm']:.2f}"])
show_table(["faults", "scenes", "detected", "identified", "success NONE", "success FULL", "actions (FULL)",
            "camera moves (FULL)", "ADD-S FULL (mm)"], rows)
display(Markdown(
    f"{len(records)} episodes in {elapsed:.0f} s. Detection rate on faulty episodes "
    f"**{summary['detection_rate']:.0%}** (target >= 95 %), false alarms on clean ones "
    f"**{summary['false_alarm_rate']:.0%}** (target <= 5 %), faulty episodes recovered under full "
    f"error handling **{summary['recovery_rate']:.0%}** (target >= 90 %)."))

# %%
names = list(summary["faults"])
x = np.arange(len(names))
fig, ax = plt.subplots(figsize=(11, 3.4))
for k, mode in enumerate(rc.ErrorHandling):
    ax.bar(x + (k - 1) * 0.27, [summary["faults"][n][mode.value]["success_rate"] for n in names], 0.27,
           label=mode.value)
ax.set_xticks(x, names, rotation=20, fontsize=8)
ax.set_ylabel("success rate (pose within 5 mm)")
ax.set_ylim(0, 1.05)
ax.legend(fontsize=8, title="error handling", title_fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 6b. Interactive: the report's viewers, and a short episode to rerun
#
# `probrob compare recovery` also writes `report.html` (one offline page: the sortable table,
# the errors and spreads over time, the belief with a step slider and a play button, the
# world in 3-D); `probrob report results.json` rebuilds it from the results document.
# `show_report` shows the same figures here (zoom, hover, click the legend to toggle an
# estimator). The panel below reruns a short comparison with the values you pick; its viewer
# steps through each episode image by image (slide or press play): the image, the
# indicators against their thresholds and the decision, the action taken next, and where
# the camera went.

# %%
import ipywidgets as widgets

from probrob.experiments import get_scenario
from probrob.experiments.recovery import RECOVERY_PROFILES, RecoveryOptions, run_recovery_comparison
from probrob.report.notebook import rerun_panel

# in fast mode one fault set (a reflection: the camera moves) and no calibration stage;
# else every fault set once
SHORT_FAULT_SETS = ((rc.InjectedFault.REFLECTION,),) if FAST else None


def short_recovery(workpiece: str, seed: int) -> dict:
    """The fast recovery comparison (one scene per fault set) on the chosen workpiece."""
    return run_recovery_comparison(get_scenario("recovery"), runs=1, seed=seed, jobs=1, world=None,
                                   options=RecoveryOptions(workpiece=workpiece),
                                   profile=RECOVERY_PROFILES["fast"], fault_sets=SHORT_FAULT_SETS,
                                   calibration=not FAST)


panel = rerun_panel(
    short_recovery,
    workpiece=widgets.Dropdown(options=["wedge", "box", "l_block", "hex_prism", "plate"], value="wedge",
                               description="workpiece"),
    seed=widgets.IntSlider(value=0, min=0, max=20, description="seed"))
display(panel)
short = panel.rerun()       # the viewer steps through each episode's images: slide or press play
steps = short["scene"]["episode_steps"]
assert [len(e["steps"]) for e in steps] == [short["episodes"][e["episode"]]["levels"]["full"]["n_images"]
                                            for e in steps]

# %% [markdown]
# Read the table with its failure modes in mind. Without error handling a fault either stops
# the recognition (no pose: a failure, but an honest one) or, worse, yields a **wrong pose
# that is accepted**, which the robot would try to grasp. Indicators alone turn many of those
# into reports: safer, but the robot still does not grasp. Full recovery clears the fault
# with the operator the planner picks (a move for a reflection, a focus sweep for blur, more
# exposure for low light) and then grasps. A fault no indicator catches on the first image
# (an occluder that leaves a plausible but wrong pose, say) passes straight through every
# level: detection is the bottleneck. `probrob compare recovery` runs the same comparison
# with more episodes and writes the JSON document, the table and the figures; the numbers of
# a full run are in `docs/recovery.md`, with the command and the machine.
#
# ## Exercises
#
# * `probrob exercise start blur_indicator mywork/`: the blur indicator of section 3, all
#   three measures on the expected region, graded against `probrob.recovery.indicators`,
#   OpenCV's Laplacian, `scipy.ndimage` and `np.gradient`;
# * `probrob exercise start recovery_decision mywork/`: the decision of section 4, reliable
#   to grasp or the list of faults, graded against `probrob.recovery.planner.decide` on
#   observations of the synthetic perception.

# %%
print(f"notebook ran in {time.perf_counter() - T0:.0f} s (FAST={FAST})")
